#include "components/features/brisk_extractor.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

#include <opencv2/features2d.hpp>

#include "components/features/extractor_support.hpp"
#include "core/composition/component_registry.hpp"
#include "core/composition/parameters.hpp"

namespace modslam {
namespace {

// cv::KeyPoint::size of a BRISK keypoint at scale 1 (BRISK's basic size: its sampling pattern's diameter
// there), the size of the finest detections.
constexpr float kFinestSize = 12.0f;

// The first option out of range, as (key, what it must be).
std::optional<std::pair<const char*, const char*>> violation(const BriskExtractorOptions& o) {
  if (o.features < 1 || o.features > 100000) return {{"features", "an integer in [1, 100000]"}};
  if (o.cell_size < 8 || o.cell_size > 1024) return {{"cell_size", "an integer in [8, 1024]"}};
  if (o.threshold < 1 || o.threshold > 255) return {{"threshold", "an integer in [1, 255]"}};
  if (o.octaves < 0 || o.octaves > 8) return {{"octaves", "an integer in [0, 8]"}};
  return std::nullopt;
}

const BriskExtractorOptions& checked(const BriskExtractorOptions& options) {
  if (const auto v = violation(options))
    throw std::invalid_argument(std::string("brisk_extractor option ") + v->first + ": must be " + v->second);
  return options;
}

BriskExtractorOptions readOptions(Parameters& p) {
  const BriskExtractorOptions defaults;
  BriskExtractorOptions o;
  o.features = p.get<int>("features", defaults.features);
  o.cell_size = p.get<int>("cell_size", defaults.cell_size);
  o.threshold = p.get<int>("threshold", defaults.threshold);
  o.octaves = p.get<int>("octaves", defaults.octaves);
  if (const auto v = violation(o)) throw ConfigError(p.keyPath(v->first) + ": must be " + v->second);
  return o;
}

}  // namespace

BriskExtractor::BriskExtractor(Parameters& p) : BriskExtractor(readOptions(p)) {}

BriskExtractor::BriskExtractor(const BriskExtractorOptions& options)
    : options_(checked(options)),
      pyramid_(ScalePyramid::make(std::max(1, 2 * options.octaves), std::sqrt(2.0f))),
      brisk_(cv::BRISK::create(options.threshold, options.octaves)) {}

void BriskExtractor::registerWith(ComponentRegistry& registry) {
  registry.add<FComponent<ImageFeatureInput>, BriskExtractor>(
      "brisk_extractor",
      "BRISK: AGAST corners in scale space, grid-bucketed by score, with OpenCV's 512-bit BRISK descriptor");
}

std::optional<DescriptorKind> BriskExtractor::producedDescriptors() const {
  return kBriskDescriptorKind;
}

FeatureSet BriskExtractor::extract(const ImageFeatureInput& input) {
  const cv::Mat& grey = input.grey;
  requireGreyImage(grey, "brisk_extractor");
  if (grey.empty())
    return featureSetFromDetections(kBriskDescriptorKind, pyramid_, {}, {}, cv::Mat(), nullptr);

  detected_.clear();
  brisk_->detect(grey, detected_);
  std::vector<cv::KeyPoint> kept;
  const std::vector<int> selected =
      bucketByResponse(detected_, grey.size(), options_.features, options_.cell_size);
  kept.reserve(selected.size());
  for (int i : selected)
    kept.push_back(detected_[static_cast<std::size_t>(i)]);
  // compute() sets each keypoint's orientation and removes, in order, those too close to the border for
  // its pattern; `kept` then lists exactly the described keypoints, row for row.
  cv::Mat descriptors;
  brisk_->compute(grey, kept, descriptors);

  std::vector<int> octaves;
  octaves.reserve(kept.size());
  for (const cv::KeyPoint& kp : kept)
    octaves.push_back(pyramidLevelOfSize(kp.size, kFinestSize, pyramid_));
  return featureSetFromDetections(kBriskDescriptorKind, pyramid_, kept, octaves, descriptors, input.camera);
}

}  // namespace modslam
