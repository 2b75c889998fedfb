// KeyframeDatabase — role C (C3 feature-sample): the inverted index from visual words to the keyframes whose
// features hold them, with each keyframe's bag of words. Loop detection and relocalisation look up which
// keyframes share words with a query. Registered as "inverted_index_keyframe_database".
//
//   inputs:     add(keyframe, bag of words) and erase(keyframe) as keyframes enter and leave the map (one
//               writer thread); match(KeyframeQuery): a published index version and a query bag of words.
//   output:     CorrespondenceSet<C3FeatureSample>: one (word, keyframe) entry per word of the query and
//               keyframe of the index holding it, grouped by word.
//   parameters: none.
//
// The index is published as immutable versions (the same versioned-snapshot scheme as the map store), so the
// tracking thread can query it for relocalisation while the loop-closing thread adds keyframes, and neither
// waits. A version shares every posting list and bag of words it did not change with the previous one.
#pragma once

#include <memory>
#include <vector>

#include "core/composition/component_registry.hpp"
#include "core/concurrency/persistent_table.hpp"
#include "core/concurrency/versioned_snapshot.hpp"
#include "core/entities/sample.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

// One version of the index.
struct KeyframeIndex {
  PersistentTable<WordId, std::vector<SampleId>> postings;  // word -> keyframes holding it, in id order
  PersistentTable<SampleId, BowVector> documents;           // keyframe -> its bag of words
};

struct KeyframeQuery {
  const KeyframeIndex* index = nullptr;
  const BowVector* bow = nullptr;
};

class KeyframeDatabase : public CComponent<KeyframeQuery, C3FeatureSample> {
 public:
  KeyframeDatabase() = default;
  explicit KeyframeDatabase(Parameters& parameters);

  // Writer side (one thread). Adding a keyframe already present replaces its bag of words; erasing an
  // unknown one does nothing.
  void add(SampleId keyframe, const BowVector& bow);
  void erase(SampleId keyframe);

  std::shared_ptr<const Versioned<KeyframeIndex>> snapshot() const { return versions_.latest(); }

  // Throws std::invalid_argument without an index or a query.
  CorrespondenceSet<C3FeatureSample> match(const KeyframeQuery& query) override;

  static void registerWith(ComponentRegistry& registry);

 private:
  VersionedSnapshot<KeyframeIndex> versions_;
};

}  // namespace modslam
