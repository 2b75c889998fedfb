// Inputs of the tracking group's X and C slots.
#pragma once

#include <limits>
#include <vector>

#include "core/camera/pinhole_camera.hpp"
#include "core/correspondence/correspondences.hpp"
#include "core/entities/feature.hpp"
#include "core/geometry/se3.hpp"

namespace modslam {

// Pose-only optimisation: the frame's features, its C2 matches and where those landmarks are.
// `landmark_positions[i]` is the world position of `matches.items[i].landmark`.
struct PoseOptimizationInput {
  const FeatureSet* features = nullptr;
  const CorrespondenceSet<C2FeatureLandmark>* matches = nullptr;
  std::vector<Eigen::Vector3d> landmark_positions;
  PinholeCamera camera;  // ideal (undistorted) pinhole camera of the left/colour image
  double bf = 0;         // baseline * fx for the stereo residual of features with right_u >= 0
  SE3 initial_T_world_camera;
  // Features measured farther than this (metres) count as monocular observations: their disparity is a few
  // pixels, so a fraction of a pixel of stereo bias is a large depth error that would pull the
  // translation, while their image position still pins the rotation.
  double max_stereo_depth = std::numeric_limits<double>::infinity();
};

}  // namespace modslam
