// Encoders of what modslamd publishes (idl/slam.idl): a pose per tracked frame with its latency trace, the
// keyframes and map-point chunks that changed between two map versions, the status/health message and
// per-stage timing statistics over a sliding window of frames. Inputs are the pipeline's own types
// (TrackingResult, KeyframeMap snapshots, PipelineCounters) plus what only the daemon knows (input publish
// and receipt times, its own rejection counters); outputs are the generated msg:: types, ready to write.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "components/storage/keyframe_map.hpp"
#include "core/concurrency/versioned_snapshot.hpp"
#include "modslam_idl/sensors.h"
#include "modslam_idl/slam.h"
#include "services/pipeline/slam_system.hpp"
#include "services/tracking/tracking_result.hpp"

namespace modslam::dds {

// Host monotonic times (dds::monotonicNanoseconds) of a frame before it entered the pipeline.
struct InputStamps {
  std::int64_t published_by_sensor_ns = 0;  // the input message's publish_time_ns (0 = not stamped)
  std::int64_t received_ns = 0;             // when the daemon's DDS callback took the sample
};

msg::TrackingState toMessage(TrackingState state);
TrackingState fromMessage(msg::TrackingState state);

// Map poses are of the camera as tracked; this turns one into the pose of the camera as calibrated (what
// poses on the wire are), e.g. SlamSystem::toCalibratedCamera.
using CameraPoseConversion = std::function<SE3(const SE3& T_world_tracked)>;

// `received_ns` anchors the trace: the pipeline's stage stamps are steady-clock durations from the
// frame's `received` stage, so absolute times are received_ns plus those durations. `published_ns` is when
// the daemon writes this pose. The pose relative to its reference keyframe is expressed between calibrated
// cameras, as the keyframes topic carries them.
msg::PoseEstimate encodePose(const TrackingResult& result, const InputStamps& input,
                             std::int64_t published_ns, const CameraPoseConversion& to_calibrated);
// What a subscriber knows of the frame's tracking result: the message's fields, the trace's stamps on
// the publisher's monotonic clock (the published stage being the pose's write), the pose relative to its
// reference keyframe between calibrated cameras.
TrackingResult decodePose(const msg::PoseEstimate& pose);

// The frame's odometry (modslam/odometry, frame_id "odom"): result.T_odom_camera as the calibrated camera,
// its covariance carried over to that camera's right perturbation; nullopt when the result has none.
std::optional<msg::Odometry> encodeOdometry(const TrackingResult& result,
                                            const CameraPoseConversion& to_calibrated);

msg::Keyframe encodeKeyframe(const Keyframe& keyframe, std::uint64_t map_version,
                             const CameraPoseConversion& to_calibrated);

inline constexpr std::uint32_t kDefaultPointsPerChunk = 1024;
inline std::uint32_t chunkOf(LandmarkId id, std::uint32_t points_per_chunk) {
  return static_cast<std::uint32_t>(id.value / points_per_chunk);
}
// Every point of `map` whose id falls in `chunk`, in id order.
msg::MapPointChunk encodeMapPointChunk(const KeyframeMap& map, std::uint32_t chunk,
                                       std::uint32_t points_per_chunk, std::uint64_t map_version);

// What to write so that subscribers holding `previous` end up holding `current`.
struct MapUpdate {
  std::vector<msg::Keyframe> keyframes;          // new, or changed in what the message carries
  std::vector<std::uint64_t> removed_keyframes;  // to dispose
  std::vector<msg::MapPointChunk> chunks;        // chunks whose points changed and still hold points
  std::vector<std::uint32_t> emptied_chunks;     // chunks that lost their last point, to dispose
  // Every keyframe's pose when an optimisation moved keyframes that already existed (not for insertions).
  std::optional<msg::KeyframeTrajectory> trajectory;

  bool empty() const {
    return keyframes.empty() && removed_keyframes.empty() && chunks.empty() && emptied_chunks.empty() &&
           !trajectory;
  }
};

// Candidates come from structural sharing: the store copies a keyframe or point whenever it edits it, so
// an entry whose value pointer is the same object in both versions is unchanged and is not looked at.
// Candidates are then encoded and compared with their previous encoding, so an edit the message does not
// show (a new covisibility edge, say) publishes nothing.
MapUpdate mapUpdate(const KeyframeMap& previous, const Versioned<KeyframeMap>& current,
                    std::uint32_t points_per_chunk, const CameraPoseConversion& to_calibrated);

// What the status topic reports beyond the pipeline's own counters.
struct DaemonHealth {
  double uptime_s = 0;
  TrackingState state = TrackingState::kNotInitialised;
  std::string last_reason;
  double input_fps = 0;
  double tracking_fps = 0;
  std::uint64_t frames_received = 0;              // frame samples taken from DDS, good or bad
  QueueCounters receive_queue;                    // DDS callbacks -> the daemon's input thread
  std::map<std::string, std::uint64_t> rejected;  // the daemon's rejections (decoding, calibration, kind)
  bool calibrated = false;
  std::uint64_t map_version = 0;
  std::uint32_t map_keyframes = 0;
  std::uint32_t map_points = 0;
  bool localization = false;
  std::string map_file;
  std::uint64_t map_saves = 0, map_save_failures = 0;
  double last_save_age_s = -1;
  std::uint64_t commands_handled = 0, commands_refused = 0;
};

// Rejections of the daemon and of the pipeline are reported together, summed by reason. Queues are listed
// in the order frames pass them: receive, input, results, keyframes; without a pipeline (no calibration
// yet) only the receive queue is, and the pipeline's counts are zero.
msg::Status encodeStatus(const DaemonHealth& health, const std::optional<PipelineCounters>& pipeline,
                         double wall_clock_seconds);
// The pipeline's counters as a status message carries them: its queues (popped = pushed minus dropped and
// waiting), rejections by reason (the daemon's own included), frame, keyframe and loop counts, failures
// and the groups' CPU time.
PipelineCounters decodeCounters(const msg::Status& status);

// Per-stage durations of the most recent frames. Stages are those of timings.json (dequeued, features,
// motion_tracking, local_map, keyframe_decision, published, tracking, end_to_end: in-pipeline) plus
// transport (sensor publish -> DDS callback) and sensor_to_pose (sensor publish -> pose written).
class StageTimingWindow {
 public:
  explicit StageTimingWindow(std::size_t frames);

  void add(const TrackingResult& result, const msg::LatencyTrace& trace);
  msg::StageTimings summary(const msg::Time& stamp) const;

 private:
  static constexpr std::size_t kStages = 10;
  using FrameDurations = std::array<double, kStages>;  // milliseconds per reported stage; NaN = not reached
  std::size_t capacity_;
  std::deque<FrameDurations> frames_;
};

}  // namespace modslam::dds
