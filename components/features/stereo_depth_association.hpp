// StereoDepthAssociation — role F: gives each left feature of a rectified stereo pair the sub-pixel u of its
// match in the right image and the depth that disparity implies (a C1 left-right search kept inside the F
// component, because its result is a property of the left features, not a correspondence anyone stores).
//
//   inputs:     StereoDepthInput: features of both images (binary descriptors of one kind) (undistorted ==
//   raw on rectified images), both
//               rectified grey images (CV_8UC1, for the patch refinement) and the rectified StereoCamera.
//   output:     FeatureSet: a copy of the left features with `right_u` (sub-pixel right-image u) and `depth`
//               = bf / (u_left - right_u) in metres; both are -1 for features without an accepted match.
//   parameters: max_descriptor_distance (0.293 of the descriptor's bits: 75 of ORB's 256), min_depth (0.1 m),
//   max_depth (20 m),
//               patch_radius (5) and search_radius (5) in pixels of the feature's octave,
//               min_patch_correlation (0.8).
//
// Per left feature: the right features on its row band (|v_r - v_l| <= 2 * scale of the right octave), at an
// octave at most one away and with a disparity giving a depth in [min_depth, max_depth], are compared by
// Hamming distance; the best one under max_descriptor_distance seeds a correlation of a (2 * patch_radius +
// 1)^2 patch along the row over +-search_radius steps, sampled at the left feature's octave scale (what the
// pyramid level would show, computed only where needed). A parabola through the three lowest SAD costs gives
// the sub-pixel disparity, and a second, recentred pass removes most of the parabola's pull towards whole
// steps. A match is dropped when its minimum lies on the window's edge, the parabola vertex is outside [-1,
// 1], the patches' zero-mean normalised correlation is below min_patch_correlation (the best offset is merely
// the least bad one: a descriptor false match), or its patch cost exceeds 1.5 * 1.4 * the median cost of the
// frame's matches (occlusion, repeated texture).
//
// extract() keeps no state between calls, so one instance may serve several threads.
#pragma once

#include "components/features/feature_inputs.hpp"
#include "core/composition/parameters.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

class ComponentRegistry;

class StereoDepthAssociation : public FComponent<StereoDepthInput> {
 public:
  struct Options {
    // A fraction of the descriptor's bits (round(0.293 * 256) = 75), midway between ORB-SLAM-style "high"
    // (100 of 256) and "low" (50) thresholds: stereo views are nearly the same viewpoint, so a true match is
    // close, but rectification and the other camera's noise cost some bits.
    double max_descriptor_distance = 0.293;
    double min_depth = 0.1;
    // Beyond this the disparity is a few pixels and a sub-pixel error is a large depth error.
    double max_depth = 20.0;
    int patch_radius = 5;
    int search_radius = 5;
    // On EuRoC V1_01 this keeps all but one of the matches the other checks accept, while it cuts the
    // associations between two unrelated synthetic images from 15% to 2% of the features.
    double min_patch_correlation = 0.8;
    // Left features whose corner the right detector missed (about half of them on outdoor images) are
    // searched for along their row by patch correlation, within the disparities of matched neighbours.
    bool row_search = true;
    // Without a descriptor match to vouch for it, a row-search peak must correlate this well.
    double min_search_correlation = 0.8;
  };

  // Both throw ConfigError naming the offending key.
  explicit StereoDepthAssociation(Parameters& parameters);
  explicit StereoDepthAssociation(const Options& options);

  // Throws std::invalid_argument when an input is missing or inconsistent: descriptors that are not binary
  // rows of their kind, one per keypoint, left and right of different kinds, images that are not CV_8UC1 of
  // the camera's size, octaves outside the pyramid.
  FeatureSet extract(const StereoDepthInput& input) override;
  std::string descriptorRefusal(const DescriptorKind& kind) const override;

  const Options& options() const { return options_; }

  static void registerWith(ComponentRegistry& registry);

 private:
  Options options_;
};

}  // namespace modslam
