// What the loop-closing group publishes for relocalisation in the tracking group: after every keyframe it
// learns and adds to its database, the vocabulary's words and the database's index as of then, together.
// The two groups share nothing else of place recognition: loop closing alone calls the vocabulary and the
// database, tracking reads only these immutable versions (and queries them with its own C3 lookup).
// A version is self-consistent: every word in the index's bags is a word of its vocabulary version.
#pragma once

#include <memory>

#include "components/place_recognition/keyframe_index_store.hpp"
#include "components/place_recognition/visual_vocabulary.hpp"
#include "core/concurrency/versioned_snapshot.hpp"

namespace modslam {

struct PlaceRecognitionVersion {
  std::shared_ptr<const VocabularyVersion> vocabulary;
  std::shared_ptr<const Versioned<KeyframeIndex>> index;
};

using PlaceRecognitionVersions = VersionedSnapshot<PlaceRecognitionVersion>;

}  // namespace modslam
