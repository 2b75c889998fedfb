// The modslamd service: a SlamPipeline fed by camera topics and published as SLAM topics over Fast DDS.
// Inputs: the calibration (latched), RGB-D frames and stereo frames (docs/topics.md). Outputs: a pose per
// tracked frame, keyframes and map-point chunks when the map version changes, the trajectory after an
// optimisation, and status and stage timings once per status period.
//
//   DDS callbacks --take--> [receive queue: 4, drop oldest] --> input thread: decode (copy), submit
//     --> [pipeline input queue, drop_oldest] --> tracking / mapping
//   publisher thread <--[result queue, block]-- pops results, writes poses, diffs map versions, reports
//
// Frames are rejected and counted until a calibration is known (from the config's `camera.calibration`
// file or the calibration topic); the pipeline is built then, and a later, different calibration is
// counted and ignored. A frame publisher that restarts with earlier stamps starts a new stream (see
// startsNewStream in the .cpp). stop() ends reception first, drains the pipeline, publishes the last
// results and deletes the participant.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <variant>

#include "components/storage/keyframe_map.hpp"
#include "services/dds/dds_participant.hpp"
#include "services/dds/sensor_messages.hpp"
#include "services/dds/slam_messages.hpp"
#include "services/pipeline/slam_pipeline.hpp"

namespace modslam {

namespace fdds = eprosima::fastdds::dds;

struct DaemonOptions {
  std::filesystem::path config;  // composition + camera config (bringup/config/*.yaml)
  dds::ParticipantOptions participant;
  std::chrono::milliseconds status_period{1000};
  std::size_t timing_window_frames = 300;  // ten seconds at 30 Hz
  std::uint32_t points_per_chunk = dds::kDefaultPointsPerChunk;
  // When set, the daemon keeps every tracking result (about 300 bytes a frame) and stop() writes there what
  // modslam_run writes for a dataset (trajectory.txt, final_trajectory.txt, keyframes.txt, timings.json) plus
  // daemon.json (its own counters): what a benchmark of the DDS processes reads afterwards.
  std::filesystem::path report_dir;
};

struct DaemonCounters {
  std::uint64_t frames_received = 0;              // frame samples taken from DDS, good or bad
  std::map<std::string, std::uint64_t> rejected;  // the daemon's own rejections, by reason
  std::uint64_t stream_restarts = 0;              // frame streams that started again from earlier stamps
  std::uint64_t poses_published = 0;
};

class SlamDaemon {
 public:
  // Loads and checks the config (throws ConfigError or CalibrationError naming the problem), creates the
  // participant and the writers (throws dds::DdsError).
  SlamDaemon(const DaemonOptions& options, const ComponentRegistry& registry);
  ~SlamDaemon();
  SlamDaemon(const SlamDaemon&) = delete;
  SlamDaemon& operator=(const SlamDaemon&) = delete;

  // Starts the input and publisher threads and subscribes to the input topics.
  void start();
  // Idempotent; returns once every accepted frame's pose is written and the participant is deleted.
  void stop();

  DaemonCounters counters() const;

 private:
  class FrameListener;
  class CalibrationListener;

  // A frame sample as DDS delivered it, waiting for the input thread.
  struct ReceivedFrame {
    std::variant<msg::RgbdFrame, msg::StereoFrame> message;
    SteadyClock::time_point received;
    fdds::InstanceHandle_t writer;
  };
  // What the daemon knows about a frame inside the pipeline, to complete its pose's latency trace.
  struct FrameInFlight {
    std::uint64_t sequence = 0;
    double stamp = 0;
    dds::InputStamps stamps;
  };
  // The frame stream as the daemon has accepted it, to tell a restarted publisher from a bad frame.
  struct StreamState {
    fdds::InstanceHandle_t writer;
    bool writer_unmatched = false;
    std::optional<double> last_stamp;
    SteadyClock::time_point last_frame;
    int backward_frames = 0;  // consecutive frames stamped before last_stamp
  };

  std::unique_ptr<SlamPipeline> buildPipeline(const CameraCalibration& calibration) const;
  void adoptCalibration(const CameraCalibration& calibration);  // input_mutex_ held once threads run
  void installPipeline(std::unique_ptr<SlamPipeline> pipeline, const CameraCalibration& calibration);

  // DDS listener side: take the sample and hand it on, never touching the pipeline.
  template <class Message>
  void receiveFrames(fdds::DataReader* reader);
  void receiveCalibrations(fdds::DataReader* reader);
  void framePublisherMatched(const fdds::SubscriptionMatchedStatus& status);

  // Input thread: decodes and submits. One thread submits because the pipeline's lock-free input queue is
  // FIFO per producer thread only, and Fast DDS calls listeners from several receive threads (one per
  // transport port): submitting from those would let frames overtake each other.
  void inputLoop();
  void acceptFrame(ReceivedFrame& frame);
  void submitFrame(SensorFrame frame, SteadyClock::time_point received, const dds::InputStamps& stamps,
                   const fdds::InstanceHandle_t& writer);
  bool startsNewStream(double stamp, const fdds::InstanceHandle_t& writer, SteadyClock::time_point received,
                       std::string& why) const;
  void countRejection(const std::string& reason, const std::string& detail);

  // Publisher thread.
  void publishLoop();
  void buildPipelineWhenCalibrated();
  void publishResult(const TrackingResult& result);
  dds::InputStamps takeInputStamps(const TrackingResult& result);
  void publishMapChanges();
  void publishHealth();
  template <class Message>
  void write(fdds::DataWriter* writer, Message& message, const char* what);
  template <class Message>
  void dispose(fdds::DataWriter* writer, Message& key, const char* what);
  void countWriteFailure(const char* what);
  void writeReport(const SlamPipeline* pipeline);  // to options_.report_dir, once the publisher has joined //
                                                   // logged like rejections: first three, then every 100th

  const DaemonOptions options_;
  std::vector<TrackingResult> reported_results_;        // publisher thread only; kept when report_dir is set
  SteadyClock::time_point first_result_, last_result_;  // wall time of the report: first to last pose
  const ComponentRegistry& registry_;
  std::optional<CameraCalibration> config_calibration_;
  const SteadyClock::time_point created_ = SteadyClock::now();

  std::unique_ptr<FrameListener> rgbd_listener_, stereo_listener_;
  std::unique_ptr<CalibrationListener> calibration_listener_;
  std::unique_ptr<dds::Participant> participant_;
  fdds::DataWriter* pose_writer_ = nullptr;
  fdds::DataWriter* keyframe_writer_ = nullptr;
  fdds::DataWriter* map_writer_ = nullptr;
  fdds::DataWriter* trajectory_writer_ = nullptr;
  fdds::DataWriter* status_writer_ = nullptr;
  fdds::DataWriter* timings_writer_ = nullptr;
  fdds::DataReader* rgbd_reader_ = nullptr;
  fdds::DataReader* stereo_reader_ = nullptr;
  fdds::DataReader* calibration_reader_ = nullptr;

  // Guards what the listeners, the input thread and the publisher thread share about the input side. The
  // pipeline pointer is written (once) only by the publisher thread, under this mutex.
  std::mutex input_mutex_;
  std::condition_variable calibration_arrived_;
  bool receiving_ = false;
  bool stopping_ = false;
  std::optional<CameraCalibration> accepted_calibration_;
  std::unique_ptr<SlamPipeline> pipeline_;
  bool stereo_camera_ = false;
  dds::FrameExpectation expectation_;
  StreamState stream_;

  std::mutex received_mutex_;
  std::condition_variable frame_received_;
  std::deque<ReceivedFrame> received_;
  bool receive_closed_ = false;
  QueueCounters receive_counters_;
  std::thread input_thread_;

  std::mutex in_flight_mutex_;
  std::deque<FrameInFlight> in_flight_;

  mutable std::mutex counters_mutex_;
  DaemonCounters counters_;
  std::string last_reason_;

  std::thread publisher_;
  std::atomic<bool> pipeline_drained_{false};  // set by stop() once every accepted frame has a result
  // Publisher thread only.
  std::shared_ptr<const Versioned<KeyframeMap>> published_map_;
  dds::StageTimingWindow timings_;
  TrackingState last_state_ = TrackingState::kNotInitialised;
  SteadyClock::time_point last_report_;
  std::uint64_t last_input_pushed_ = 0, last_results_pushed_ = 0;
  std::map<std::string, std::uint64_t> write_failures_;

  bool started_ = false, stopped_ = false;  // start()/stop() are called from one thread
};

}  // namespace modslam
