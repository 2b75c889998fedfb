// The modslamd service: a composition's SlamSystem fed by camera topics and published as SLAM topics over
// Fast DDS. Inputs: the calibration (latched), RGB-D frames and stereo frames (docs/topics.md). Outputs: a
// pose per tracked frame, keyframes and map-point chunks when the map version changes, the trajectory after
// an optimisation, and status and stage timings once per status period.
//
//   DDS callbacks --take--> [receive queue: 4, drop oldest] --> input thread: decode (copy), submit
//     --> [pipeline input queue, drop_oldest] --> tracking / mapping
//   publisher thread <--[result queue, block]-- pops results, writes poses, diffs map versions, health
//
// Frames are rejected and counted until a calibration is known (from the config's `camera.calibration`
// file or the calibration topic); the pipeline is built then, and a later, different calibration is
// counted and ignored. A frame publisher that restarts with earlier stamps starts a new stream (see
// stream_continuity.hpp). stop() ends reception first, drains the pipeline, publishes the last
// results and deletes the participant.
//
// SlamDaemon composes the pieces, each in its own file: FrameIntake (receive queue, decoding checks),
// StreamContinuity (stream restarts), InFlightFrames (latency traces across the pipeline), MapPublisher,
// DaemonHealthCounters and FrameRateMeter (status topic), MapSaver (map files) and the service commands
// (service_commands.hpp); it owns the threads, the DDS entities and the calibration hand-over. The only file
// it writes is the map (MapSaver); what it measured is on its topics (modslam_record keeps them).
//
// Service commands arrive on modslam/commands and are queued by the DDS callback; the publisher thread
// answers each on modslam/command_replies: status and mode at once; load and reset by building a new
// pipeline (with the loaded map, or empty), switching the input thread to it and draining the old one
// (its last poses are still published); save by handing the request to the MapSaver thread, which replies
// once the file is complete.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include "components/storage/keyframe_map.hpp"
#include "services/daemon/daemon_health.hpp"
#include "services/daemon/frame_intake.hpp"
#include "services/daemon/in_flight_frames.hpp"
#include "services/daemon/map_publisher.hpp"
#include "services/daemon/map_saver.hpp"
#include "services/daemon/publication_failures.hpp"
#include "services/daemon/service_commands.hpp"
#include "services/daemon/stream_continuity.hpp"
#include "services/dds/dds_participant.hpp"
#include "services/dds/sample_listener.hpp"
#include "services/dds/sensor_messages.hpp"
#include "services/dds/slam_messages.hpp"
#include "services/pipeline/slam_system.hpp"

namespace modslam {

namespace fdds = eprosima::fastdds::dds;

struct DaemonOptions {
  std::filesystem::path config;  // composition + camera config (bringup/config/*.yaml)
  dds::ParticipantOptions participant;
  std::chrono::milliseconds status_period{1000};
  std::size_t timing_window_frames = 300;  // ten seconds at 30 Hz
  std::uint32_t points_per_chunk = dds::kDefaultPointsPerChunk;
  // Maps: a map file to start from (--map), where saves go (--save-map; default the --map file), how often
  // the map is saved while it changes (--autosave-s; 0: only at exit and on the save command), and whether
  // to start in localisation-only mode (--localization).
  std::filesystem::path map_file;
  std::filesystem::path save_map_file;
  std::chrono::milliseconds autosave_period{60000};
  bool localization = false;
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
  // Keyframes in the running pipeline's latest map version (0 before the camera is calibrated).
  std::size_t currentMapKeyframes();

 private:
  class FrameListener;
  class CalibrationListener;

  class CommandListener;

  std::shared_ptr<SlamSystem> buildPipeline(const CameraCalibration& calibration,
                                            std::shared_ptr<const SavedMap> map) const;
  void adoptCalibration(const CameraCalibration& calibration);  // input_mutex_ held once threads run
  void installPipeline(std::shared_ptr<SlamSystem> pipeline, const CameraCalibration& calibration);
  std::shared_ptr<SlamSystem> currentPipeline();  // any thread

  // Service commands: the DDS callback queues, the publisher thread answers.
  void receiveCommands(fdds::DataReader* reader);
  void handleCommands();
  void answer(const msg::Command& request);
  CommandReplyText replacePipeline(std::shared_ptr<const SavedMap> map, const std::string& what);
  std::string statusText();
  void reply(const msg::Command& request, const CommandReplyText& reply);

  // DDS listener side: take the sample and hand it on, never touching the pipeline.
  template <class Message>
  void receiveFrames(fdds::DataReader* reader);
  void receiveCalibrations(fdds::DataReader* reader);
  void receiveExternalOdometry(const msg::Odometry& message);
  void framePublisherMatched(const fdds::SubscriptionMatchedStatus& status);

  // Input thread: decodes and submits. One thread submits because the pipeline's lock-free input queue is
  // FIFO per producer thread only.
  void inputLoop();
  void acceptFrame(const ReceivedFrame& frame);
  void submitFrame(SensorFrame frame, SteadyClock::time_point received, const dds::InputStamps& stamps,
                   const fdds::InstanceHandle_t& writer);

  // Publisher thread.
  void publishLoop();
  void buildPipelineWhenCalibrated();
  void publishResult(const TrackingResult& result);
  void publishHealth();

  const DaemonOptions options_;
  const ComponentRegistry& registry_;
  std::optional<CameraCalibration> config_calibration_;
  const SteadyClock::time_point created_ = SteadyClock::now();

  std::unique_ptr<FrameListener> rgbd_listener_, stereo_listener_;
  std::unique_ptr<CalibrationListener> calibration_listener_;
  std::unique_ptr<dds::Participant> participant_;
  PublicationFailures publication_failures_;  // publisher thread only
  fdds::DataWriter* pose_writer_ = nullptr;
  fdds::DataWriter* odometry_writer_ = nullptr;  // frames with a separate odometry (RTAB-Map-style)
  fdds::DataWriter* status_writer_ = nullptr;
  fdds::DataWriter* timings_writer_ = nullptr;
  std::unique_ptr<MapPublisher> map_publisher_;  // publisher thread only once started
  fdds::DataReader* rgbd_reader_ = nullptr;
  fdds::DataReader* stereo_reader_ = nullptr;
  fdds::DataReader* calibration_reader_ = nullptr;
  fdds::DataReader* external_odometry_reader_ = nullptr;
  fdds::DataReader* command_reader_ = nullptr;
  fdds::DataWriter* reply_writer_ = nullptr;  // written by the publisher and the map saver threads
  std::unique_ptr<CommandListener> command_listener_;
  std::mutex commands_mutex_;
  std::deque<msg::Command> commands_;  // received, not yet answered (publisher thread)
  // Set with a command queued, so the publisher thread stops waiting for a calibration to answer it.
  std::atomic<bool> commands_pending_{false};
  std::atomic<std::uint64_t> commands_handled_{0}, commands_refused_{0};
  // The map the first pipeline starts from (--map), set before any thread runs; a load command hands its
  // map to replacePipeline() instead.
  std::shared_ptr<const SavedMap> map_to_load_;
  std::atomic<bool> localization_{false};
  std::unique_ptr<MapSaver> map_saver_;
  std::unique_ptr<dds::SampleListener<msg::Odometry>> external_odometry_listener_;
  // What modslam/external_odometry brings, for a composition whose estimator is external_odometry (written
  // by the DDS callback, read by the odometry thread).
  const std::shared_ptr<OdometryStream> external_odometry_ = std::make_shared<OdometryStream>();

  // Guards what the listeners, the input thread and the publisher thread share about the input side. The
  // pipeline pointer is written (once) only by the publisher thread, under this mutex.
  std::mutex input_mutex_;
  std::condition_variable calibration_arrived_;
  bool receiving_ = false;
  bool stopping_ = false;
  std::optional<CameraCalibration> accepted_calibration_;
  // Replaced (load, reset) only by the publisher thread, under input_mutex_; other threads copy it under the
  // mutex (currentPipeline()), the publisher thread reads it as is.
  std::shared_ptr<SlamSystem> pipeline_;
  std::optional<AcceptedCamera> camera_;  // set with pipeline_
  StreamContinuity stream_;

  FrameIntake intake_;
  std::thread input_thread_;
  InFlightFrames in_flight_;
  DaemonHealthCounters health_;

  std::thread publisher_;
  std::atomic<bool> pipeline_drained_{false};  // set by stop() once every accepted frame has a result
  // Publisher thread only.
  dds::StageTimingWindow timings_;
  FrameRateMeter frame_rates_;
  TrackingState last_state_ = TrackingState::kNotInitialised;
  SteadyClock::time_point last_report_;

  bool started_ = false, stopped_ = false;  // start()/stop() are called from one thread
};

}  // namespace modslam
