// The F stage of a frame, shared by both compositions' frame-rate groups (ORB-SLAM2-style tracking,
// RTAB-Map-style odometry): checks the images against the calibration, rectifies a raw stereo pair, runs the
// extractor (both stereo images at once, each with its own instance) and the depth or stereo association.
// Also the geometry that follows from the calibration: the camera features are measured in (the ideal colour
// camera, or the rectified left camera), baseline * fx and the tracked -> calibrated camera transform.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "components/features/feature_inputs.hpp"
#include "core/camera/calibration.hpp"
#include "core/camera/stereo_rectifier.hpp"
#include "core/composition/component_registry.hpp"
#include "core/composition/composition.hpp"
#include "core/sensor/measurement.hpp"

namespace modslam {

// The composition section both compositions' frame-rate groups read their shared slots from: the F slots
// below, and the C2 `matcher` and X `pose` that TrackingSlots and OdometrySlots hold. One block
// (bringup/compositions/features.yaml) so that an override of it changes either composition alike.
inline constexpr const char* kFeaturesSection = "features";

// Throws ConfigError when the group's own `section` (tracking, odometry) has a slot of the shared section, as
// configs wrote them before it was shared: Composition::finish() would only report it as unused, without
// saying where it belongs.
void refuseGroupCopiesOfSharedSlots(const Composition& composition, const std::string& section);

struct FeatureSlots {
  std::shared_ptr<FComponent<ImageFeatureInput>> extractor;
  std::shared_ptr<FComponent<ImageFeatureInput>> right_extractor;  // stereo only: its own instance
  std::shared_ptr<FComponent<RgbdDepthInput>> rgbd_depth;
  std::shared_ptr<FComponent<StereoDepthInput>> stereo_depth;

  // features.extractor, and features.rgbd_depth or features.stereo_depth as the calibration needs (the
  // other, when present, is read too: one composition serves both kinds of camera).
  static FeatureSlots fromComposition(Composition& composition, const ComponentRegistry& registry,
                                      const CameraCalibration& calibration);
};

class FrameFeatures {
 public:
  FrameFeatures(FeatureSlots slots, const CameraCalibration& calibration);

  // The frame's features with depth / stereo matches; null with `error` saying why for unusable input
  // (wrong kind of frame, size or pixel type). Components' exceptions propagate.
  std::shared_ptr<const FeatureSet> extract(const SensorFrame& frame, std::string& error) const;

  const FeatureSlots& slots() const { return slots_; }
  bool stereo() const { return stereo_; }
  const RgbdCamera* rgbdCamera() const { return rgbd_ ? &*rgbd_ : nullptr; }  // null for stereo
  const PinholeCamera& camera() const { return camera_; }
  double bf() const { return bf_; }
  double baseline() const { return baseline_; }
  SE3 toCalibratedCamera(const SE3& T_world_tracked) const { return T_world_tracked * T_tracked_calibrated_; }
  const SE3& T_tracked_calibrated() const { return T_tracked_calibrated_; }

 private:
  FeatureSlots slots_;
  bool stereo_ = false;
  std::optional<RgbdCamera> rgbd_;
  std::optional<StereoCamera> stereo_camera_;
  std::optional<StereoRectifier> rectifier_;
  PinholeCamera camera_;
  double bf_ = 0;
  double baseline_ = 0;
  SE3 T_tracked_calibrated_;  // rectified-left <- calibrated-left (identity unless rectifying)
};

}  // namespace modslam
