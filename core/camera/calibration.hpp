// Camera calibration as modslam reads it: an RGB-D camera, or a stereo rig (raw or already rectified).
// One YAML layout for all datasets and live cameras, documented in docs/calibration.md.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>
#include <variant>

#include <yaml-cpp/yaml.h>

#include "core/camera/pinhole_camera.hpp"
#include "core/camera/stereo_rectifier.hpp"

namespace modslam {

// Stereo calibration: the rig, and whether its images arrive rectified already (KITTI, synthetic) or must be
// rectified first (EuRoC). A rectified rig has equal undistorted intrinsics and T_left_right = [I | (b,0,0)].
struct StereoCalibration {
  StereoRig rig;
  bool rectified = false;
};

using CameraCalibration = std::variant<RgbdCamera, StereoCalibration>;

class CalibrationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Throws CalibrationError naming the file and the offending key.
CameraCalibration loadCalibration(const std::filesystem::path& path);
// The same layout embedded in another YAML document; `origin` names it in error messages.
CameraCalibration parseCalibration(const YAML::Node& node, const std::string& origin);
void saveCalibration(const CameraCalibration& calibration, const std::filesystem::path& path);

// The stereo camera that tracking sees: the rig itself when rectified, else the rectifier's output.
StereoCamera rectifiedStereoCamera(const StereoCalibration& calibration);

}  // namespace modslam
