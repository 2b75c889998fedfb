#include "services/daemon/slam_daemon.hpp"

#include "core/logging/log.hpp"
#include "modslam_idl/sensorsPubSubTypes.h"
#include "modslam_idl/slamPubSubTypes.h"
#include "services/dds/common_messages.hpp"
#include "services/dds/sensor_messages.hpp"

namespace modslam {

namespace {
using namespace std::chrono_literals;

// How long the publisher thread waits for a result before it looks at the map, the clock and stop().
constexpr auto kResultPoll = 20ms;
// Frames taken from DDS and not yet handed to the pipeline; the input thread only decodes and submits, so
// more than one waits only when the machine stalls.
constexpr std::size_t kReceiveCapacity = 4;
// A bound on the in-flight table in case results stop coming (it holds a few entries in normal running).
constexpr std::size_t kMaxFramesInFlight = 4096;
// An external odometry stamp this far before the newest one is a restarted source, not a late sample.
constexpr double kOdometryRestartGap = 1.0;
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

class SlamDaemon::CommandListener : public fdds::DataReaderListener {
 public:
  explicit CommandListener(SlamDaemon& daemon) : daemon_(daemon) {}
  void on_data_available(fdds::DataReader* reader) override { daemon_.receiveCommands(reader); }

 private:
  SlamDaemon& daemon_;
};

SlamDaemon::SlamDaemon(const DaemonOptions& options, const ComponentRegistry& registry)
    : options_(options),
      registry_(registry),
      config_calibration_(calibrationFromConfig(options.config)),
      intake_(kReceiveCapacity),
      in_flight_(kMaxFramesInFlight),
      timings_(options.timing_window_frames) {
  if (options_.points_per_chunk == 0) throw std::invalid_argument("points_per_chunk must be positive");
  localization_ = options_.localization;
  if (!options_.map_file.empty()) {
    map_to_load_ = std::make_shared<const SavedMap>(loadMap(options_.map_file));
    logger()->info("map {} loaded: {} keyframes, {} landmarks", options_.map_file.string(),
                   map_to_load_->map.keyframes.size(), map_to_load_->map.points.size());
  }
  if (config_calibration_) {
    pipeline_ = buildPipeline(*config_calibration_, map_to_load_);  // started by start()
    adoptCalibration(*config_calibration_);
  } else {
    for (const CameraCalibration& calibration : standInCalibrations())
      buildPipeline(calibration, nullptr);
  }
  map_saver_ =
      std::make_unique<MapSaver>(options_.save_map_file.empty() ? options_.map_file : options_.save_map_file,
                                 options_.autosave_period, [this] { return currentPipeline(); });
  participant_ = std::make_unique<dds::Participant>(options_.participant);
  pose_writer_ = participant_->createWriter<msg::PoseEstimatePubSubType>(dds::topics::kPose);
  odometry_writer_ = participant_->createWriter<msg::OdometryPubSubType>(dds::topics::kOdometry);
  map_publisher_ =
      std::make_unique<MapPublisher>(*participant_, options_.points_per_chunk, publication_failures_);
  status_writer_ = participant_->createWriter<msg::StatusPubSubType>(dds::topics::kStatus);
  timings_writer_ = participant_->createWriter<msg::StageTimingsPubSubType>(dds::topics::kStageTimings);
  reply_writer_ = participant_->createWriter<msg::CommandReplyPubSubType>(dds::topics::kCommandReplies);
}

SlamDaemon::~SlamDaemon() {
  stop();
}

std::shared_ptr<SlamSystem> SlamDaemon::buildPipeline(const CameraCalibration& calibration,
                                                      std::shared_ptr<const SavedMap> map) const {
  Composition composition = Composition::load(options_.config);
  composition.raw("camera");
  PipelineOverrides overrides;
  overrides.input_policy = OverflowPolicy::kDropOldest;  // a live camera never waits: track the freshest
  // Every tracked frame's pose is published: if writing stalls, tracking waits and the input queue drops
  // old frames instead of the result queue dropping poses.
  overrides.result_policy = OverflowPolicy::kBlock;
  overrides.external_odometry = external_odometry_;
  overrides.map = std::move(map);
  overrides.localization = localization_.load();
  std::shared_ptr<SlamSystem> pipeline = makeSlamSystem(composition, registry_, calibration, overrides);
  composition.finish();
  return pipeline;
}

void SlamDaemon::adoptCalibration(const CameraCalibration& calibration) {
  accepted_calibration_ = calibration;
  camera_ =
      AcceptedCamera{std::holds_alternative<StereoCalibration>(calibration), dds::expectationOf(calibration)};
}

std::size_t SlamDaemon::currentMapKeyframes() {
  const std::shared_ptr<SlamSystem> pipeline = currentPipeline();
  return pipeline ? pipeline->map()->value.keyframes.size() : 0;
}

std::shared_ptr<SlamSystem> SlamDaemon::currentPipeline() {
  std::lock_guard lock(input_mutex_);
  return pipeline_;
}

namespace {
// Subscribers learn of a map by its changes: a pipeline that starts with a loaded map publishes all of it.
void startPublishing(MapPublisher& publisher) {
  publisher.startFrom(std::make_shared<const Versioned<KeyframeMap>>());
  publisher.pipelineReplaced();
}
}  // namespace

void SlamDaemon::installPipeline(std::shared_ptr<SlamSystem> pipeline, const CameraCalibration& calibration) {
  pipeline->start();
  startPublishing(*map_publisher_);
  std::lock_guard lock(input_mutex_);
  if (stopping_) return;  // stop() came first; the unused pipeline is joined on return
  adoptCalibration(calibration);
  pipeline_ = std::move(pipeline);
  logger()->info("calibrated: {} camera {}x{}; tracking starts", camera_->stereo ? "stereo" : "RGB-D",
                 camera_->expectation.width, camera_->expectation.height);
}

void SlamDaemon::start() {
  if (started_) return;
  started_ = true;
  if (pipeline_) {
    pipeline_->start();
    startPublishing(*map_publisher_);
  }
  map_saver_->start();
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
  external_odometry_listener_ = std::make_unique<dds::SampleListener<msg::Odometry>>(
      [this](const msg::Odometry& message, const fdds::SampleInfo& info) {
        if (info.valid_data) receiveExternalOdometry(message);
      });
  external_odometry_reader_ = participant_->createReader<msg::OdometryPubSubType>(
      dds::topics::kExternalOdometry, external_odometry_listener_.get());
  command_listener_ = std::make_unique<CommandListener>(*this);
  command_reader_ =
      participant_->createReader<msg::CommandPubSubType>(dds::topics::kCommands, command_listener_.get());
  logger()->info("modslamd on DDS domain {}: {}", participant_->domain(),
                 config_calibration_
                     ? "calibrated from the config"
                     : "waiting for a calibration on " + std::string(dds::topics::kCalibration.name));
}

void SlamDaemon::stop() {
  if (!started_ || stopped_) return;
  stopped_ = true;
  SlamSystem* pipeline = nullptr;
  {
    std::lock_guard lock(input_mutex_);
    receiving_ = false;
    stopping_ = true;
    pipeline = pipeline_.get();
  }
  calibration_arrived_.notify_all();
  // Reception ends first: no callback starts after this, and one already running sees the receive queue
  // closed (or receiving_ == false) and returns. The readers themselves go with the participant.
  for (fdds::DataReader* reader :
       {rgbd_reader_, stereo_reader_, calibration_reader_, external_odometry_reader_, command_reader_})
    if (reader) reader->set_listener(nullptr, fdds::StatusMask::none());
  intake_.close();
  input_thread_.join();            // hands every frame received so far to the pipeline
  if (pipeline) pipeline->stop();  // tracks what was accepted while the publisher thread keeps writing
  pipeline_drained_ = true;
  publisher_.join();
  map_saver_->stop();  // the last save, of the map as every accepted frame left it
  std::vector<fdds::DataWriter*> writers = map_publisher_->writers();
  writers.insert(writers.end(), {pose_writer_, status_writer_, timings_writer_, reply_writer_});
  for (fdds::DataWriter* writer : writers)
    writer->wait_for_acknowledgments(kFinalAcknowledgementWait);
  participant_.reset();
  const DaemonCounters c = counters();
  logger()->info("stopped: {} frames received, {} poses published, {} stream restarts", c.frames_received,
                 c.poses_published, c.stream_restarts);
}

DaemonCounters SlamDaemon::counters() const {
  return health_.counters();
}

template <class Message>
void SlamDaemon::receiveFrames(fdds::DataReader* reader) {
  Message message;
  fdds::SampleInfo info;
  while (reader->take_next_sample(&message, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    health_.countReceived();
    // A full queue drops its oldest frame (the input thread fell behind: keep the freshest), counted.
    if (!intake_.push({std::move(message), SteadyClock::now(), info.publication_handle})) return;
  }
}

void SlamDaemon::inputLoop() {
  while (const std::optional<ReceivedFrame> frame = intake_.next())
    acceptFrame(*frame);
}

void SlamDaemon::acceptFrame(const ReceivedFrame& frame) {
  std::lock_guard lock(input_mutex_);
  dds::Decoded<SensorFrame> decoded = decodeReceivedFrame(frame, camera_);
  if (const auto* rejection = std::get_if<dds::MessageRejection>(&decoded)) {
    health_.countRejection(rejection->reason, rejection->detail);
    return;
  }
  const std::int64_t published_ns =
      std::visit([](const auto& message) { return message.publish_time_ns(); }, frame.message);
  submitFrame(std::move(std::get<SensorFrame>(decoded)), frame.received,
              dds::InputStamps{published_ns, monotonicNanoseconds(frame.received)}, frame.writer);
}

void SlamDaemon::submitFrame(SensorFrame frame, SteadyClock::time_point received,
                             const dds::InputStamps& stamps, const fdds::InstanceHandle_t& writer) {
  const double stamp = stampOf(frame);
  const std::uint64_t sequence = std::visit([](const auto& f) { return f.sequence; }, frame);
  if (const auto why = stream_.restartReason(stamp, writer, received)) {
    pipeline_->startNewStream();
    const std::uint64_t restarts = health_.countStreamRestart();
    logger()->warn("frame stream restarted at {:.6f} s (restart {}): {}", stamp, restarts, *why);
  }
  in_flight_.record(sequence, stamp, stamps);
  TracedFrame traced{std::move(frame), {}};
  traced.trace.stamp(Stage::kReceived, received);
  if (pipeline_->submit(std::move(traced))) {
    if (stream_.accepted(stamp, writer, received))
      logger()->info("frames now come from publisher {}", publisherName(writer));
    return;
  }
  // Rejected by the pipeline (it counts and logs the stamp reason itself): no result will come for it.
  stream_.rejected(stamp);
  health_.setLastReason("frame " + std::to_string(sequence) +
                        " rejected: its stamp does not follow the last frame's");
}

void SlamDaemon::framePublisherMatched(const fdds::SubscriptionMatchedStatus& status) {
  std::lock_guard lock(input_mutex_);
  if (status.current_count_change < 0) {
    logger()->info("frame publisher {} left", publisherName(status.last_publication_handle));
    stream_.unmatched(status.last_publication_handle);
  } else if (status.current_count_change > 0) {
    logger()->info("frame publisher {} joined", publisherName(status.last_publication_handle));
  }
}

void SlamDaemon::receiveExternalOdometry(const msg::Odometry& message) {
  {
    std::lock_guard lock(input_mutex_);
    if (!receiving_) return;
  }
  dds::Decoded<OdometryMeasurement> decoded = dds::decodeOdometryMeasurement(message);
  if (const auto* rejection = std::get_if<dds::MessageRejection>(&decoded)) {
    health_.countRejection(rejection->reason, "external odometry: " + rejection->detail);
    return;
  }
  const OdometryMeasurement& measurement = std::get<OdometryMeasurement>(decoded);
  if (!external_odometry_->add(measurement)) {
    // A source restarted from earlier stamps begins a new stream, as a frame publisher does.
    if (external_odometry_->restartIfBefore(measurement.stamp, kOdometryRestartGap) &&
        external_odometry_->add(measurement)) {
      health_.countStreamRestart();
      logger()->warn("external odometry starts again from stamp {:.6f}: its earlier measurements are dropped",
                     measurement.stamp);
      return;
    }
    health_.countRejection("odometry_out_of_order", "external odometry stamp " +
                                                        std::to_string(measurement.stamp) +
                                                        " is not after the previous measurement's");
  }
}

void SlamDaemon::receiveCalibrations(fdds::DataReader* reader) {
  msg::CameraCalibration message;
  fdds::SampleInfo info;
  while (reader->take_next_sample(&message, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    dds::Decoded<CameraCalibration> decoded = dds::decodeCalibration(message);
    if (const auto* rejection = std::get_if<dds::MessageRejection>(&decoded)) {
      health_.countRejection(rejection->reason, "camera '" + message.camera_id() + "': " + rejection->detail);
      continue;
    }
    const CameraCalibration& calibration = std::get<CameraCalibration>(decoded);
    std::lock_guard lock(input_mutex_);
    if (!receiving_) return;
    if (accepted_calibration_) {
      // A restarted publisher re-sends its calibration; only a different one matters.
      if (sameCalibration(*accepted_calibration_, calibration)) continue;
      health_.countRejection("calibration_changed",
                             "camera '" + message.camera_id() +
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
    calibration_arrived_.wait_until(lock, last_report_ + options_.status_period, [&] {
      return stopping_ || accepted_calibration_.has_value() || commands_pending_.load();
    });
    if (stopping_ || !accepted_calibration_) return;
    calibration = accepted_calibration_;
  }
  try {
    installPipeline(buildPipeline(*calibration, map_to_load_), *calibration);
  } catch (const std::exception& e) {
    // The config was checked at start-up, so this is a calibration the composition cannot use; a corrected
    // calibration may follow.
    health_.countRejection("bad_calibration", e.what());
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
    handleCommands();
    if (pipeline_) {
      if (auto result = pipeline_->nextResult(kResultPoll))
        publishResult(*result);
      else if (pipeline_drained_)
        break;
      map_publisher_->publishChanges(*pipeline_);
    }
    if (SteadyClock::now() - last_report_ >= options_.status_period) publishHealth();
  }
  if (pipeline_) map_publisher_->publishChanges(*pipeline_);
  publishHealth();
}

void SlamDaemon::publishResult(const TrackingResult& result) {
  msg::PoseEstimate pose = encodePose(
      result, in_flight_.take(result.sequence, result.stamp), dds::monotonicNanoseconds(),
      [this](const SE3& T_world_tracked) { return pipeline_->toCalibratedCamera(T_world_tracked); });
  publication_failures_.write(pose_writer_, pose, "a pose");
  if (auto odometry = dds::encodeOdometry(result, [this](const SE3& T_odom_tracked) {
        return pipeline_->toCalibratedCamera(T_odom_tracked);
      }))
    publication_failures_.write(odometry_writer_, *odometry, "an odometry pose");
  timings_.add(result, pose.trace());
  last_state_ = result.state;
  health_.countPublished(result);
}

void SlamDaemon::publishHealth() {
  const SteadyClock::time_point now = SteadyClock::now();
  const double period_s = std::chrono::duration<double>(now - last_report_).count();
  last_report_ = now;
  dds::DaemonHealth health;
  health.uptime_s = std::chrono::duration<double>(now - created_).count();
  health.state = last_state_;
  health.last_reason = health_.lastReason();
  const DaemonCounters counts = health_.counters();
  health.frames_received = counts.frames_received;
  health.rejected = counts.rejected;
  health.receive_queue = intake_.counters();
  std::optional<PipelineCounters> pipeline;
  if (pipeline_) {
    pipeline = pipeline_->counters();
    const FrameRates rates = frame_rates_.update(*pipeline, period_s);
    health.input_fps = rates.input_fps;
    health.tracking_fps = rates.tracking_fps;
    health.calibrated = true;
    const Versioned<KeyframeMap>& published = *map_publisher_->published();
    health.map_version = published.version;
    health.map_keyframes = static_cast<std::uint32_t>(published.value.keyframes.size());
    health.map_points = static_cast<std::uint32_t>(published.value.points.size());
  }
  health.localization = localization_.load();
  health.map_file = map_saver_->file().string();
  const MapSaver::Counters saves = map_saver_->counters();
  health.map_saves = saves.saves;
  health.map_save_failures = saves.failures;
  if (saves.last_save) health.last_save_age_s = std::chrono::duration<double>(now - *saves.last_save).count();
  health.commands_handled = commands_handled_.load();
  health.commands_refused = commands_refused_.load();
  const double wall = wallClockSeconds();
  msg::Status status = encodeStatus(health, pipeline, wall);
  publication_failures_.write(status_writer_, status, "the status");
  msg::StageTimings timings = timings_.summary(dds::toTimeMessage(wall));
  publication_failures_.write(timings_writer_, timings, "the stage timings");
}

// --- Service commands -----------------------------------------------------------------------------------

void SlamDaemon::receiveCommands(fdds::DataReader* reader) {
  msg::Command message;
  fdds::SampleInfo info;
  while (reader->take_next_sample(&message, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    std::lock_guard lock(commands_mutex_);
    commands_.push_back(message);
    commands_pending_ = true;
  }
  // The publisher thread may be waiting for a calibration: it answers first. Taking the mutex it waits
  // under orders this notification after its last look at the flag.
  { std::lock_guard lock(input_mutex_); }
  calibration_arrived_.notify_all();
}

void SlamDaemon::handleCommands() {
  while (true) {
    msg::Command request;
    {
      std::lock_guard lock(commands_mutex_);
      if (commands_.empty()) {
        commands_pending_ = false;
        return;
      }
      request = std::move(commands_.front());
      commands_.pop_front();
    }
    answer(request);
  }
}

void SlamDaemon::answer(const msg::Command& request) {
  logger()->info("command from {} ({}): {} {}", request.client(), request.correlation_id(), request.name(),
                 request.argument());
  const auto parsed = parseServiceCommand(request.name(), request.argument());
  if (const auto* refusal = std::get_if<CommandReplyText>(&parsed)) return reply(request, *refusal);
  const ServiceCommand& command = std::get<ServiceCommand>(parsed);
  switch (command.kind) {
    case ServiceCommand::Kind::kStatus:
      return reply(request, {CommandResult::kOk, statusText()});
    case ServiceCommand::Kind::kMode: {
      const char* mode = command.localization ? "localization" : "mapping";
      if (pipeline_ && !pipeline_->setLocalization(command.localization))
        return reply(request,
                     {CommandResult::kUnavailable, "this composition has no localisation-only mode"});
      localization_ = command.localization;
      return reply(request, {CommandResult::kOk,
                             std::string("mode ") + mode +
                                 (pipeline_ ? " from the next frame" : " once the camera is calibrated")});
    }
    case ServiceCommand::Kind::kSave:
      // Replied to from the saver's thread once the file is complete.
      map_saver_->requestSave(command.file,
                              [this, request](const CommandReplyText& done) { reply(request, done); });
      return;
    case ServiceCommand::Kind::kLoad: {
      std::shared_ptr<const SavedMap> map;
      try {
        map = std::make_shared<const SavedMap>(loadMap(command.file));
      } catch (const std::exception& e) {
        return reply(request, {CommandResult::kFailed, e.what()});
      }
      const std::string what = "loaded " + command.file + ": " + std::to_string(map->map.keyframes.size()) +
                               " keyframes, " + std::to_string(map->map.points.size()) +
                               " landmarks; relocalising in it";
      return reply(request, replacePipeline(std::move(map), what));
    }
    case ServiceCommand::Kind::kReset:
      return reply(request, replacePipeline(nullptr, "reset: tracking starts a new, empty map"));
  }
}

CommandReplyText SlamDaemon::replacePipeline(std::shared_ptr<const SavedMap> map, const std::string& what) {
  std::optional<CameraCalibration> calibration;
  {
    std::lock_guard lock(input_mutex_);
    if (pipeline_) calibration = accepted_calibration_;
  }
  if (!calibration)
    return {CommandResult::kUnavailable, "no camera calibration yet: there is no map to replace"};
  std::shared_ptr<SlamSystem> fresh;
  try {
    fresh = buildPipeline(*calibration, map);
  } catch (const std::exception& e) {
    return {CommandResult::kFailed, e.what()};
  }
  fresh->start();
  std::shared_ptr<SlamSystem> old;
  {
    std::lock_guard lock(input_mutex_);
    // stop() takes the pipeline to stop under this mutex: once it has, the pipeline stays.
    if (stopping_) return {CommandResult::kUnavailable, "modslamd is stopping"};
    old = std::move(pipeline_);
    pipeline_ = fresh;
  }
  // Frames the old pipeline accepted are still tracked and their poses published; results of the new one
  // wait in its queue meanwhile.
  std::atomic<bool> stopped{false};
  std::thread stopper([&] {
    old->stop();
    stopped = true;
  });
  while (true) {
    const bool was_stopped = stopped.load();
    if (auto result = old->nextResult(kResultPoll))
      publishResult(*result);
    else if (was_stopped)
      break;
  }
  stopper.join();
  map_publisher_->pipelineReplaced();
  logger()->info("{}", what);
  return {CommandResult::kOk, what};
}

std::string SlamDaemon::statusText() {
  std::string text = std::string("state ") + trackingStateName(last_state_) + ", mode " +
                     (localization_ ? "localization" : "mapping");
  if (pipeline_) {
    const auto map = pipeline_->map();
    text += ", map version " + std::to_string(map->version) + ": " +
            std::to_string(map->value.keyframes.size()) + " keyframes, " +
            std::to_string(map->value.points.size()) + " landmarks";
  } else {
    text += ", no calibration yet";
  }
  const MapSaver::Counters saves = map_saver_->counters();
  text += ", map file " + (map_saver_->file().empty() ? std::string("none") : map_saver_->file().string()) +
          " (" + std::to_string(saves.saves) + " saves, " + std::to_string(saves.failures) + " failed)";
  return text;
}

void SlamDaemon::reply(const msg::Command& request, const CommandReplyText& reply) {
  msg::CommandReply message;
  message.client(request.client());
  message.correlation_id(request.correlation_id());
  message.result(static_cast<msg::CommandResult>(reply.result));
  message.message(reply.message);
  (reply.result == CommandResult::kOk ? commands_handled_ : commands_refused_)++;
  if (reply.result != CommandResult::kOk)
    logger()->warn("command {} {} refused ({}): {}", request.name(), request.argument(),
                   commandResultName(reply.result), reply.message);
  // DataWriter::write is thread-safe: the publisher and the map saver threads both reply.
  if (!reply_writer_->write(&message))
    logger()->error("the reply to command {} ({}) could not be written", request.name(),
                    request.correlation_id());
}

}  // namespace modslam
