#include "services/daemon/slam_daemon.hpp"

#include <fstream>
#include <sstream>
#include <type_traits>

#include <nlohmann/json.hpp>

#include "core/logging/log.hpp"
#include "modslam_idl/sensorsPubSubTypes.h"
#include "modslam_idl/slamPubSubTypes.h"
#include "services/dds/common_messages.hpp"
#include "services/dds/sensor_messages.hpp"
#include "services/pipeline/dataset_runner.hpp"

namespace modslam {

namespace {
using namespace std::chrono_literals;

// How long the publisher thread waits for a result before it looks at the map, the clock and stop().
constexpr auto kResultPoll = 20ms;
// A frame publisher that has sent nothing for this long is gone, even if DDS has not noticed yet (a killed
// process is unmatched only when its lease expires, 20 s by default).
constexpr auto kSilenceBeforeNewStream = 1s;
// Consecutive frames stamped before the stream's last accepted frame after which the stream is taken to
// have restarted (the same writer looping a recording, or a camera whose clock was reset): one second at
// 30 Hz, far more than a reordered or stray frame.
constexpr int kBackwardFramesBeforeNewStream = 30;
// Frames taken from DDS and not yet handed to the pipeline; the input thread only decodes and submits, so
// more than one waits only when the machine stalls.
constexpr std::size_t kReceiveCapacity = 4;
// A bound on the in-flight table in case results stop coming (it holds a few entries in normal running).
constexpr std::size_t kMaxFramesInFlight = 4096;
// Reliable writers get this long at stop() for subscribers to acknowledge the last samples.
const eprosima::fastrtps::Duration_t kFinalAcknowledgementWait{1, 0};

std::shared_ptr<spdlog::logger> logger() {
  return log::get("daemon");
}

// steady_clock is CLOCK_MONOTONIC on Linux, the clock of every *_ns field on the wire.
std::int64_t monotonicNanoseconds(SteadyClock::time_point time) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(time.time_since_epoch()).count();
}

double wallClockSeconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::string writerText(const fdds::InstanceHandle_t& handle) {
  eprosima::fastrtps::rtps::GUID_t guid;
  eprosima::fastrtps::rtps::iHandle2GUID(guid, handle);
  std::ostringstream text;
  text << guid;
  return text.str();
}

// The config's `camera.calibration`: absent or "dataset" mean "from the calibration topic"; anything else
// is a calibration YAML relative to the config file.
std::optional<CameraCalibration> calibrationFromConfig(const std::filesystem::path& config) {
  Composition composition = Composition::load(config);
  const YAML::Node camera = composition.raw("camera");
  if (!camera || !camera["calibration"]) return std::nullopt;
  const auto value = camera["calibration"].as<std::string>();
  if (value == "dataset") return std::nullopt;
  return loadCalibration(config.parent_path() / value);
}

// Stand-ins to check a config that waits for the calibration topic: building the pipeline for each camera
// kind reads every slot and parameter either kind uses, so a typo fails at start-up, not when the camera
// appears.
std::vector<CameraCalibration> standInCalibrations() {
  const PinholeCamera camera(640, 480, 500, 500, 320, 240);
  StereoCalibration stereo;
  stereo.rig = StereoRig{camera, camera, SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.1, 0, 0))};
  stereo.rectified = true;
  return {RgbdCamera{camera, 5000.0, 0.08}, stereo};
}

bool sameCalibration(const CameraCalibration& a, const CameraCalibration& b) {
  return dds::encodeCalibration(a, "") == dds::encodeCalibration(b, "");
}

}  // namespace

class SlamDaemon::FrameListener : public fdds::DataReaderListener {
 public:
  FrameListener(SlamDaemon& daemon, bool stereo) : daemon_(daemon), stereo_(stereo) {}
  void on_data_available(fdds::DataReader* reader) override {
    if (stereo_)
      daemon_.receiveFrames<msg::StereoFrame>(reader);
    else
      daemon_.receiveFrames<msg::RgbdFrame>(reader);
  }
  void on_subscription_matched(fdds::DataReader*, const fdds::SubscriptionMatchedStatus& status) override {
    daemon_.framePublisherMatched(status);
  }

 private:
  SlamDaemon& daemon_;
  const bool stereo_;
};

class SlamDaemon::CalibrationListener : public fdds::DataReaderListener {
 public:
  explicit CalibrationListener(SlamDaemon& daemon) : daemon_(daemon) {}
  void on_data_available(fdds::DataReader* reader) override { daemon_.receiveCalibrations(reader); }

 private:
  SlamDaemon& daemon_;
};

SlamDaemon::SlamDaemon(const DaemonOptions& options, const ComponentRegistry& registry)
    : options_(options),
      registry_(registry),
      config_calibration_(calibrationFromConfig(options.config)),
      timings_(options.timing_window_frames) {
  receive_counters_.capacity = kReceiveCapacity;
  if (options_.points_per_chunk == 0) throw std::invalid_argument("points_per_chunk must be positive");
  if (config_calibration_) {
    pipeline_ = buildPipeline(*config_calibration_);  // started by start()
    adoptCalibration(*config_calibration_);
  } else {
    for (const CameraCalibration& calibration : standInCalibrations())
      buildPipeline(calibration);
  }
  participant_ = std::make_unique<dds::Participant>(options_.participant);
  pose_writer_ = participant_->createWriter<msg::PoseEstimatePubSubType>(dds::topics::kPose);
  keyframe_writer_ = participant_->createWriter<msg::KeyframePubSubType>(dds::topics::kKeyframes);
  map_writer_ = participant_->createWriter<msg::MapPointChunkPubSubType>(dds::topics::kMapPoints);
  trajectory_writer_ =
      participant_->createWriter<msg::KeyframeTrajectoryPubSubType>(dds::topics::kTrajectory);
  status_writer_ = participant_->createWriter<msg::StatusPubSubType>(dds::topics::kStatus);
  timings_writer_ = participant_->createWriter<msg::StageTimingsPubSubType>(dds::topics::kStageTimings);
}

SlamDaemon::~SlamDaemon() {
  stop();
}

std::unique_ptr<SlamPipeline> SlamDaemon::buildPipeline(const CameraCalibration& calibration) const {
  Composition composition = Composition::load(options_.config);
  composition.raw("camera");
  PipelineOverrides overrides;
  overrides.input_policy = OverflowPolicy::kDropOldest;  // a live camera never waits: track the freshest
  // Every tracked frame's pose is published: if writing stalls, tracking waits and the input queue drops
  // old frames instead of the result queue dropping poses.
  overrides.result_policy = OverflowPolicy::kBlock;
  auto pipeline = std::make_unique<SlamPipeline>(composition, registry_, calibration, overrides);
  composition.finish();
  return pipeline;
}

void SlamDaemon::adoptCalibration(const CameraCalibration& calibration) {
  accepted_calibration_ = calibration;
  stereo_camera_ = std::holds_alternative<StereoCalibration>(calibration);
  expectation_ = dds::expectationOf(calibration);
}

void SlamDaemon::installPipeline(std::unique_ptr<SlamPipeline> pipeline,
                                 const CameraCalibration& calibration) {
  pipeline->start();
  published_map_ = pipeline->map();
  std::lock_guard lock(input_mutex_);
  if (stopping_) return;  // stop() came first; the unused pipeline is joined on return
  adoptCalibration(calibration);
  pipeline_ = std::move(pipeline);
  logger()->info("calibrated: {} camera {}x{}; tracking starts", stereo_camera_ ? "stereo" : "RGB-D",
                 expectation_.width, expectation_.height);
}

void SlamDaemon::start() {
  if (started_) return;
  started_ = true;
  if (pipeline_) {
    pipeline_->start();
    published_map_ = pipeline_->map();
  }
  {
    std::lock_guard lock(input_mutex_);
    receiving_ = true;
  }
  last_report_ = SteadyClock::now();
  publisher_ = std::thread([this] { publishLoop(); });
  input_thread_ = std::thread([this] { inputLoop(); });

  rgbd_listener_ = std::make_unique<FrameListener>(*this, false);
  stereo_listener_ = std::make_unique<FrameListener>(*this, true);
  calibration_listener_ = std::make_unique<CalibrationListener>(*this);
  calibration_reader_ = participant_->createReader<msg::CameraCalibrationPubSubType>(
      dds::topics::kCalibration, calibration_listener_.get());
  rgbd_reader_ =
      participant_->createReader<msg::RgbdFramePubSubType>(dds::topics::kRgbdFrames, rgbd_listener_.get());
  stereo_reader_ = participant_->createReader<msg::StereoFramePubSubType>(dds::topics::kStereoFrames,
                                                                          stereo_listener_.get());
  logger()->info("modslamd on DDS domain {}: {}", participant_->domain(),
                 config_calibration_
                     ? "calibrated from the config"
                     : "waiting for a calibration on " + std::string(dds::topics::kCalibration.name));
}

void SlamDaemon::stop() {
  if (!started_ || stopped_) return;
  stopped_ = true;
  SlamPipeline* pipeline = nullptr;
  {
    std::lock_guard lock(input_mutex_);
    receiving_ = false;
    stopping_ = true;
    pipeline = pipeline_.get();
  }
  calibration_arrived_.notify_all();
  // Reception ends first: no callback starts after this, and one already running sees the receive queue
  // closed (or receiving_ == false) and returns. The readers themselves go with the participant.
  for (fdds::DataReader* reader : {rgbd_reader_, stereo_reader_, calibration_reader_})
    if (reader) reader->set_listener(nullptr, fdds::StatusMask::none());
  {
    std::lock_guard lock(received_mutex_);
    receive_closed_ = true;
  }
  frame_received_.notify_all();
  input_thread_.join();            // hands every frame received so far to the pipeline
  if (pipeline) pipeline->stop();  // tracks what was accepted while the publisher thread keeps writing
  pipeline_drained_ = true;
  publisher_.join();
  if (!options_.report_dir.empty()) writeReport(pipeline);
  for (fdds::DataWriter* writer :
       {pose_writer_, keyframe_writer_, map_writer_, trajectory_writer_, status_writer_, timings_writer_})
    writer->wait_for_acknowledgments(kFinalAcknowledgementWait);
  participant_.reset();
  const DaemonCounters c = counters();
  logger()->info("stopped: {} frames received, {} poses published, {} stream restarts", c.frames_received,
                 c.poses_published, c.stream_restarts);
}

void SlamDaemon::writeReport(const SlamPipeline* pipeline) {
  const DaemonCounters daemon = counters();
  const nlohmann::json counts = {{"frames_received", daemon.frames_received},
                                 {"rejected", daemon.rejected},
                                 {"stream_restarts", daemon.stream_restarts},
                                 {"poses_published", daemon.poses_published}};
  try {
    std::filesystem::create_directories(options_.report_dir);
    std::ofstream(options_.report_dir / "daemon.json") << counts.dump(1) << "\n";
    // No pipeline: no calibration ever arrived, so nothing was tracked or mapped.
    if (!pipeline) return;
    DatasetRunResult run;
    run.results = std::move(reported_results_);
    run.frames_submitted = daemon.frames_received;
    run.wall_seconds = std::chrono::duration<double>(last_result_ - first_result_).count();
    completeRun(run, *pipeline);
    writeRunOutputs(run, options_.report_dir);
  } catch (const std::exception& e) {
    logger()->error("cannot write the report to {}: {}", options_.report_dir.string(), e.what());
  }
}

DaemonCounters SlamDaemon::counters() const {
  std::lock_guard lock(counters_mutex_);
  return counters_;
}

void SlamDaemon::countRejection(const std::string& reason, const std::string& detail) {
  std::uint64_t count = 0;
  {
    std::lock_guard lock(counters_mutex_);
    count = ++counters_.rejected[reason];
    last_reason_ = reason + ": " + detail;
  }
  // The first few of each reason, then every 100th: a flood of bad input cannot flood the log.
  if (count <= 3 || count % 100 == 0)
    logger()->warn("rejected input ({}, {} so far): {}", reason, count, detail);
}

template <class Message>
void SlamDaemon::receiveFrames(fdds::DataReader* reader) {
  Message message;
  fdds::SampleInfo info;
  while (reader->take_next_sample(&message, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    ReceivedFrame frame{std::move(message), SteadyClock::now(), info.publication_handle};
    {
      std::lock_guard lock(counters_mutex_);
      ++counters_.frames_received;
    }
    std::lock_guard lock(received_mutex_);
    if (receive_closed_) return;
    if (received_.size() >= kReceiveCapacity) {  // the input thread fell behind: keep the freshest
      received_.pop_front();
      ++receive_counters_.dropped;
    }
    received_.push_back(std::move(frame));
    ++receive_counters_.pushed;
    receive_counters_.high_water = std::max(receive_counters_.high_water, received_.size());
    frame_received_.notify_one();
  }
}

void SlamDaemon::inputLoop() {
  while (true) {
    ReceivedFrame frame;
    {
      std::unique_lock lock(received_mutex_);
      frame_received_.wait(lock, [&] { return !received_.empty() || receive_closed_; });
      if (received_.empty()) return;  // closed, and everything received was handed on
      frame = std::move(received_.front());
      received_.pop_front();
      ++receive_counters_.popped;
    }
    acceptFrame(frame);
  }
}

void SlamDaemon::acceptFrame(ReceivedFrame& frame) {
  std::visit(
      [&](auto& message) {
        constexpr bool stereo = std::is_same_v<std::decay_t<decltype(message)>, msg::StereoFrame>;
        const std::string frame_name = "frame " + std::to_string(message.frame_number());
        std::lock_guard lock(input_mutex_);
        if (!pipeline_) {
          countRejection("missing_calibration", frame_name + " arrived before any calibration");
          return;
        }
        if (stereo != stereo_camera_) {
          countRejection("wrong_camera_kind",
                         frame_name + (stereo ? " is a stereo pair but the camera is RGB-D"
                                              : " is RGB-D but the camera is a stereo rig"));
          return;
        }
        dds::Decoded<SensorFrame> decoded;
        if constexpr (stereo)
          decoded = dds::decodeStereoFrame(message, expectation_);
        else
          decoded = dds::decodeRgbdFrame(message, expectation_);
        if (const auto* rejection = std::get_if<dds::MessageRejection>(&decoded)) {
          countRejection(rejection->reason, frame_name + ": " + rejection->detail);
          return;
        }
        submitFrame(std::move(std::get<SensorFrame>(decoded)), frame.received,
                    dds::InputStamps{message.publish_time_ns(), monotonicNanoseconds(frame.received)},
                    frame.writer);
      },
      frame.message);
}

// A restarted publisher sends stamps from earlier than the last frame; the pipeline rejects those as out
// of order, which would wedge the daemon for as long as the new stream runs behind the old one. A new
// stream starts (the pipeline forgets its last stamp; map and tracker state stay, so tracking relocalises
// or continues against the map) when a frame stamped at or before the last accepted one arrives
//   - from a writer other than the last accepted frame's, and that writer has unmatched or been silent for
//     kSilenceBeforeNewStream (two live publishers still interleave and are rejected, as they should), or
//   - after kBackwardFramesBeforeNewStream consecutive backward frames (the same writer started over).
bool SlamDaemon::startsNewStream(double stamp, const fdds::InstanceHandle_t& writer,
                                 SteadyClock::time_point received, std::string& why) const {
  if (!stream_.last_stamp || stamp > *stream_.last_stamp) return false;
  const bool writer_gone =
      stream_.writer_unmatched || received - stream_.last_frame > kSilenceBeforeNewStream;
  if (writer != stream_.writer && writer_gone) {
    why = "a new frame publisher (" + writerText(writer) + ") replaced " + writerText(stream_.writer);
    return true;
  }
  if (stamp < *stream_.last_stamp && stream_.backward_frames >= kBackwardFramesBeforeNewStream) {
    why = std::to_string(stream_.backward_frames) + " consecutive frames were stamped before " +
          std::to_string(*stream_.last_stamp) + " s";
    return true;
  }
  return false;
}

void SlamDaemon::submitFrame(SensorFrame frame, SteadyClock::time_point received,
                             const dds::InputStamps& stamps, const fdds::InstanceHandle_t& writer) {
  const double stamp = stampOf(frame);
  const std::uint64_t sequence = std::visit([](const auto& f) { return f.sequence; }, frame);
  std::string why;
  if (startsNewStream(stamp, writer, received, why)) {
    pipeline_->startNewStream();
    std::uint64_t restarts = 0;
    {
      std::lock_guard lock(counters_mutex_);
      restarts = ++counters_.stream_restarts;
    }
    logger()->warn("frame stream restarted at {:.6f} s (restart {}): {}", stamp, restarts, why);
  }
  {
    std::lock_guard lock(in_flight_mutex_);
    in_flight_.push_back({sequence, stamp, stamps});
    if (in_flight_.size() > kMaxFramesInFlight) in_flight_.pop_front();
  }
  TracedFrame traced{std::move(frame), {}};
  traced.trace.stamp(Stage::kReceived, received);
  if (pipeline_->submit(std::move(traced))) {
    if (writer != stream_.writer && stream_.last_stamp)
      logger()->info("frames now come from publisher {}", writerText(writer));
    stream_.writer = writer;
    stream_.writer_unmatched = false;
    stream_.last_stamp = stamp;
    stream_.last_frame = received;
    stream_.backward_frames = 0;
    return;
  }
  // Rejected by the pipeline (it counts and logs the stamp reason itself): no result will come for it.
  {
    std::lock_guard lock(in_flight_mutex_);
    if (!in_flight_.empty() && in_flight_.back().sequence == sequence && in_flight_.back().stamp == stamp)
      in_flight_.pop_back();
  }
  if (stream_.last_stamp && stamp < *stream_.last_stamp) ++stream_.backward_frames;
  std::lock_guard lock(counters_mutex_);
  last_reason_ =
      "frame " + std::to_string(sequence) + " rejected: its stamp does not follow the last frame's";
}

void SlamDaemon::framePublisherMatched(const fdds::SubscriptionMatchedStatus& status) {
  std::lock_guard lock(input_mutex_);
  if (status.current_count_change < 0) {
    logger()->info("frame publisher {} left", writerText(status.last_publication_handle));
    if (status.last_publication_handle == stream_.writer) stream_.writer_unmatched = true;
  } else if (status.current_count_change > 0) {
    logger()->info("frame publisher {} joined", writerText(status.last_publication_handle));
  }
}

void SlamDaemon::receiveCalibrations(fdds::DataReader* reader) {
  msg::CameraCalibration message;
  fdds::SampleInfo info;
  while (reader->take_next_sample(&message, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    dds::Decoded<CameraCalibration> decoded = dds::decodeCalibration(message);
    if (const auto* rejection = std::get_if<dds::MessageRejection>(&decoded)) {
      countRejection(rejection->reason, "camera '" + message.camera_id() + "': " + rejection->detail);
      continue;
    }
    const CameraCalibration& calibration = std::get<CameraCalibration>(decoded);
    std::lock_guard lock(input_mutex_);
    if (!receiving_) return;
    if (accepted_calibration_) {
      // A restarted publisher re-sends its calibration; only a different one matters.
      if (sameCalibration(*accepted_calibration_, calibration)) continue;
      countRejection("calibration_changed", "camera '" + message.camera_id() +
                                                "' published a different calibration; keeping the first "
                                                "(restart modslamd to change cameras)");
      continue;
    }
    accepted_calibration_ = calibration;
    logger()->info("calibration received for camera '{}'", message.camera_id());
    calibration_arrived_.notify_one();
  }
}

void SlamDaemon::buildPipelineWhenCalibrated() {
  std::optional<CameraCalibration> calibration;
  {
    std::unique_lock lock(input_mutex_);
    calibration_arrived_.wait_until(lock, last_report_ + options_.status_period,
                                    [&] { return stopping_ || accepted_calibration_.has_value(); });
    if (stopping_ || !accepted_calibration_) return;
    calibration = accepted_calibration_;
  }
  try {
    installPipeline(buildPipeline(*calibration), *calibration);
  } catch (const std::exception& e) {
    // The config was checked at start-up, so this is a calibration the composition cannot use; a corrected
    // calibration may follow.
    countRejection("bad_calibration", e.what());
    std::lock_guard lock(input_mutex_);
    accepted_calibration_.reset();
  }
}

void SlamDaemon::publishLoop() {
  while (true) {
    if (!pipeline_) {
      buildPipelineWhenCalibrated();
      if (!pipeline_) {
        std::lock_guard lock(input_mutex_);
        if (stopping_) break;
      }
    }
    if (pipeline_) {
      if (auto result = pipeline_->nextResult(kResultPoll))
        publishResult(*result);
      else if (pipeline_drained_)
        break;
      publishMapChanges();
    }
    if (SteadyClock::now() - last_report_ >= options_.status_period) publishHealth();
  }
  if (pipeline_) publishMapChanges();
  publishHealth();
}

dds::InputStamps SlamDaemon::takeInputStamps(const TrackingResult& result) {
  std::lock_guard lock(in_flight_mutex_);
  // Results come in submission order; entries before this frame's were dropped by the input queue.
  while (!in_flight_.empty()) {
    const FrameInFlight entry = in_flight_.front();
    in_flight_.pop_front();
    if (entry.sequence == result.sequence && entry.stamp == result.stamp) return entry.stamps;
  }
  return {};
}

template <class Message>
void SlamDaemon::write(fdds::DataWriter* writer, Message& message, const char* what) {
  if (!writer->write(&message)) countWriteFailure(what);
}

template <class Message>
void SlamDaemon::dispose(fdds::DataWriter* writer, Message& key, const char* what) {
  if (writer->dispose(&key, fdds::HANDLE_NIL) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
    countWriteFailure(what);
}

void SlamDaemon::countWriteFailure(const char* what) {
  const std::uint64_t failures = ++write_failures_[what];
  if (failures <= 3 || failures % 100 == 0)
    logger()->warn("could not write {} ({} failures so far)", what, failures);
}

void SlamDaemon::publishResult(const TrackingResult& result) {
  msg::PoseEstimate pose = encodePose(result, takeInputStamps(result), dds::monotonicNanoseconds());
  write(pose_writer_, pose, "a pose");
  timings_.add(result, pose.trace());
  last_state_ = result.state;
  if (!options_.report_dir.empty()) {
    last_result_ = SteadyClock::now();
    if (reported_results_.empty()) first_result_ = last_result_;
    reported_results_.push_back(result);
  }
  std::lock_guard lock(counters_mutex_);
  ++counters_.poses_published;
  if (result.state == TrackingState::kLost || result.input_rejected)
    last_reason_ = "frame " + std::to_string(result.sequence) + ": " + result.reason;
}

void SlamDaemon::publishMapChanges() {
  const auto current = pipeline_->map();
  if (current->version == published_map_->version) return;
  dds::MapUpdate update = dds::mapUpdate(
      published_map_->value, *current, options_.points_per_chunk,
      [&](const SE3& T_world_tracked) { return pipeline_->toCalibratedCamera(T_world_tracked); });
  for (msg::Keyframe& keyframe : update.keyframes)
    write(keyframe_writer_, keyframe, "a keyframe");
  for (const std::uint64_t id : update.removed_keyframes) {
    msg::Keyframe key;
    key.id(id);
    dispose(keyframe_writer_, key, "a keyframe disposal");
  }
  for (msg::MapPointChunk& chunk : update.chunks)
    write(map_writer_, chunk, "a map-point chunk");
  for (const std::uint32_t chunk : update.emptied_chunks) {
    msg::MapPointChunk key;
    key.chunk(chunk);
    dispose(map_writer_, key, "a map-point chunk disposal");
  }
  if (update.trajectory) write(trajectory_writer_, *update.trajectory, "the keyframe trajectory");
  published_map_ = current;
}

void SlamDaemon::publishHealth() {
  const SteadyClock::time_point now = SteadyClock::now();
  const double period_s = std::chrono::duration<double>(now - last_report_).count();
  last_report_ = now;
  dds::DaemonHealth health;
  health.uptime_s = std::chrono::duration<double>(now - created_).count();
  health.state = last_state_;
  {
    std::lock_guard lock(counters_mutex_);
    health.last_reason = last_reason_;
    health.frames_received = counters_.frames_received;
    health.rejected = counters_.rejected;
  }
  {
    std::lock_guard lock(received_mutex_);
    health.receive_queue = receive_counters_;
    health.receive_queue.depth = received_.size();
  }
  std::optional<PipelineCounters> pipeline;
  if (pipeline_) {
    pipeline = pipeline_->counters();
    if (period_s > 0) {
      health.input_fps = double(pipeline->input.pushed - last_input_pushed_) / period_s;
      health.tracking_fps = double(pipeline->results.pushed - last_results_pushed_) / period_s;
    }
    last_input_pushed_ = pipeline->input.pushed;
    last_results_pushed_ = pipeline->results.pushed;
    health.calibrated = true;
    health.map_version = published_map_->version;
    health.map_keyframes = static_cast<std::uint32_t>(published_map_->value.keyframes.size());
    health.map_points = static_cast<std::uint32_t>(published_map_->value.points.size());
  }
  const double wall = wallClockSeconds();
  msg::Status status = encodeStatus(health, pipeline, wall);
  write(status_writer_, status, "the status");
  msg::StageTimings timings = timings_.summary(dds::toTimeMessage(wall));
  write(timings_writer_, timings, "the stage timings");
}

}  // namespace modslam
