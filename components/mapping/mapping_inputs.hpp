// Inputs of the mapping group's OE slots.
#pragma once

#include <atomic>
#include <vector>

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
    double inv_sigma2 = 1;  // information weight: 1 / sigma^2 of the keypoint's octave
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

}  // namespace modslam
