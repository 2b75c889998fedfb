// Inputs of the mapping group's triangulation slots: the C1 epipolar matcher and the X landmark triangulator
// that turns its matches into new landmarks. Both look at one pair of keyframes: keyframe 1 is the new
// keyframe (C1 `query`), keyframe 2 one of its covisible neighbours (C1 `train`).
#pragma once

#include <vector>

#include "components/features/feature_grid.hpp"
#include "core/camera/pinhole_camera.hpp"
#include "core/correspondence/correspondences.hpp"
#include "core/entities/feature.hpp"
#include "core/geometry/se3.hpp"

namespace modslam {

// Epipolar search between two keyframes seen by the same ideal (undistorted) camera.
struct EpipolarMatchInput {
  const FeatureSet* features1 = nullptr;
  const FeatureSet* features2 = nullptr;
  // Optional index over features2 (the only set searched spatially); built by the matcher when null.
  const FeatureGrid* grid2 = nullptr;
  const PinholeCamera* camera = nullptr;
  SE3 T_world_camera1;
  SE3 T_world_camera2;
  // Optional: features that already observe a landmark (or are otherwise not to be triangulated).
  const std::vector<bool>* taken1 = nullptr;
  const std::vector<bool>* taken2 = nullptr;
};

// Triangulation of C1 matches between the same two keyframes. Features with right_u >= 0 and depth > 0
// (stereo or RGB-D) may be placed from their depth instead when it sees the point under a wider angle.
struct TriangulationInput {
  const FeatureSet* features1 = nullptr;
  const FeatureSet* features2 = nullptr;
  const PinholeCamera* camera = nullptr;
  double bf = 0;  // baseline * fx of the (real or virtual) stereo pair; 0 for monocular
  SE3 T_world_camera1;
  SE3 T_world_camera2;
  const CorrespondenceSet<C1FeatureFeature>* matches = nullptr;  // query in features1, train in features2
};

}  // namespace modslam
