// The data of the RTAB-Map-style composition's memory: locations (RTAB-Map's signatures) and the links
// between them, as working memory (RAM, DS) and long-term memory (SQLite, DS) hold them, and the inputs of
// the components that read them (rehearsal and memory management DM, loop-closure detection C6, pose graph
// OE). Working memory is one pool (RTAB-Map's short-term and working memory merged); recency is decided by
// the components that need it, from sample ids (allocated in time order).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "components/place_recognition/inverted_index_lookup.hpp"
#include "components/storage/keyframe_map.hpp"
#include "core/camera/pinhole_camera.hpp"
#include "core/concurrency/versioned_snapshot.hpp"
#include "core/correspondence/correspondences.hpp"
#include "core/entities/sample.hpp"

namespace modslam {

// One location: the sample made from a frame at the detection rate.
//   sample.id         allocated in time order (a larger id is a later location)
//   sample.stamp      sensor time of the frame
//   sample.features   the shared F components' output: keypoints, descriptors, depth, visual words
//   sample.T_world_camera  the optimised pose (map frame); sample.odometry: the odometry pose (odom frame)
//   sample.bow        tf-idf bag of words of its words
//   sample.weight     rehearsal weight: how many later frames were merged into it
// points_camera holds the location's own 3-D points (RTAB-Map's 3-D words): one per feature with depth, in
// its camera frame, so a location in long-term memory keeps everything needed to verify a loop with it.
struct MemoryLocation {
  Sample sample;
  std::vector<std::pair<FeatureIndex, Eigen::Vector3d>> points_camera;
};

// Links are C6 sample-sample constraints with T_from_to (= T_world_from^-1 * T_world_to as measured) and a
// covariance (right perturbation [rho, phi], PoseWithCovariance's convention):
//   kOdometry        from a location to the next one, measured by odometry (the graph's backbone)
//   kLoopConstraint  from the current location to an earlier one, measured by loop verification
using MemoryLink = C6SampleSample;

// A version of working memory. Locations are shared between versions (immutable once stored).
struct WorkingMemory {
  std::map<SampleId, std::shared_ptr<const MemoryLocation>> locations;
  std::vector<MemoryLink> links;  // links between locations in working memory (both ends present)
  SampleId newest;                // the latest location added (invalid when empty)
  // The same locations as a keyframe map of the same version: each location a keyframe observing its own
  // points (landmarks in the world frame at its optimised pose), so the components shared with the
  // ORB-SLAM2-style composition (loop verification) and the map topics read it as they read that map.
  // Locations moved to long-term memory are kept as retired keyframes relative to a location still in
  // working memory, so every location ever stored has a pose (keyframePose()).
  std::shared_ptr<const Versioned<KeyframeMap>> map;

  const MemoryLocation* location(SampleId id) const {
    const auto it = locations.find(id);
    return it == locations.end() ? nullptr : it->second.get();
  }
};

// One batch the working memory's single writer applies; one batch becomes one version. Applied in field
// order: insertions, weight increments, bags, pose updates, link additions, link removals, removals, merges.
// Links naming a location that is not (or no longer) in working memory are skipped; removing a location
// removes its links.
struct WorkingMemoryChange {
  std::vector<std::shared_ptr<const MemoryLocation>> insertions;  // new or retrieved locations
  std::vector<SampleId> weight_increments;                        // rehearsal: weight + 1 each
  // Bags of words recomputed with the vocabulary's current weights (a growing vocabulary's idf changes
  // with every location it learns; a bag frozen at its location's time weighs the first words at 0).
  std::vector<std::pair<SampleId, BowVector>> bags;
  std::vector<std::pair<SampleId, SE3>> optimised_poses;  // T_world_camera after the pose graph
  std::vector<MemoryLink> added_links;
  std::vector<std::pair<SampleId, SampleId>> removed_links;  // (from, to), any kind
  std::vector<SampleId> removals;                            // transferred to long-term memory
  // Rehearsal: a location never stored because it was merged into `into`; its pose is kept relative to
  // that location's (frames made from it follow it), as a retired keyframe of the map view.
  struct Merge {
    SampleId merged, into;
    SE3 T_into_merged;
  };
  std::vector<Merge> merges;

  bool empty() const {
    return insertions.empty() && weight_increments.empty() && bags.empty() && optimised_poses.empty() &&
           added_links.empty() && removed_links.empty() && removals.empty() && merges.empty();
  }
};

// What long-term memory holds, as a version working memory's components can read without touching the
// database: the ids stored there and the links of each (to decide what to retrieve).
struct LongTermMemoryIndex {
  std::map<SampleId, std::vector<SampleId>> neighbours;  // stored location -> locations linked to it
  std::size_t size() const { return neighbours.size(); }
  bool contains(SampleId id) const { return neighbours.count(id) > 0; }
};

// A batch for long-term memory: locations transferred there with their links (to any location, in working
// memory or not), and locations retrieved from it (deleted from the database: they are in working memory
// again and come back, updated, if transferred later; their links to locations still stored stay, so the
// index keeps showing which stored locations neighbour working memory).
struct LongTermMemoryChange {
  std::vector<std::shared_ptr<const MemoryLocation>> transferred;
  std::vector<MemoryLink> links;  // of the transferred locations
  std::vector<SampleId> retrieved;
};

// A location read back from long-term memory, with its stored links.
struct RetrievedLocation {
  std::shared_ptr<const MemoryLocation> location;
  std::vector<MemoryLink> links;
};

// --- Inputs of the memory's components --------------------------------------------------------------------

// DM rehearsal: reads only the new location and the previous one.
struct RehearsalInput {
  const MemoryLocation* current = nullptr;
  const MemoryLocation* previous = nullptr;  // null for the first location
};

// C6 loop-closure detection over working memory: the new location (already in `memory`) against the others.
// (Not LoopDetectionInput: that is the ORB-SLAM2-style detector's, and the catalogue includes both.)
// The locations' shared words come from C3 over a place-recognition index of working memory's bags (the
// DS and C3 components the ORB-SLAM2-style composition's keyframe database is made of).
struct MemoryLoopDetectionInput {
  const WorkingMemory* memory = nullptr;
  SampleId current;
  const KeyframeIndex* index = nullptr;  // every location of `memory` with its bag as stored there
  KeyframeIndexLookup* lookup = nullptr;
};

// DM memory management, after the iteration's loop detection: what to transfer and what to retrieve.
struct MemoryManagementInput {
  const WorkingMemory* memory = nullptr;
  const LongTermMemoryIndex* long_term = nullptr;
  SampleId current;
  std::optional<SampleId> highest_hypothesis;  // loop detection's, accepted or not
  double iteration_ms = 0;                     // the iteration's time so far (RTAB-Map's TimeThr check)
};

// OE pose graph over working memory: its locations (odometry or previous optimised poses as the start) and
// links; `fixed` holds the gauge (the oldest location).
struct PoseGraphInput {
  const WorkingMemory* memory = nullptr;
  SampleId fixed;
};

}  // namespace modslam
