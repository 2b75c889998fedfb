// Pinhole camera with radial-tangential (OpenCV "plumb bob") distortion, and the RGB-D and rectified-stereo
// cameras built on it.
//
// Pixel coordinates follow OpenCV: (0,0) is the centre of the top-left pixel, u to the right, v down; camera
// frame x right, y down, z forward. `project`/`unproject` work on *undistorted* pixels; `distort`/`undistort`
// convert between the raw image and that ideal pinhole image.
#pragma once

#include <array>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "core/geometry/se3.hpp"

namespace modslam {

struct RadTanDistortion {
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;
  bool isZero() const { return k1 == 0 && k2 == 0 && p1 == 0 && p2 == 0 && k3 == 0; }
  std::array<double, 5> asOpenCv() const { return {k1, k2, p1, p2, k3}; }
};

class PinholeCamera {
 public:
  PinholeCamera() = default;
  PinholeCamera(int width, int height, double fx, double fy, double cx, double cy,
                RadTanDistortion distortion = {});

  int width() const { return width_; }
  int height() const { return height_; }
  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }
  const RadTanDistortion& distortion() const { return distortion_; }
  Eigen::Matrix3d intrinsicMatrix() const;

  // Point in the camera frame -> ideal (undistorted) pixel. Points at or behind the camera give nullopt.
  std::optional<Eigen::Vector2d> project(const Eigen::Vector3d& p_camera) const;
  // Ideal pixel + depth along the optical axis (z) -> point in the camera frame.
  Eigen::Vector3d unproject(const Eigen::Vector2d& pixel, double depth) const;

  // Raw (distorted) pixel -> ideal pixel, by fixed-point iteration on the normalised plane.
  Eigen::Vector2d undistort(const Eigen::Vector2d& raw_pixel) const;
  // Ideal pixel -> raw pixel (closed form).
  Eigen::Vector2d distort(const Eigen::Vector2d& ideal_pixel) const;
  void undistortInPlace(std::vector<Eigen::Vector2d>& pixels) const;

  bool isInImage(const Eigen::Vector2d& pixel, double border = 0.0) const;

 private:
  int width_ = 0, height_ = 0;
  double fx_ = 1, fy_ = 1, cx_ = 0, cy_ = 0;
  RadTanDistortion distortion_;
};

// A depth sensor whose images are not registered to the colour image (raw Kinect streams, 7-Scenes): its
// own intrinsics and its pose in the colour camera frame. Depth association registers its images into the
// colour camera before reading depth at the keypoints.
struct DepthSensor {
  PinholeCamera camera;
  SE3 T_color_depth;  // maps points from the depth camera frame into the colour camera frame
};

// RGB-D: a colour camera with a depth image. `depth_scale` converts stored depth units to metres (TUM/Bonn
// 5000 per metre, 7-Scenes 1000). `baseline` is the virtual stereo baseline that turns depth into a
// right-image coordinate u_r = u - bf / d, which lets the stereo residual serve RGB-D too. Without
// `unregistered_depth` the depth image is registered to the raw colour image pixel for pixel.
struct RgbdCamera {
  RgbdCamera() = default;
  RgbdCamera(PinholeCamera camera_, double depth_scale_ = 5000.0, double baseline_ = 0.08,
             std::optional<DepthSensor> unregistered_depth_ = std::nullopt)
      : camera(std::move(camera_)),
        depth_scale(depth_scale_),
        baseline(baseline_),
        unregistered_depth(std::move(unregistered_depth_)) {}

  PinholeCamera camera;
  double depth_scale = 5000.0;
  double baseline = 0.08;
  std::optional<DepthSensor> unregistered_depth;
  double bf() const { return baseline * camera.fx(); }
};

// A rectified stereo pair: both images share `camera` (no distortion) and differ by `baseline` along x.
struct StereoCamera {
  PinholeCamera camera;
  double baseline = 0.1;
  double bf() const { return baseline * camera.fx(); }
};

}  // namespace modslam
