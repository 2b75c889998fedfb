// Role DS: the versioned keyframe/map-point store of the ORB-SLAM2-style composition.
// Input: MapChange batches (keyframe insertions with their C5 observations and new landmarks, landmark
// statistics), applied by exactly one writer thread (the mapping group).
// Output: immutable Versioned<KeyframeMap> snapshots; each applied batch is one new version. Inserting a
// keyframe registers its observations both ways and updates the C6 covisibility graph and spanning tree.
// Parameters: min_covisibility_weight (15): shared landmarks needed for a covisibility edge (the strongest
// neighbour is always linked so the graph stays connected).
#pragma once

#include <memory>

#include "components/storage/keyframe_map.hpp"
#include "components/storage/map_change.hpp"
#include "core/composition/component_registry.hpp"
#include "core/concurrency/versioned_snapshot.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

class KeyframeMapStore : public DSComponent<MapChange, Versioned<KeyframeMap>> {
 public:
  struct Options {
    int min_covisibility_weight = 15;
  };
  explicit KeyframeMapStore(const Options& options);
  explicit KeyframeMapStore(Parameters& parameters);

  void apply(const MapChange& change) override;
  std::shared_ptr<const Versioned<KeyframeMap>> snapshot() const override { return snapshots_.latest(); }

  static void registerWith(ComponentRegistry& registry);

 private:
  Options options_;
  VersionedSnapshot<KeyframeMap> snapshots_;
};

}  // namespace modslam
