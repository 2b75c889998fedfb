// Role DS: the versioned keyframe/map-point store of the ORB-SLAM2-style composition.
// Input: MapChange batches, applied by exactly one writer thread (the mapping group): keyframe insertions,
// landmark statistics, new landmarks and observations, fusions, removed observations, landmarks and
// keyframes, optimised poses and positions, in that order.
// Output: immutable Versioned<KeyframeMap> snapshots; each applied batch is one new version. Observations are
// kept both ways; a landmark left unobserved is removed; the viewing direction, distances and descriptor of
// every re-observed or moved landmark are recomputed; the C6 covisibility edges of every keyframe whose
// observations changed are recounted (symmetric, strongest first); a new keyframe's spanning-tree parent is
// its strongest partner, and a removed keyframe's children go to its parent or siblings (ORB-SLAM2's
// SetBadFlag); a keyframe without a parent (the root) is never removed. A batch costs what it touches:
// untouched keyframes and points are shared with the previous version; difference() lists what changed.
// Parameters: min_covisibility_weight (15): shared landmarks needed for a covisibility edge; below it a pair
// is linked only when one is the other's strongest partner, so no keyframe loses its best link.
#pragma once

#include <memory>

#include "components/storage/keyframe_map.hpp"
#include "components/storage/map_change.hpp"
#include "core/composition/component_registry.hpp"
#include "core/concurrency/versioned_snapshot.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

// The role interface the thread groups hold a map store by (mapping writes it, tracking and loop closing
// read its versions), so that none needs the concrete class. Mapping uses nothing beyond DSComponent's
// apply() and snapshot(); the interface of its own is what the composition's `mapping.store` slot is
// created as, so the registry offers only stores that keep this map's semantics (the ones listed above),
// not any DS component over MapChange.
class KeyframeMapStorage : public DSComponent<MapChange, Versioned<KeyframeMap>> {
 public:
  // Makes `map` (a loaded map file's) the next version, before the writer thread starts; that thread then
  // becomes the writer as it would for an empty store.
  virtual void restore(KeyframeMap map) = 0;
};

class KeyframeMapStore : public KeyframeMapStorage {
 public:
  struct Options {
    int min_covisibility_weight = 15;
  };
  explicit KeyframeMapStore(const Options& options);
  explicit KeyframeMapStore(Parameters& parameters);

  void apply(const MapChange& change) override;
  std::shared_ptr<const Versioned<KeyframeMap>> snapshot() const override { return snapshots_.latest(); }
  void restore(KeyframeMap map) override;

  static void registerWith(ComponentRegistry& registry);

 private:
  Options options_;
  VersionedSnapshot<KeyframeMap> snapshots_;
};

}  // namespace modslam
