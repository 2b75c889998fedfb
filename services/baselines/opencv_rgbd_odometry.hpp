// OpenCV RGB-D odometry as a peer baseline: what an off-the-shelf dense frame-to-frame odometry (OpenCV
// 4.6 contrib `rgbd` module) makes of the same sequences, for comparison with modslam in accuracy and cost.
// It is not a modslam component: it fills no role slot, sees no map and never closes a loop.
//
//   kinds:      kRgbd     cv::rgbd::RgbdOdometry    (dense photometric + depth, Steinbruecker et al. 2011)
//               kIcp      cv::rgbd::ICPOdometry     (projective point-to-plane ICP, KinectFusion style)
//               kFastIcp  cv::rgbd::FastICPOdometry (the kinfu ICP: bilateral-filtered depth, normals)
//   inputs:     an RGB-D dataset (services/datasets), read in order from frame 0. Each frame is given to
//               OpenCV as it asks: an 8-bit grey image (BGR colour converted; kRgbd only, the ICP kinds
//               read no image) and CV_32FC1 depth in metres (stored units / depth_scale). Missing depth
//               (0 or non-finite) becomes NaN for RgbdOdometry and ICPOdometry (the rgbd module's own
//               convention, rescaleDepth) and 0 for FastICPOdometry (kinfu tests z != 0). The camera
//               matrix is the calibration's pinhole intrinsics. A camera with lens distortion has its
//               images undistorted first (bilinear for the image, nearest for depth). A camera whose depth
//               is not registered to colour (7-Scenes): kRgbd registers depth into the colour image with
//               cv::rgbd::registerDepth; the ICP kinds, which need no colour, run on the depth camera's
//               own images and intrinsics and their motion is moved into the colour camera frame with
//               T_color_depth.
//   output:     OdometryBaselineRun: T_world_camera (TUM convention, colour camera) of every frame with an
//               estimate. The chain starts at identity for frame 0, not at the ground truth: ATE alignment
//               removes the offset. T_world_cam(k) = T_world_cam(k-1) * T_prev_cur, where OpenCV's
//               compute(src = k-1, dst = k) returns Rt with p_dst = Rt p_src, i.e. Rt = T_cur_prev, so
//               T_prev_cur = Rt^-1 (checked against ground truth in tests/services). When compute()
//               returns false (or a non-finite Rt) the frame gets no pose in the trajectory, its pose is
//               held (T_prev_cur = identity: the motion of that step is lost) and it is counted in
//               `failures`; the next step still compares it with its successor (a frame without depth
//               thus fails two steps).
//   parameters: each class's defaults (RgbdOdometry / ICPOdometry: depth 0-4 m, max depth difference
//               0.07 m, 7% of the pixels, iterations 7,7,7,10 on 4 levels, and results over 0.15 m or 15
//               degrees per frame rejected; FastICPOdometry: max distance 0.07 m, normals within 30 degrees,
//               bilateral sigma 0.04 m / 4.5 px, kernel 7, iterations 7,7,7,10), plus the camera matrix.
//
// Cost: each new frame is converted and its OpenCV cache (pyramids, clouds, gradients, normals) prepared
// once, for both its roles (dst now, src at the next step), then compute() runs on the two cached frames,
// so one step costs one frame's preparation and one alignment. FastICPOdometry's prepareFrameCache always
// rebuilds, and its compute() prepares both frames again; the baseline calls its alignment on the cached
// frames directly (a subclass reaching the protected computeImpl) so that it, too, prepares each frame
// once. OpenCV runs its parallel loops on every core (cv::getNumThreads()), as an application would.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "core/camera/pinhole_camera.hpp"
#include "core/geometry/trajectory.hpp"
#include "core/sensor/measurement.hpp"
#include "services/datasets/dataset.hpp"

namespace modslam {

enum class OdometryBaselineKind { kRgbd, kIcp, kFastIcp };

// "opencv_rgbd_odometry", "opencv_icp_odometry", "opencv_fast_icp_odometry".
std::string odometryBaselineName(OdometryBaselineKind kind);

// Frame-to-frame OpenCV odometry over a stream of RGB-D frames of one camera, in order.
class OpenCvRgbdOdometry {
 public:
  struct Step {
    bool first = false;      // the first frame: nothing to compare with, no motion
    bool estimated = false;  // compute() succeeded; T_previous_current is its estimate
    SE3 T_previous_current;  // identity unless estimated
  };

  // Throws std::invalid_argument for a camera OpenCV cannot use (no size, non-positive depth scale).
  OpenCvRgbdOdometry(const RgbdCamera& camera, OdometryBaselineKind kind);
  ~OpenCvRgbdOdometry();
  OpenCvRgbdOdometry(const OpenCvRgbdOdometry&) = delete;
  OpenCvRgbdOdometry& operator=(const OpenCvRgbdOdometry&) = delete;

  // Prepares the frame and, for every frame but the first, estimates its motion from the previous one.
  // Throws std::invalid_argument for a frame of the wrong size or type.
  Step track(const RgbdFrame& frame);

  OdometryBaselineKind kind() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct OdometryBaselineRun {
  OdometryBaselineKind kind = OdometryBaselineKind::kRgbd;
  Trajectory trajectory;  // T_world_camera of frame 0 (identity) and of every frame compute() succeeded on
  // Wall time (steady clock) of each frame's step: conversion, undistortion/registration, cache preparation
  // and compute() against the previous frame (frame 0: everything but compute). Loading from disk is not
  // included. One entry per frame, in order.
  std::vector<double> frame_ms;
  std::size_t frames = 0;    // frames processed, frame 0 included
  std::size_t failures = 0;  // compute() returned false
  // Process CPU time (getrusage RUSAGE_SELF, user + sys, every thread) spent in the timed steps above, so
  // cpu_seconds / sum(frame_ms) shows how many cores OpenCV kept busy.
  double cpu_seconds = 0;
};

// Runs the baseline over frames 0 .. max_frames - 1 of `dataset` (0 = all). Throws std::invalid_argument
// for a stereo dataset ("no RGB-D baseline for stereo" is the caller's to report), DatasetError as the
// dataset's load() does.
OdometryBaselineRun runOdometryBaseline(const Dataset& dataset, OdometryBaselineKind kind,
                                        std::size_t max_frames = 0);

}  // namespace modslam
