// Feature F: the lowest-level thing extracted from a measurement. Features of one frame are kept as a
// FeatureSet (structure of arrays) because every consumer works on all of them at once and descriptor
// matching wants the descriptors contiguous.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/entities/descriptor.hpp"
#include "core/entities/ids.hpp"

namespace modslam {

struct Keypoint {
  Eigen::Vector2f raw;          // pixel in the image as captured (distorted)
  Eigen::Vector2f undistorted;  // pixel in the ideal pinhole image (what geometry uses)
  float angle_deg = -1;         // orientation, degrees in [0, 360); < 0 when the detector has none
  float response = 0;
  int octave = 0;  // pyramid level the feature was detected at
};

// Scale pyramid the features were detected in; matchers derive search radii and scale checks from it.
struct ScalePyramid {
  int levels = 1;
  float scale_factor = 1.0f;
  std::vector<float> scale;   // scale[i] = scale_factor^i
  std::vector<float> sigma2;  // squared scale, the measurement variance at level i (in level-0 pixels^2)

  static ScalePyramid make(int levels, float scale_factor);
};

struct FeatureSet {
  // What the descriptor rows are (name, length in bits, metric). Components that compare descriptors read
  // the length and metric from here, and refuse a kind they cannot handle at start-up (Component).
  DescriptorKind descriptor_kind;
  ScalePyramid pyramid;
  std::vector<Keypoint> keypoints;
  cv::Mat descriptors;  // one row per keypoint; binary kinds: CV_8UC1, descriptor_kind.bytes() columns

  // Filled by a depth-association F component; same length as keypoints once present.
  std::vector<float> depth;    // metres along z; <= 0 means none
  std::vector<float> right_u;  // right-image u (real stereo or virtual from depth); < 0 means none
  // Standard deviation of the disparity u - right_u, in level-0 pixels, when the sensor gives every feature
  // the same (structured-light depth: its noise is constant in disparity, quadratic in depth); 0 means it
  // is that of the feature's position at its octave (stereo matching at that pyramid level).
  float disparity_sigma = 0;

  // Filled by a visual-word F component when present (same length as keypoints).
  std::vector<WordId> words;

  std::size_t size() const { return keypoints.size(); }
  bool hasDepth(FeatureIndex i) const { return i < depth.size() && depth[i] > 0; }
  // 1 / sigma^2 of feature i's disparity (see disparity_sigma); 1 without a pyramid.
  double disparityInformation(FeatureIndex i) const {
    if (disparity_sigma > 0) return 1.0 / (double(disparity_sigma) * disparity_sigma);
    const int octave = keypoints[i].octave;
    return octave >= 0 && std::size_t(octave) < pyramid.sigma2.size() ? 1.0 / pyramid.sigma2[octave] : 1.0;
  }
};

}  // namespace modslam
