// Input of the RTAB-Map-style composition's X odometry slot: one frame, after the shared F components
// (extractor and depth / stereo association), with the composition's shared C2 matcher and X pose optimiser
// for odometry that tracks features. Output: SamplePoseEstimate with T_world_camera the camera pose in the
// odometry frame (T_odom_camera) and its covariance, or invalid with the reason.
#pragma once

#include <memory>
#include <optional>

#include "components/tracking/projection_matcher.hpp"
#include "components/tracking/tracking_inputs.hpp"
#include "core/camera/pinhole_camera.hpp"
#include "core/entities/feature.hpp"
#include "core/roles/roles.hpp"
#include "core/sensor/measurement.hpp"
#include "core/sensor/odometry_stream.hpp"

namespace modslam {

struct OdometryInput {
  const SensorFrame* frame = nullptr;    // the raw images (dense odometry reads these)
  const FeatureSet* features = nullptr;  // with depth (RGB-D) or stereo right_u
  PinholeCamera camera;                  // ideal (undistorted) pinhole camera of the left/colour image
  double bf = 0;                         // baseline * fx (virtual for RGB-D)
  double stamp = 0;
  // The composition's shared C2 and X components (features.matcher, features.pose), never null.
  CComponent<ProjectionMatchInput, C2FeatureLandmark>* matcher = nullptr;
  XComponent<PoseOptimizationInput>* pose_optimiser = nullptr;
  // The RGB-D calibration of an RGB-D frame (depth units, lens distortion, unregistered depth), which
  // dense odometry needs to read the raw images; null for stereo frames.
  const RgbdCamera* rgbd_camera = nullptr;
  // The tracked camera (the rectified left one of a raw stereo rig) in the calibrated camera's frame;
  // identity unless rectifying. Odometry of the calibrated camera is moved onto the tracked one with it.
  SE3 T_calibrated_tracked;
  // The external odometry source's measurements (modslam_run --odometry, modslamd's external odometry
  // topic), or null when the run has none.
  const OdometryStream* external_odometry = nullptr;
  // The stamp of the previous location, where the odometry link this frame may end starts; none before
  // the first location. Odometry whose uncertainty grows step by step reports the covariance of the motion
  // since then (the link's); odometry tracked against a local map reports its pose's against that map.
  std::optional<double> previous_location_stamp;
};

using OdometryComponent = XComponent<OdometryInput>;

}  // namespace modslam
