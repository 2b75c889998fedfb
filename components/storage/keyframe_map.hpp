// The content of the ORB-SLAM2-style map store: keyframes (stored Samples) and map points (Landmarks) with
// their C5 observations both ways, and the C6 covisibility graph and spanning tree. A KeyframeMap value is
// immutable once published; it is copied by structural sharing (PersistentTable), so a version costs only
// what changed. Readers (tracking, loop closing, the DDS publisher) hold one as long as they like.
#pragma once

#include <memory>
#include <optional>
#include <unordered_map>
#include <vector>

#include "core/concurrency/persistent_table.hpp"
#include "core/correspondence/correspondences.hpp"
#include "core/entities/landmark.hpp"
#include "core/entities/sample.hpp"

namespace modslam {

struct CovisibleKeyframe {
  SampleId id;
  int shared_landmarks = 0;  // the C6 covisibility weight
};

struct Keyframe {
  Sample sample;
  // C5 from the keyframe side: per feature index, the landmark it observes (invalid id if none). Shared
  // between versions until the keyframe's observations change.
  std::shared_ptr<const std::vector<LandmarkId>> landmarks;
  // C6 covisibility edges, strongest first.
  std::vector<CovisibleKeyframe> covisible;
  SampleId parent;                 // spanning tree (invalid for the first keyframe)
  std::vector<SampleId> children;  // spanning tree, in id order: whose parent this is
};

struct MapPoint {
  Landmark landmark;
  std::vector<C5LandmarkSample> observations;  // C5 from the landmark side
};

// A keyframe culled from the map, remembered relative to the parent it had then (ORB-SLAM2 keeps the same
// for bad keyframes), so the frames tracked against it can still be re-expressed in the final map.
struct RetiredKeyframe {
  SampleId parent;
  SE3 T_parent_keyframe;
};

struct KeyframeMap;

// What one loop correction did to each keyframe: T_world_camera' = delta * T_world_camera.
struct LoopCorrectionRecord {
  std::uint64_t epoch = 0;
  std::unordered_map<SampleId, SE3> deltas;
  // The correction of `keyframe`, or of its nearest recorded ancestor in `map`'s spanning tree; identity
  // when none is recorded.
  SE3 deltaOf(SampleId keyframe, const KeyframeMap& map) const;
};

struct KeyframeMap {
  PersistentTable<SampleId, Keyframe> keyframes;
  PersistentTable<LandmarkId, MapPoint> points;
  SampleId newest_keyframe;
  // Counts loop corrections; the records of the most recent ones (oldest first) let readers that hold state
  // from before a correction (the tracker's last pose, keyframes in flight) move it along.
  std::uint64_t correction_epoch = 0;
  std::vector<std::shared_ptr<const LoopCorrectionRecord>> corrections;
  static constexpr std::size_t kKeptCorrections = 8;

  PersistentTable<SampleId, RetiredKeyframe> retired;

  std::shared_ptr<const Keyframe> keyframe(SampleId id) const { return keyframes.get(id); }
  std::shared_ptr<const MapPoint> point(LandmarkId id) const { return points.get(id); }
};

// T_world_camera of a keyframe in this version; a retired one through its parent chain. nullopt for an id
// the map never held.
std::optional<SE3> keyframePose(const KeyframeMap& map, SampleId id);

// What differs between two map versions, in id order. "changed" means added or modified (a new value
// object: the store copies whatever it edits); "removed" means present in the older version only.
struct MapDifference {
  std::vector<SampleId> keyframes_changed, keyframes_removed;
  std::vector<LandmarkId> points_changed, points_removed;
};

// Costs only what differs when `newer` descends from `older` (e.g. two snapshots of one store), since the
// chunks no edit touched are shared and skipped without looking inside; for unrelated maps it is a full
// comparison.
MapDifference difference(const KeyframeMap& older, const KeyframeMap& newer);

// Which map (session) each keyframe belongs to, in a store that holds several (multi-session): a map is a
// spanning tree (the first keyframe of a new map has no parent), and two trees are one map once a loop edge
// joins them. Each map is named by the smallest root id in it.
std::unordered_map<SampleId, SampleId> mapIdsOf(const KeyframeMap& map,
                                                const std::vector<C6SampleSample>& loops);
std::size_t mapCount(const KeyframeMap& map, const std::vector<C6SampleSample>& loops);

}  // namespace modslam
