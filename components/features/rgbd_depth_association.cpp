#include "components/features/rgbd_depth_association.hpp"

#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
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
  if (!(o.disparity_sigma > 0) || !std::isfinite(o.disparity_sigma))
    throw ConfigError(key_path("disparity_sigma") + ": must be a positive number of pixels");
}

RgbdDepthAssociation::Options readOptions(Parameters& p) {
  RgbdDepthAssociation::Options o;
  o.min_depth = p.get<double>("min_depth", o.min_depth);
  o.max_depth = p.get<double>("max_depth", o.max_depth);
  o.disparity_sigma = p.get<double>("disparity_sigma", o.disparity_sigma);
  validate(o, [&](const std::string& key) { return p.keyPath(key); });
  return o;
}

// Depth in metres at the pixel nearest to `pixel` of an image of `Pixel`s; NaN outside the image.
template <class Pixel>
float nearestDepth(const cv::Mat& image, const Eigen::Vector2f& pixel, float to_metres) {
  // (0,0) is the centre of the top-left pixel, so the nearest pixel is floor(x + 0.5).
  const int u = static_cast<int>(std::floor(pixel.x() + 0.5f));
  const int v = static_cast<int>(std::floor(pixel.y() + 0.5f));
  if (u < 0 || v < 0 || u >= image.cols || v >= image.rows) return std::numeric_limits<float>::quiet_NaN();
  return static_cast<float>(image.ptr<Pixel>(v)[u]) * to_metres;
}

// Fills depth and right_u of every feature from `depth_at(keypoint)`: metres along the colour camera's
// optical axis, anything outside [min_depth, max_depth] (0, NaN) meaning no usable measurement.
template <class DepthAt>
void associate(const DepthAt& depth_at, const RgbdDepthAssociation::Options& options, float bf,
               FeatureSet& features) {
  const float min_depth = static_cast<float>(options.min_depth);
  const float max_depth = static_cast<float>(options.max_depth);
  const std::size_t n = features.size();
  features.depth.assign(n, -1.0f);
  features.right_u.assign(n, -1.0f);
  for (std::size_t i = 0; i < n; ++i) {
    const Keypoint& kp = features.keypoints[i];
    const float d = depth_at(kp);
    // Written so that NaN fails the test: a 16-bit 0 (no return) gives 0 and is rejected by min_depth.
    if (!(d >= min_depth && d <= max_depth)) continue;
    features.depth[i] = d;
    features.right_u[i] = kp.undistorted.x() - bf / d;
  }
}

void checkDepthCamera(const cv::Mat& depth, const PinholeCamera& dc) {
  if (depth.cols != dc.width() || depth.rows != dc.height())
    throw std::invalid_argument("rgbd depth association: depth image is " + std::to_string(depth.cols) + "x" +
                                std::to_string(depth.rows) + " but the depth camera is " +
                                std::to_string(dc.width()) + "x" + std::to_string(dc.height()));
  if (depth.type() != CV_16UC1 && depth.type() != CV_32FC1)
    throw std::invalid_argument("rgbd depth association: depth image must be CV_16UC1 or CV_32FC1");
}

// Calls f(Pixel{}, to_metres) with the depth image's pixel type.
template <class F>
void withPixelType(const cv::Mat& depth, double depth_scale, const F& f) {
  if (depth.type() == CV_16UC1) {
    if (!(depth_scale > 0))
      throw std::invalid_argument("rgbd depth association: camera depth_scale must be positive");
    f(std::uint16_t{}, static_cast<float>(1.0 / depth_scale));
  } else if (depth.type() == CV_32FC1) {
    f(float{}, 1.0f);
  } else {
    throw std::invalid_argument(
        "rgbd depth association: depth image must be CV_16UC1 or CV_32FC1, not type " +
        std::to_string(depth.type()));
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
  if (!input.camera->unregistered_depth &&
      (input.depth.cols != camera.width() || input.depth.rows != camera.height()))
    throw std::invalid_argument("rgbd depth association: depth image is " + std::to_string(input.depth.cols) +
                                "x" + std::to_string(input.depth.rows) + " but the camera is " +
                                std::to_string(camera.width()) + "x" + std::to_string(camera.height()));

  FeatureSet result = *input.features;
  result.disparity_sigma = static_cast<float>(options_.disparity_sigma);
  const float bf = static_cast<float>(input.camera->bf());
  const auto& sensor = input.camera->unregistered_depth;
  if (!sensor) {
    withPixelType(input.depth, input.camera->depth_scale, [&](auto pixel, float to_metres) {
      using Pixel = decltype(pixel);
      associate([&](const Keypoint& kp) { return nearestDepth<Pixel>(input.depth, kp.raw, to_metres); },
                options_, bf, result);
    });
  } else if (sensor->T_color_depth.translation().norm() < 1e-9) {
    // The depth camera shares the colour camera's centre: a colour ray meets the same depth pixel whatever
    // the depth, so each keypoint maps straight to its depth pixel and no image warp is needed.
    checkDepthCamera(input.depth, sensor->camera);
    const Eigen::Matrix3d R_depth_color = sensor->T_color_depth.rotation().conjugate().toRotationMatrix();
    const PinholeCamera& dc = sensor->camera;
    withPixelType(input.depth, input.camera->depth_scale, [&](auto pixel, float to_metres) {
      using Pixel = decltype(pixel);
      associate(
          [&](const Keypoint& kp) {
            const Eigen::Vector3d ray_depth =
                R_depth_color * camera.unproject(kp.undistorted.cast<double>(), 1.0);
            const auto ideal = dc.project(ray_depth);
            if (!ideal) return std::numeric_limits<float>::quiet_NaN();
            const Eigen::Vector2d raw = dc.distortion().isZero() ? *ideal : dc.distort(*ideal);
            // Depth along the depth camera's axis -> along the colour camera's (the ray has colour z = 1).
            return nearestDepth<Pixel>(input.depth, raw.cast<float>(), to_metres) / float(ray_depth.z());
          },
          options_, bf, result);
    });
  } else {
    const cv::Mat& registered = registerDepth(input.depth, *input.camera);
    associate([&](const Keypoint& kp) { return nearestDepth<float>(registered, kp.raw, 1.0f); }, options_, bf,
              result);
  }
  return result;
}

const cv::Mat& RgbdDepthAssociation::registerDepth(const cv::Mat& depth, const RgbdCamera& rgbd) {
  const DepthSensor& sensor = *rgbd.unregistered_depth;
  const PinholeCamera& dc = sensor.camera;
  checkDepthCamera(depth, dc);
  const bool same_camera = rays_camera_.width() == dc.width() && rays_camera_.height() == dc.height() &&
                           rays_camera_.fx() == dc.fx() && rays_camera_.fy() == dc.fy() &&
                           rays_camera_.cx() == dc.cx() && rays_camera_.cy() == dc.cy();
  if (!same_camera || depth_rays_.empty()) {
    // Undistorting per pixel is the costly part and depends only on the depth camera.
    depth_rays_.resize(std::size_t(dc.width()) * dc.height());
    for (int v = 0; v < dc.height(); ++v)
      for (int u = 0; u < dc.width(); ++u)
        depth_rays_[std::size_t(v) * dc.width() + u] =
            dc.unproject(dc.undistort(Eigen::Vector2d(u, v)), 1.0).cast<float>();
    rays_camera_ = dc;
  }
  const PinholeCamera& cc = rgbd.camera;
  registered_.create(cc.height(), cc.width(), CV_32FC1);
  registered_.setTo(0.0f);
  const Eigen::Matrix3f R = sensor.T_color_depth.rotation().toRotationMatrix().cast<float>();
  const Eigen::Vector3f t = sensor.T_color_depth.translation().cast<float>();
  const bool distorted = !cc.distortion().isZero();
  const float to_metres = depth.type() == CV_16UC1 ? static_cast<float>(1.0 / rgbd.depth_scale) : 1.0f;
  const auto fx = float(cc.fx()), fy = float(cc.fy()), cx = float(cc.cx()), cy = float(cc.cy());
  for (int v = 0; v < depth.rows; ++v) {
    for (int u = 0; u < depth.cols; ++u) {
      const float z = depth.type() == CV_16UC1 ? float(depth.ptr<std::uint16_t>(v)[u]) * to_metres
                                               : depth.ptr<float>(v)[u];
      if (!(z > 0)) continue;  // no measurement (0 or NaN)
      const Eigen::Vector3f p = R * (depth_rays_[std::size_t(v) * depth.cols + u] * z) + t;
      if (!(p.z() > 0)) continue;
      Eigen::Vector2f pixel(fx * p.x() / p.z() + cx, fy * p.y() / p.z() + cy);
      if (distorted) pixel = cc.distort(pixel.cast<double>()).cast<float>();
      const int col = static_cast<int>(std::floor(pixel.x() + 0.5f));
      const int row = static_cast<int>(std::floor(pixel.y() + 0.5f));
      if (col < 0 || row < 0 || col >= cc.width() || row >= cc.height()) continue;
      float& target = registered_.ptr<float>(row)[col];
      if (target == 0.0f || p.z() < target) target = p.z();  // the nearer surface occludes
    }
  }
  return registered_;
}

void RgbdDepthAssociation::registerWith(ComponentRegistry& registry) {
  registry.add<FComponent<RgbdDepthInput>, RgbdDepthAssociation>(
      kName, "depth and virtual right u per feature from a registered depth image");
}

}  // namespace modslam
