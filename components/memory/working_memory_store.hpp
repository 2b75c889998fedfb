// Role DS: working memory of the RTAB-Map-style composition (RAM): the locations and links the memory
// thread works on, behind the same versioned snapshot interface as the ORB-SLAM2-style map store.
// Registered as "working_memory_store" for WorkingMemoryStorage.
//
//   input:      WorkingMemoryChange batches from the memory thread, its single writer (applied in the
//               order memory_location.hpp gives).
//   output:     immutable Versioned<WorkingMemory> snapshots, one per batch, each with the keyframe-map view
//   of
//               the same locations (WorkingMemory::map): location k's points get the landmark ids
//               k * kPointsPerLocation + i, stable across transfers and retrievals, so the map topics
//               update them in place; the spanning tree links each location to the previous one stored.
//               A removed (transferred) location is kept as a retired keyframe relative to the nearest newer
//               location still in working memory (else the nearest older): its final pose follows that
//               location's later corrections.
//               A location whose pose changes (pose graph) has its keyframe and points rewritten only when
//               some point would move more than point_tolerance_m from where it was last written (a bound
//               from the pose change and the farthest point); until then the keyframe keeps the pose its
//               points were written at, so keyframe and points stay one rigid body (what loop verification
//               measures between two keyframes is exact) and only their place in the world lags, by at
//               most the tolerance. A loop nudges every location by a fraction of a millimetre; rewriting
//               all of their ~1000 points each time was most of an iteration once working memory was full.
//   parameters: point_tolerance_m (0.001): how far a keyframe's points may lag its location's optimised
//               pose; 0 rewrites on every pose change.
#pragma once

#include <memory>

#include "components/memory/memory_location.hpp"
#include "core/composition/component_registry.hpp"
#include "core/concurrency/versioned_snapshot.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

using WorkingMemoryStorage = DSComponent<WorkingMemoryChange, Versioned<WorkingMemory>>;

class WorkingMemoryStore : public WorkingMemoryStorage {
 public:
  // Landmark ids per location: a location keeps at most this many points (more are dropped, logged).
  static constexpr std::uint64_t kPointsPerLocation = 8192;

  struct Options {
    double point_tolerance_m = 0.001;
  };

  WorkingMemoryStore();
  // Both throw ConfigError for a negative point_tolerance_m.
  explicit WorkingMemoryStore(const Options& options);
  explicit WorkingMemoryStore(Parameters& parameters);

  void apply(const WorkingMemoryChange& change) override;
  std::shared_ptr<const Versioned<WorkingMemory>> snapshot() const override { return snapshots_.latest(); }

  static void registerWith(ComponentRegistry& registry);

 private:
  Options options_;
  // The map views first: version 0 of working memory already holds the (empty) map of version 0, so a
  // reader never finds a working memory without its map.
  VersionedSnapshot<KeyframeMap> maps_;
  VersionedSnapshot<WorkingMemory> snapshots_;
};

}  // namespace modslam
