// Inputs of the mapping group's OE slots.
#pragma once

#include <atomic>
#include <vector>

#include "components/features/feature_grid.hpp"
#include "components/storage/keyframe_map.hpp"
#include "components/tracking/projection_matcher.hpp"
#include "core/camera/pinhole_camera.hpp"
#include "core/entities/ids.hpp"
#include "core/geometry/se3.hpp"

namespace modslam {

// Local bundle adjustment over a covisible window: the keyframes to optimise, the outer keyframes that only
// constrain (`fixed`), the landmarks they observe and every observation of those landmarks by those
// keyframes.
struct LocalBundleAdjustmentInput {
  struct Keyframe {
    SampleId id;
    SE3 T_world_camera;
    bool fixed = false;  // an outer keyframe: its observations constrain the landmarks, its pose stays
  };
  struct Landmark {
    LandmarkId id;
    Eigen::Vector3d position_world = Eigen::Vector3d::Zero();
  };
  struct Observation {
    SampleId keyframe;
    LandmarkId landmark;
    FeatureIndex feature = 0;  // the keyframe's feature, reported back when the observation is rejected
    Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // undistorted keypoint
    double right_u = -1;                              // right-image u; < 0 when the feature has no depth
    double inv_sigma2 = 1;            // information weight: 1 / sigma^2 of the keypoint's octave
    double disparity_inv_sigma2 = 1;  // ... of its disparity u - right_u (FeatureSet::disparityInformation)
  };

  std::vector<Keyframe> keyframes;
  std::vector<Landmark> landmarks;
  std::vector<Observation> observations;
  PinholeCamera camera;  // ideal (undistorted) pinhole camera of the left/colour image
  double bf = 0;         // baseline * fx for the stereo residual u_r = u - bf / z
  // Checked between solver iterations; when it becomes true the adjustment stops with what it has, so a new
  // keyframe does not wait for it. nullptr: never interrupted.
  const std::atomic<bool>* abort = nullptr;
};

// Fusion (C4 + C2): landmarks of neighbouring keyframes projected into one keyframe to find the features
// that observe the same point. The caller turns each match into a new observation (the feature observes
// nothing yet) or a fusion (it observes another landmark).
struct LandmarkFusionInput {
  const FeatureSet* features = nullptr;  // the target keyframe's features (undistorted, with depth/right_u)
  const FeatureGrid* grid = nullptr;     // optional index over them; built by the fuser when null
  const PinholeCamera* camera = nullptr;
  double bf = 0;       // baseline * fx for the right-image check of features with right_u; 0 for monocular
  SE3 T_world_camera;  // the target keyframe's pose
  // Landmarks to project (descriptor and scale range as tracking uses them). Candidates the target already
  // observes are the caller's to leave out.
  const std::vector<ProjectionCandidate>* candidates = nullptr;
};

// Culling of recently created landmarks (DM), called once per new keyframe after its insertion.
struct LandmarkCullingInput {
  const KeyframeMap* map = nullptr;  // the version holding the current keyframe
  SampleId current_keyframe;
  // Landmarks created since the previous call (by tracking's depth or by triangulation), with the keyframe
  // that created them; the culler watches them from now on.
  std::vector<std::pair<LandmarkId, SampleId>> created;
};

// Culling of redundant keyframes (DM), called once per new keyframe when mapping is otherwise idle.
struct KeyframeCullingInput {
  const KeyframeMap* map = nullptr;
  SampleId current_keyframe;  // its covisible keyframes are the candidates; it is never culled itself
  // RGB-D/stereo: only landmarks whose feature depth in the candidate lies in (0, close_depth] count, as far
  // points are poorly fixed by one keyframe; 0 counts every landmark (monocular).
  double close_depth = 0;
};

}  // namespace modslam
