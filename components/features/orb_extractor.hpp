// ORB extractor, role F.
//
// Input:  ImageFeatureInput: a grey CV_8UC1 image and the camera that took it (nullptr = no distortion).
// Output: FeatureSet with descriptor_kind "orb256": keypoints (raw and undistorted level-0 pixels, octave,
//         angle in [0, 360), FAST response), 256-bit descriptors (N x 32 CV_8UC1, row i belongs to
//         keypoint i) and the scale pyramid. depth, right_u and words stay empty for later F components to
//         fill.
// Parameters (YAML key, default):
//   features (1000)          number of features wanted over all levels
//   levels (8)               pyramid levels
//   scale_factor (1.2)       scale between consecutive levels
//   fast_threshold (20)      FAST threshold tried first in every grid cell
//   min_fast_threshold (7)   FAST threshold in cells where the first found nothing
//   cell_size (30)           side of the grid cells of the adaptive threshold, pixels
//   patch_size (31)          diameter of the orientation disc, odd (the descriptor patch is fixed, see below)
//   edge_threshold (16)      border of each level where nothing is detected; >= patch_size / 2 + 1 so
//                            that every orientation disc lies inside the level image
//
// Pipeline per level: FAST with the adaptive per-cell threshold, quadtree distribution to the level's share
// of `features`, intensity-centroid orientation, then OpenCV's ORB descriptor (cv::ORB::compute with these
// keypoints and angles: its learned 31x31 rotated-BRIEF pattern on the level smoothed 7x7, sigma 2).
// The pyramid is built the way cv::ORB builds its own (same level sizes, INTER_LINEAR_EXACT from the level
// above), so the descriptors are bit-identical to cv::ORB::compute on the input image for the same keypoints
// (pt = level pixel * scale[octave], octave, angle). That is the descriptor every DBoW2 ORB vocabulary
// (ORB-SLAM2's ORBvoc.txt, dbow2_small_vocab) was trained on, so those vocabularies apply to these features.
// The rotated pattern reaches 18 pixels from its keypoint, so a keypoint closer than that to a level's edge
// (possible with edge_threshold < 18) has a few tests in the reflect-101 border cv::ORB adds to every level.
#pragma once

#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "components/features/feature_inputs.hpp"
#include "core/entities/feature.hpp"
#include "core/roles/roles.hpp"

namespace cv {
class ORB;
}

namespace modslam {

class ComponentRegistry;
class Parameters;

struct OrbExtractorOptions {
  int features = 1000;
  int levels = 8;
  float scale_factor = 1.2f;
  int fast_threshold = 20;
  int min_fast_threshold = 7;
  int cell_size = 30;
  int patch_size = 31;
  int edge_threshold = 16;
};

// One extraction together with the image pyramid it ran on.
struct OrbExtraction {
  FeatureSet features;
  // pyramid[i] is the (unblurred) input scaled to octave i, i.e. by 1 / features.pyramid.scale[i] with sizes
  // rounded to whole pixels (bilinear, INTER_LINEAR_EXACT, from level i - 1, as cv::ORB builds its levels). A
  // stereo matcher refines matches on these (a SAD window at the keypoint's octave) without rebuilding them.
  // A level-i pixel (x, y) lies at ((x + 0.5) * W0 / Wi - 0.5, (y + 0.5) * H0 / Hi - 0.5) in the input (W, H
  // = level widths and heights), which is how keypoints are mapped back. The levels are views into one buffer
  // with a common row stride, owned by these Mats alone.
  std::vector<cv::Mat> pyramid;
};

class OrbExtractor : public FComponent<ImageFeatureInput> {
 public:
  // Throws ConfigError naming the key for out-of-range parameters.
  explicit OrbExtractor(Parameters& p);
  // Throws std::invalid_argument naming the option for out-of-range values.
  explicit OrbExtractor(const OrbExtractorOptions& options);

  // Registers "orb_extractor" for FComponent<ImageFeatureInput>.
  static void registerWith(ComponentRegistry& registry);

  // Throws std::invalid_argument for an image that is not CV_8UC1; an empty image gives no features.
  // Not reentrant: one instance per thread (it reuses scratch buffers between calls).
  FeatureSet extract(const ImageFeatureInput& input) override;
  // kOrbDescriptorKind.
  std::optional<DescriptorKind> producedDescriptors() const override;
  // The same features plus the pyramid they were detected in (a fresh allocation each call, the caller's
  // to keep).
  OrbExtraction extractWithPyramid(const ImageFeatureInput& input);

  const OrbExtractorOptions& options() const { return options_; }
  // The share of `features` each level aims for, proportional to the level's area. A level that cannot
  // fill its share (too little texture, too small) passes the rest on to the next level.
  const std::vector<int>& featuresPerLevel() const { return features_per_level_; }

 private:
  void detect(const cv::Mat& level, const cv::Rect& region);
  float orientation(const cv::Mat& level, int x, int y) const;

  OrbExtractorOptions options_;
  ScalePyramid scales_;
  std::vector<int> features_per_level_;
  std::vector<int> disc_half_width_;  // half-width of the orientation disc per row offset 0..radius
  cv::Ptr<cv::ORB> descriptor_;       // computes the descriptors only; its detector settings are unused

  // Scratch reused between calls, which saves the page faults of fresh buffers on every frame.
  std::vector<cv::KeyPoint> candidates_;
  std::vector<cv::KeyPoint> fast_output_;
  std::vector<cv::KeyPoint> level_keypoints_;
  cv::Mat level_descriptors_;
};

}  // namespace modslam
