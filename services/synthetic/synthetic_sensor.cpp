#include "services/synthetic/synthetic_sensor.hpp"

#include <cmath>
#include <stdexcept>

namespace modslam::synthetic {

namespace {
constexpr double kPixelNoiseGreyLevels = 2.0;
}

RgbdCamera syntheticRgbdCamera() {
  return RgbdCamera{PinholeCamera(640, 480, 525.0, 525.0, 319.5, 239.5), 5000.0, 0.08};
}

StereoCalibration syntheticStereoCalibration() {
  StereoCalibration calibration;
  calibration.rig.left = PinholeCamera(640, 480, 525.0, 525.0, 319.5, 239.5);
  calibration.rig.right = calibration.rig.left;
  calibration.rig.T_left_right = SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.11, 0.0, 0.0));
  calibration.rectified = true;
  return calibration;
}

double depthNoiseSigma(double z, double level) {
  return level * (0.0012 + 0.0019 * (z - 0.4) * (z - 0.4));
}

cv::Mat recordDepth(const cv::Mat& depth, const cv::Mat& incidence_cosine, double depth_scale, double level,
                    cv::RNG& rng) {
  if (depth.type() != CV_32FC1 || incidence_cosine.type() != CV_32FC1 ||
      depth.size() != incidence_cosine.size())
    throw std::invalid_argument("recordDepth needs CV_32FC1 depth and incidence images of one size");
  if (!(depth_scale > 0) || !(level >= 0))
    throw std::invalid_argument("recordDepth: bad depth scale or level");
  cv::Mat standard_normal(depth.size(), CV_32FC1, cv::Scalar(0));
  if (level > 0) rng.fill(standard_normal, cv::RNG::NORMAL, cv::Scalar(0.0), cv::Scalar(1.0));
  cv::Mat recorded(depth.size(), CV_16UC1);
  for (int v = 0; v < depth.rows; ++v) {
    const float* z = depth.ptr<float>(v);
    const float* cosine = incidence_cosine.ptr<float>(v);
    const float* normal = standard_normal.ptr<float>(v);
    auto* out = recorded.ptr<std::uint16_t>(v);
    for (int u = 0; u < depth.cols; ++u) {
      out[u] = 0;
      if (!(z[u] > 0) || z[u] > kMaxSensorDepth || cosine[u] < kMinIncidenceCosine) continue;
      const double units = std::round((z[u] + depthNoiseSigma(z[u], level) * normal[u]) * depth_scale);
      if (units >= 1 && units <= 65535) out[u] = static_cast<std::uint16_t>(units);
    }
  }
  return recorded;
}

void addPixelNoise(cv::Mat& image, double level, cv::RNG& rng) {
  if (image.depth() != CV_8U) throw std::invalid_argument("addPixelNoise needs an 8-bit image");
  if (!(level > 0)) return;
  // Integer noise added to integer pixels rounds exactly like adding real-valued noise and rounding after.
  cv::Mat noise(image.size(), CV_16SC(image.channels()));
  rng.fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0.0), cv::Scalar::all(kPixelNoiseGreyLevels * level));
  cv::add(image, noise, image, cv::noArray(), image.type());
}

}  // namespace modslam::synthetic
