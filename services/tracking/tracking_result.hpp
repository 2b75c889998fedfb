// What the tracking group emits per frame, and the frame envelope it consumes.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "core/entities/ids.hpp"
#include "core/geometry/se3.hpp"
#include "core/sensor/measurement.hpp"
#include "core/timing/frame_trace.hpp"

namespace modslam {

enum class TrackingState : std::uint8_t {
  kNotInitialised,  // no map yet (waiting for a frame with enough depth)
  kOk,
  kLost,         // no pose for this frame; `reason` says why
  kRelocalised,  // pose recovered against the map after being lost
};
const char* trackingStateName(TrackingState state);

// A frame on its way into tracking, with the trace its stages stamp.
struct TracedFrame {
  SensorFrame frame;
  FrameTrace trace;
};

struct TrackingResult {
  std::uint64_t sequence = 0;
  double stamp = 0;
  TrackingState state = TrackingState::kNotInitialised;
  bool pose_valid = false;
  SE3 T_world_camera;  // of the left / colour camera as calibrated (not the rectified frame)
  bool keyframe = false;
  SampleId keyframe_id;
  std::string reason;           // why LOST, why a keyframe, or why the frame was rejected
  bool input_rejected = false;  // the frame itself was unusable (wrong size, type, kind)
  int features = 0;
  int depth_features = 0;  // of `features`: with a depth (RGB-D) or a stereo match
  int matches = 0;         // C2 matches after local-map tracking (before outlier rejection)
  int inliers = 0;
  std::uint64_t map_version = 0;  // map snapshot the frame was tracked against
  // The keyframe the frame was tracked against and the frame's pose relative to it (tracked camera frame,
  // i.e. the map's): re-expressed through the final map, it gives the frame's pose after every later
  // optimisation and loop correction, as ORB-SLAM2 saves its final trajectory.
  SampleId reference_keyframe;
  SE3 T_reference_camera;
  FrameTrace trace;
  // Wall time inside the frame's C2 projection-matcher calls and its X pose-optimiser calls, summed over the
  // motion and local-map stages: how those two stages split between the roles.
  double matching_ms = 0, pose_optimisation_ms = 0;
  // Compositions with a separate odometry (RTAB-Map-style): the frame's pose in the odometry frame (tracked
  // camera frame, like T_reference_camera) with the odometry's covariance, before the map correction is
  // composed with it. It never jumps at a loop closure, which is what a controller wants.
  std::optional<PoseWithCovariance> T_odom_camera;
};

}  // namespace modslam
