// Rectifies a calibrated (distorted, non-parallel) stereo pair into a row-aligned pair with one shared
// pinhole camera, so that stereo matching can search along image rows. Wraps OpenCV's stereoRectify and
// precomputes the remap tables once per calibration.
#pragma once

#include <opencv2/core.hpp>

#include "core/camera/pinhole_camera.hpp"
#include "core/geometry/se3.hpp"

namespace modslam {

// Two calibrated cameras of one rig; T_left_right maps points from the right camera frame into the left.
struct StereoRig {
  PinholeCamera left;
  PinholeCamera right;
  SE3 T_left_right;
};

class StereoRectifier {
 public:
  explicit StereoRectifier(const StereoRig& rig);

  // The rectified camera (same intrinsics for both images, zero distortion) and its baseline in metres.
  const StereoCamera& rectifiedCamera() const { return rectified_; }
  // Rotation from the original left camera frame to the rectified left frame; poses estimated in the
  // rectified frame are mapped back with it.
  const Eigen::Matrix3d& leftRectificationRotation() const { return rotation_left_; }

  void rectify(const cv::Mat& left_raw, const cv::Mat& right_raw, cv::Mat& left_out,
               cv::Mat& right_out) const;

 private:
  StereoCamera rectified_;
  Eigen::Matrix3d rotation_left_;
  // Fixed-point maps (CV_16SC2 + interpolation table): remap reads half the bytes of float maps.
  cv::Mat map_left_x_, map_left_y_, map_right_x_, map_right_y_;
};

}  // namespace modslam
