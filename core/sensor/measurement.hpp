// Raw measurements z_t as they enter the system, before any component has looked at them. A frame carries
// its sequence number so later stages and logs can name it.
#pragma once

#include <cstdint>
#include <variant>

#include <opencv2/core.hpp>

namespace modslam {

// Colour (CV_8UC3 BGR or CV_8UC1 grey) with a registered depth image (CV_16UC1 in the camera's depth units,
// or CV_32FC1 in metres). Zero or non-finite depth means "no measurement".
struct RgbdFrame {
  double stamp = 0;  // sensor time, seconds
  std::uint64_t sequence = 0;
  cv::Mat color;
  cv::Mat depth;
};

// A stereo pair of grey images (CV_8UC1); rectified or raw as the camera configuration says.
struct StereoFrame {
  double stamp = 0;
  std::uint64_t sequence = 0;
  cv::Mat left;
  cv::Mat right;
};

using SensorFrame = std::variant<RgbdFrame, StereoFrame>;

inline double stampOf(const SensorFrame& frame) {
  return std::visit([](const auto& f) { return f.stamp; }, frame);
}

}  // namespace modslam
