// AKAZE extractor, role F.
//
// Input:  ImageFeatureInput: a grey CV_8UC1 image and the camera that took it (nullptr = no distortion).
// Output: FeatureSet with descriptor_kind "akaze486": keypoints (raw and undistorted level-0 pixels, octave,
//         angle in [0, 360), Hessian response), full-size MLDB descriptors (486 bits in N x 61 CV_8UC1, row i
//         belongs to keypoint i, the two padding bits of the last byte zero) and the scale pyramid. depth,
//         right_u and words stay empty for later F components.
// Parameters (YAML key, default):
//   features (1000)     at most this many features, bucketed by response over a grid
//   cell_size (80)      side of the bucketing grid's cells, pixels
//   threshold (0.001)   detector response threshold (determinant of the Hessian, image scaled to [0, 1])
//   octaves (4)         octaves of the nonlinear scale space
//   sublevels (4)       evolutions per octave
//
// OpenCV's AKAZE detects Hessian extrema in a nonlinear scale space whose evolutions have scales
// sigma_0 * 2^(e / sublevels), e = 0 .. octaves * sublevels - 1, and reports the evolution of each keypoint
// as cv::KeyPoint::class_id (its size is proportional to the evolution's sigma). That structure is exactly a
// pyramid of octaves * sublevels levels of factor 2^(1 / sublevels), so the octave is the evolution index:
// pyramid.scale[octave] is the keypoint's scale relative to the finest evolution with no rounding. The
// descriptor is MLDB on 3 channels (intensity and both gradients) at full size, rotation invariant.
// AKAZE builds its scale space once per call, so the whole image is detected and described in one pass
// (describing only the kept features would build it twice) and the detections are then bucketed by
// response over a grid of cell_size cells down to `features` (bucketByResponse: every cell its strongest in
// turn, so tracking has coverage everywhere the image has texture), keeping their descriptor rows.
#pragma once

#include <optional>

#include <opencv2/core.hpp>

#include "components/features/feature_inputs.hpp"
#include "core/entities/descriptor.hpp"
#include "core/entities/feature.hpp"
#include "core/roles/roles.hpp"

namespace cv {
class AKAZE;
}

namespace modslam {

class ComponentRegistry;
class Parameters;

inline const DescriptorKind kAkazeDescriptorKind{"akaze486", 486, DescriptorMetric::kHamming};

struct AkazeExtractorOptions {
  int features = 1000;
  int cell_size = 80;
  double threshold = 0.001;
  int octaves = 4;
  int sublevels = 4;
};

class AkazeExtractor : public FComponent<ImageFeatureInput> {
 public:
  // Throws ConfigError naming the key for out-of-range parameters.
  explicit AkazeExtractor(Parameters& p);
  // Throws std::invalid_argument naming the option for out-of-range values.
  explicit AkazeExtractor(const AkazeExtractorOptions& options);

  // Registers "akaze_extractor" for FComponent<ImageFeatureInput>.
  static void registerWith(ComponentRegistry& registry);

  // Throws std::invalid_argument for an image that is not CV_8UC1; an empty image gives no features.
  // Not reentrant: one instance per thread.
  FeatureSet extract(const ImageFeatureInput& input) override;
  // kAkazeDescriptorKind.
  std::optional<DescriptorKind> producedDescriptors() const override;

  const AkazeExtractorOptions& options() const { return options_; }

 private:
  AkazeExtractorOptions options_;
  ScalePyramid pyramid_;
  cv::Ptr<cv::AKAZE> akaze_;
};

}  // namespace modslam
