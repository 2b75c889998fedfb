// The batches the map store's single writer applies. Tracking produces keyframe insertions and landmark
// statistics; the mapping group adds triangulated landmarks, fusions, optimisation results and culls; loop
// closing (issue 6) adds corrections through the same fields. One batch becomes one map version.
#pragma once

#include <vector>

#include "core/correspondence/correspondences.hpp"
#include "core/entities/landmark.hpp"
#include "core/entities/sample.hpp"

namespace modslam {

struct NewLandmark {
  Landmark landmark;
  FeatureIndex feature = 0;  // the new keyframe's feature that created it (its first observation)
};

struct KeyframeInsertion {
  Sample sample;                            // pose and features of the new keyframe
  std::vector<C2FeatureLandmark> observed;  // its features matched to landmarks already in the map
  std::vector<NewLandmark> created;         // landmarks created from its features (depth or stereo)
  // KeyframeMap::correction_epoch of the map version it was built against. A keyframe built before a loop
  // correction that lands after it is moved by the correction of its spanning-tree parent, with the
  // landmarks it creates, so it joins the corrected map where it belongs.
  std::uint64_t correction_epoch = 0;
};

// Tracking's observation statistics for one landmark since the last report: predicted visible vs matched.
struct LandmarkStatistics {
  LandmarkId landmark;
  std::uint32_t visible = 0;
  std::uint32_t found = 0;
};

// A landmark created by the mapping group (e.g. triangulated between two keyframes), with every keyframe
// observation it starts with. Observations of keyframes not in the map, or of features that already observe
// a landmark, are skipped; a landmark left without observations is not added.
struct ObservedLandmark {
  Landmark landmark;
  std::vector<C5LandmarkSample> observations;
};

struct KeyframePoseUpdate {
  SampleId keyframe;
  SE3 T_world_camera;
};

struct LandmarkPositionUpdate {
  LandmarkId landmark;
  Eigen::Vector3d position_world = Eigen::Vector3d::Zero();
};

// Everything in one batch. The store applies the fields in the order they are declared; within a field, in
// order. After the edits it refreshes what depends on them: each touched landmark's mean viewing direction,
// scale-invariance distances and representative descriptor; the covisibility edges of every keyframe whose
// observations changed; the spanning tree around removed keyframes. A landmark left with no observation is
// removed. Edits naming keyframes or landmarks that are not (or no longer) in the map are skipped.
struct MapChange {
  std::vector<KeyframeInsertion> insertions;
  std::vector<LandmarkStatistics> statistics;
  std::vector<ObservedLandmark> added_landmarks;
  // New C5 observations of existing landmarks by features that observe none yet (fusion into empty features).
  std::vector<C5LandmarkSample> added_observations;
  // C4: `replaced` is merged into `kept`: its observations move to `kept` (unless that keyframe already
  // observes `kept`), its statistics are added, and it is removed. Chains within a batch are followed.
  std::vector<C4LandmarkLandmark> fusions;
  std::vector<C5LandmarkSample> removed_observations;  // matched by (landmark, sample); feature ignored
  std::vector<LandmarkId> removed_landmarks;
  std::vector<SampleId> removed_keyframes;  // never the first keyframe of the map (the root); skipped if so
  std::vector<KeyframePoseUpdate> keyframe_poses;
  std::vector<LandmarkPositionUpdate> landmark_positions;
  // keyframe_poses and landmark_positions are a loop correction computed on an earlier version: the store
  // starts a new correction epoch, records every keyframe's correction, moves each keyframe the batch does
  // not name (newer than that version) with its spanning-tree parent and each landmark it does not name with
  // its reference keyframe.
  bool loop_correction = false;

  bool empty() const {
    return insertions.empty() && statistics.empty() && added_landmarks.empty() &&
           added_observations.empty() && fusions.empty() && removed_observations.empty() &&
           removed_landmarks.empty() && removed_keyframes.empty() && keyframe_poses.empty() &&
           landmark_positions.empty();
  }
};

}  // namespace modslam
