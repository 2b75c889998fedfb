#include "components/features/rgbd_depth_association.hpp"

#include <cmath>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>

#include "core/composition/component_registry.hpp"

namespace modslam {

namespace {

constexpr const char* kName = "rgbd_depth_association";

using ConfigKeyPath = std::function<std::string(const std::string&)>;

void validate(const RgbdDepthAssociation::Options& o, const ConfigKeyPath& key_path) {
  if (!(o.min_depth > 0) || !std::isfinite(o.min_depth))
    throw ConfigError(key_path("min_depth") + ": must be a positive number of metres");
  if (!(o.max_depth > o.min_depth) || !std::isfinite(o.max_depth))
    throw ConfigError(key_path("max_depth") + ": must be a finite number of metres greater than min_depth");
}

RgbdDepthAssociation::Options readOptions(Parameters& p) {
  RgbdDepthAssociation::Options o;
  o.min_depth = p.get<double>("min_depth", o.min_depth);
  o.max_depth = p.get<double>("max_depth", o.max_depth);
  validate(o, [&](const std::string& key) { return p.keyPath(key); });
  return o;
}

// Fills depth and right_u of every feature from a depth image whose pixels are `Pixel` (times `to_metres`).
template <class Pixel>
void associate(const cv::Mat& depth_image, float to_metres, const RgbdDepthAssociation::Options& options,
               float bf, FeatureSet& features) {
  const float min_depth = static_cast<float>(options.min_depth);
  const float max_depth = static_cast<float>(options.max_depth);
  const std::size_t n = features.size();
  features.depth.assign(n, -1.0f);
  features.right_u.assign(n, -1.0f);
  for (std::size_t i = 0; i < n; ++i) {
    const Keypoint& kp = features.keypoints[i];
    // (0,0) is the centre of the top-left pixel, so the nearest pixel is floor(x + 0.5).
    const int u = static_cast<int>(std::floor(kp.raw.x() + 0.5f));
    const int v = static_cast<int>(std::floor(kp.raw.y() + 0.5f));
    if (u < 0 || v < 0 || u >= depth_image.cols || v >= depth_image.rows) continue;
    const float d = static_cast<float>(depth_image.ptr<Pixel>(v)[u]) * to_metres;
    // Written so that NaN fails the test: a 16-bit 0 (no return) gives 0 and is rejected by min_depth.
    if (!(d >= min_depth && d <= max_depth)) continue;
    features.depth[i] = d;
    features.right_u[i] = kp.undistorted.x() - bf / d;
  }
}

}  // namespace

RgbdDepthAssociation::RgbdDepthAssociation(Parameters& parameters)
    : RgbdDepthAssociation(readOptions(parameters)) {}

RgbdDepthAssociation::RgbdDepthAssociation(const Options& options) : options_(options) {
  validate(options_, [](const std::string& key) { return std::string(kName) + "." + key; });
}

FeatureSet RgbdDepthAssociation::extract(const RgbdDepthInput& input) {
  if (!input.features) throw std::invalid_argument("rgbd depth association: no features given");
  if (!input.camera) throw std::invalid_argument("rgbd depth association: no camera given");
  const PinholeCamera& camera = input.camera->camera;
  if (input.depth.cols != camera.width() || input.depth.rows != camera.height())
    throw std::invalid_argument("rgbd depth association: depth image is " + std::to_string(input.depth.cols) +
                                "x" + std::to_string(input.depth.rows) + " but the camera is " +
                                std::to_string(camera.width()) + "x" + std::to_string(camera.height()));

  FeatureSet result = *input.features;
  const float bf = static_cast<float>(input.camera->bf());
  if (input.depth.type() == CV_16UC1) {
    if (!(input.camera->depth_scale > 0))
      throw std::invalid_argument("rgbd depth association: camera depth_scale must be positive");
    associate<std::uint16_t>(input.depth, static_cast<float>(1.0 / input.camera->depth_scale), options_, bf,
                             result);
  } else if (input.depth.type() == CV_32FC1) {
    associate<float>(input.depth, 1.0f, options_, bf, result);
  } else {
    throw std::invalid_argument(
        "rgbd depth association: depth image must be CV_16UC1 or CV_32FC1, not type " +
        std::to_string(input.depth.type()));
  }
  return result;
}

void RgbdDepthAssociation::registerWith(ComponentRegistry& registry) {
  registry.add<FComponent<RgbdDepthInput>, RgbdDepthAssociation>(
      kName, "depth and virtual right u per feature from a registered depth image");
}

}  // namespace modslam
