// KeyframeIndexStore — role DS (storage): the place-recognition database, an inverted index from visual
// words to the keyframes whose bags of words hold them, with each keyframe's bag of words. Registered as
// "inverted_index_keyframe_store" (for the KeyframeIndexStorage interface). Queried by a C3 component
// (inverted_index_lookup.hpp).
//
//   inputs:     KeyframeIndexChange batches from one writer thread (loop closing): keyframes to erase, then
//               keyframes to add with their bags of words (adding one already present replaces its bag;
//               erasing an unknown one does nothing).
//   output:     immutable Versioned<KeyframeIndex> snapshots; each applied batch is one new version, which
//               shares every posting list and bag of words it did not change with the previous one.
//   parameters: none.
//
// Versions, not locks: the writer never waits for readers and a reader keeps its version as long as it
// likes (the same versioned-snapshot scheme as the map store).
#pragma once

#include <memory>
#include <utility>
#include <vector>

#include "core/concurrency/persistent_table.hpp"
#include "core/concurrency/versioned_snapshot.hpp"
#include "core/entities/sample.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

class ComponentRegistry;
class Parameters;

// One version of the index.
struct KeyframeIndex {
  PersistentTable<WordId, std::vector<SampleId>> postings;  // word -> keyframes holding it, in id order
  PersistentTable<SampleId, BowVector> documents;           // keyframe -> its bag of words
};

struct KeyframeIndexChange {
  std::vector<SampleId> erased;                       // applied first
  std::vector<std::pair<SampleId, BowVector>> added;  // then these, in order
};

using KeyframeIndexStorage = DSComponent<KeyframeIndexChange, Versioned<KeyframeIndex>>;

class KeyframeIndexStore : public KeyframeIndexStorage {
 public:
  KeyframeIndexStore() = default;
  explicit KeyframeIndexStore(Parameters& parameters);

  void apply(const KeyframeIndexChange& change) override;
  std::shared_ptr<const Versioned<KeyframeIndex>> snapshot() const override { return versions_.latest(); }

  static void registerWith(ComponentRegistry& registry);

 private:
  VersionedSnapshot<KeyframeIndex> versions_;
};

}  // namespace modslam
