// BRISK extractor, role F.
//
// Input:  ImageFeatureInput: a grey CV_8UC1 image and the camera that took it (nullptr = no distortion).
// Output: FeatureSet with descriptor_kind "brisk512": keypoints (raw and undistorted level-0 pixels, octave,
//         angle in [0, 360), AGAST score), 512-bit BRISK descriptors (N x 64 CV_8UC1, row i belongs to
//         keypoint i) and the scale pyramid. depth, right_u and words stay empty for later F components.
// Parameters (YAML key, default):
//   features (1000)   at most this many features, bucketed by response over a grid
//   cell_size (80)    side of the bucketing grid's cells, pixels
//   threshold (30)    AGAST detection threshold (intensity difference, 1..255)
//   octaves (3)       detection octaves; each adds an octave and an intra-octave layer (0 = one layer)
//
// OpenCV's BRISK detects AGAST corners on layers at scales 1, 1.5, 2, 3, 4, 6, ... and refines each corner's
// scale continuously between layers; cv::KeyPoint::size is 12 pixels times that scale. The layer scales are
// not a geometric series (they alternate factors 1.5 and 4/3), so the octave is derived from the size, not
// from the layer index: level = round(log(size / 12) / log(sqrt 2)), clamped, in a pyramid of 2 * octaves
// levels (at least 1) of factor sqrt(2), which puts the layers at levels 0, 1.2, 2, 3.2, 4, 5.2 and a
// refined scale at its nearest level. pyramid.scale[octave] is then the feature's scale relative to the
// finest detections within a factor 2^(1/4), the rounding of the matchers' scale prediction.
// Detection first; the detections (all scales at once) are bucketed by score over a grid of cell_size
// cells down to `features` (bucketByResponse: every cell its strongest in turn, so tracking has coverage
// everywhere the image has texture), and only those are described. BRISK drops the few whose sampling
// pattern would leave the image, so a frame can have a little fewer.
#pragma once

#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "components/features/feature_inputs.hpp"
#include "core/entities/descriptor.hpp"
#include "core/entities/feature.hpp"
#include "core/roles/roles.hpp"

namespace cv {
class BRISK;
}

namespace modslam {

class ComponentRegistry;
class Parameters;

inline const DescriptorKind kBriskDescriptorKind{"brisk512", 512, DescriptorMetric::kHamming};

struct BriskExtractorOptions {
  int features = 1000;
  int cell_size = 80;
  int threshold = 30;
  int octaves = 3;
};

class BriskExtractor : public FComponent<ImageFeatureInput> {
 public:
  // Throws ConfigError naming the key for out-of-range parameters.
  explicit BriskExtractor(Parameters& p);
  // Throws std::invalid_argument naming the option for out-of-range values.
  explicit BriskExtractor(const BriskExtractorOptions& options);

  // Registers "brisk_extractor" for FComponent<ImageFeatureInput>.
  static void registerWith(ComponentRegistry& registry);

  // Throws std::invalid_argument for an image that is not CV_8UC1; an empty image gives no features.
  // Not reentrant: one instance per thread.
  FeatureSet extract(const ImageFeatureInput& input) override;
  // kBriskDescriptorKind.
  std::optional<DescriptorKind> producedDescriptors() const override;

  const BriskExtractorOptions& options() const { return options_; }

 private:
  BriskExtractorOptions options_;
  ScalePyramid pyramid_;
  cv::Ptr<cv::BRISK> brisk_;
  std::vector<cv::KeyPoint> detected_;  // scratch reused between calls
};

}  // namespace modslam
