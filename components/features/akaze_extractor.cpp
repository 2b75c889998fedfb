#include "components/features/akaze_extractor.hpp"

#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/features2d.hpp>

#include "components/features/extractor_support.hpp"
#include "core/composition/component_registry.hpp"
#include "core/composition/parameters.hpp"

namespace modslam {
namespace {

// The first option out of range, as (key, what it must be).
std::optional<std::pair<const char*, const char*>> violation(const AkazeExtractorOptions& o) {
  if (o.features < 1 || o.features > 100000) return {{"features", "an integer in [1, 100000]"}};
  if (o.cell_size < 8 || o.cell_size > 1024) return {{"cell_size", "an integer in [8, 1024]"}};
  if (!(o.threshold > 0 && o.threshold < 1)) return {{"threshold", "greater than 0 and less than 1"}};
  if (o.octaves < 1 || o.octaves > 8) return {{"octaves", "an integer in [1, 8]"}};
  if (o.sublevels < 1 || o.sublevels > 8) return {{"sublevels", "an integer in [1, 8]"}};
  return std::nullopt;
}

const AkazeExtractorOptions& checked(const AkazeExtractorOptions& options) {
  if (const auto v = violation(options))
    throw std::invalid_argument(std::string("akaze_extractor option ") + v->first + ": must be " + v->second);
  return options;
}

AkazeExtractorOptions readOptions(Parameters& p) {
  const AkazeExtractorOptions defaults;
  AkazeExtractorOptions o;
  o.features = p.get<int>("features", defaults.features);
  o.cell_size = p.get<int>("cell_size", defaults.cell_size);
  o.threshold = p.get<double>("threshold", defaults.threshold);
  o.octaves = p.get<int>("octaves", defaults.octaves);
  o.sublevels = p.get<int>("sublevels", defaults.sublevels);
  if (const auto v = violation(o)) throw ConfigError(p.keyPath(v->first) + ": must be " + v->second);
  return o;
}

}  // namespace

AkazeExtractor::AkazeExtractor(Parameters& p) : AkazeExtractor(readOptions(p)) {}

AkazeExtractor::AkazeExtractor(const AkazeExtractorOptions& options)
    : options_(checked(options)),
      pyramid_(ScalePyramid::make(options.octaves * options.sublevels,
                                  static_cast<float>(std::pow(2.0, 1.0 / options.sublevels)))),
      // Descriptor size 0 is the full 486 bits; 3 channels: intensity and both gradients.
      akaze_(cv::AKAZE::create(cv::AKAZE::DESCRIPTOR_MLDB, 0, 3, static_cast<float>(options.threshold),
                               options.octaves, options.sublevels, cv::KAZE::DIFF_PM_G2)) {}

void AkazeExtractor::registerWith(ComponentRegistry& registry) {
  registry.add<FComponent<ImageFeatureInput>, AkazeExtractor>(
      "akaze_extractor",
      "AKAZE: Hessian extrema in a nonlinear scale space, grid-bucketed by response, with OpenCV's 486-bit "
      "MLDB "
      "descriptor");
}

std::optional<DescriptorKind> AkazeExtractor::producedDescriptors() const {
  return kAkazeDescriptorKind;
}

FeatureSet AkazeExtractor::extract(const ImageFeatureInput& input) {
  const cv::Mat& grey = input.grey;
  requireGreyImage(grey, "akaze_extractor");
  if (grey.empty())
    return featureSetFromDetections(kAkazeDescriptorKind, pyramid_, {}, {}, cv::Mat(), nullptr);

  std::vector<cv::KeyPoint> detected;
  cv::Mat all_descriptors;
  akaze_->detectAndCompute(grey, cv::noArray(), detected, all_descriptors);
  const std::vector<int> selected =
      bucketByResponse(detected, grey.size(), options_.features, options_.cell_size);

  std::vector<cv::KeyPoint> kept;
  std::vector<int> octaves;
  cv::Mat descriptors(static_cast<int>(selected.size()), all_descriptors.cols, all_descriptors.type());
  kept.reserve(selected.size());
  octaves.reserve(selected.size());
  for (std::size_t k = 0; k < selected.size(); ++k) {
    const cv::KeyPoint& kp = detected[static_cast<std::size_t>(selected[k])];
    kept.push_back(kp);
    octaves.push_back(kp.class_id);  // the evolution index (see the header)
    all_descriptors.row(selected[k]).copyTo(descriptors.row(static_cast<int>(k)));  // sizes checked below
  }
  return featureSetFromDetections(kAkazeDescriptorKind, pyramid_, kept, octaves, descriptors, input.camera);
}

}  // namespace modslam
