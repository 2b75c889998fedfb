#include "services/dds/slam_messages.hpp"

#include <cmath>
#include <limits>
#include <set>

#include "core/timing/latency_summary.hpp"
#include "services/dds/common_messages.hpp"

namespace modslam::dds {

namespace {

constexpr Stage kPipelineStages[] = {Stage::kDequeued,        Stage::kFeaturesDone,    Stage::kMotionTracked,
                                     Stage::kLocalMapTracked, Stage::kKeyframeDecided, Stage::kPosePublished};

// Index order of StageTimingWindow::FrameDurations: the pipeline stages, then the spans.
constexpr std::string_view kSpanNames[] = {"tracking", "end_to_end", "transport", "sensor_to_pose"};

std::string_view reportedStageName(std::size_t index) {
  constexpr std::size_t pipeline = std::size(kPipelineStages);
  return index < pipeline ? stageName(kPipelineStages[index]) : kSpanNames[index - pipeline];
}

std::optional<double> nanosecondsToMilliseconds(std::int64_t from_ns, std::int64_t to_ns) {
  if (from_ns == 0 || to_ns == 0) return std::nullopt;
  return double(to_ns - from_ns) * 1e-6;
}

msg::QueueStatus queueStatus(const std::string& name, const QueueCounters& counters) {
  msg::QueueStatus q;
  q.name(name);
  q.depth(static_cast<std::uint32_t>(counters.depth));
  q.capacity(static_cast<std::uint32_t>(counters.capacity));
  q.high_water(static_cast<std::uint32_t>(counters.high_water));
  q.pushed(counters.pushed);
  q.dropped(counters.dropped);
  return q;
}

}  // namespace

msg::TrackingState toMessage(TrackingState state) {
  switch (state) {
    case TrackingState::kNotInitialised:
      return msg::TRACKING_NOT_INITIALISED;
    case TrackingState::kOk:
      return msg::TRACKING_OK;
    case TrackingState::kLost:
      return msg::TRACKING_LOST;
    case TrackingState::kRelocalised:
      return msg::TRACKING_RELOCALISED;
  }
  return msg::TRACKING_LOST;
}

TrackingState fromMessage(msg::TrackingState state) {
  switch (state) {
    case msg::TRACKING_NOT_INITIALISED:
      return TrackingState::kNotInitialised;
    case msg::TRACKING_OK:
      return TrackingState::kOk;
    case msg::TRACKING_LOST:
      return TrackingState::kLost;
    case msg::TRACKING_RELOCALISED:
      return TrackingState::kRelocalised;
  }
  return TrackingState::kLost;
}

msg::PoseEstimate encodePose(const TrackingResult& result, const InputStamps& input,
                             std::int64_t published_ns, const CameraPoseConversion& to_calibrated) {
  msg::PoseEstimate m;
  m.stamp(toTimeMessage(result.stamp));
  m.frame_number(result.sequence);
  m.state(toMessage(result.state));
  m.pose_valid(result.pose_valid);
  m.pose().pose(toMessage(result.pose_valid ? result.T_world_camera : SE3()));
  m.pose().covariance_known(false);  // the tracker reports inliers, not a covariance
  m.reason(result.reason);
  m.is_keyframe(result.keyframe);
  m.keyframe_id(result.keyframe ? result.keyframe_id.value : 0);
  m.features(static_cast<std::uint32_t>(result.features));
  m.depth_features(static_cast<std::uint32_t>(result.depth_features));
  m.inliers(static_cast<std::uint32_t>(result.inliers));
  m.map_version(result.map_version);
  if (result.pose_valid && result.reference_keyframe.valid()) {
    // T_reference_camera relates tracked camera frames; keyframes go on the wire as calibrated cameras
    // (to_calibrated(T) = T * T_tracked_calibrated), so the relative pose on the wire is conjugated by it.
    m.reference_valid(true);
    m.reference_keyframe_id(result.reference_keyframe.value);
    m.pose_in_reference(toMessage(to_calibrated(SE3()).inverse() * to_calibrated(result.T_reference_camera)));
  }

  const auto reached = [&](Stage stage) -> std::int64_t {
    const auto ms = result.trace.millisecondsBetween(Stage::kReceived, stage);
    if (!ms || input.received_ns == 0) return 0;
    return input.received_ns + std::llround(*ms * 1e6);
  };
  msg::LatencyTrace& trace = m.trace();
  trace.published_by_sensor_ns(input.published_by_sensor_ns);
  trace.received_ns(input.received_ns);
  trace.dequeued_ns(reached(Stage::kDequeued));
  trace.features_done_ns(reached(Stage::kFeaturesDone));
  trace.motion_tracked_ns(reached(Stage::kMotionTracked));
  trace.pose_done_ns(reached(Stage::kLocalMapTracked));
  trace.keyframe_decided_ns(reached(Stage::kKeyframeDecided));
  trace.pose_published_ns(published_ns);
  trace.matching_ms(result.matching_ms);
  trace.pose_optimisation_ms(result.pose_optimisation_ms);
  return m;
}

std::optional<msg::Odometry> encodeOdometry(const TrackingResult& result,
                                            const CameraPoseConversion& to_calibrated) {
  if (!result.pose_valid || !result.T_odom_camera) return std::nullopt;
  const PoseWithCovariance& odometry = *result.T_odom_camera;
  msg::Odometry m;
  m.stamp(toTimeMessage(result.stamp));
  m.frame_id("odom");
  m.pose().pose(toMessage(to_calibrated(odometry.pose)));
  m.pose().covariance_known(odometry.covariance_known);
  if (odometry.covariance_known) {
    // to_calibrated(T) = T * T_tracked_calibrated, and T * exp(d) * C = T * C * exp(Ad(C^-1) d).
    const Matrix6d adjoint = to_calibrated(SE3()).inverse().adjoint();
    const Matrix6d covariance = adjoint * odometry.covariance * adjoint.transpose();
    for (int row = 0; row < 6; ++row)
      for (int column = 0; column < 6; ++column)
        m.pose().covariance()[6 * row + column] = covariance(row, column);
  }
  return m;
}

TrackingResult decodePose(const msg::PoseEstimate& m) {
  TrackingResult r;
  r.sequence = m.frame_number();
  r.stamp = toSeconds(m.stamp());
  r.state = fromMessage(m.state());
  r.pose_valid = m.pose_valid();
  r.T_world_camera = fromMessage(m.pose().pose());
  r.reason = m.reason();
  r.keyframe = m.is_keyframe();
  if (r.keyframe) r.keyframe_id = SampleId{m.keyframe_id()};
  r.features = static_cast<int>(m.features());
  r.depth_features = static_cast<int>(m.depth_features());
  r.inliers = static_cast<int>(m.inliers());
  r.map_version = m.map_version();
  if (m.reference_valid()) {
    r.reference_keyframe = SampleId{m.reference_keyframe_id()};
    r.T_reference_camera = fromMessage(m.pose_in_reference());
  }
  const msg::LatencyTrace& t = m.trace();
  const std::pair<Stage, std::int64_t> stamps[] = {
      {Stage::kReceived, t.received_ns()},           {Stage::kDequeued, t.dequeued_ns()},
      {Stage::kFeaturesDone, t.features_done_ns()},  {Stage::kMotionTracked, t.motion_tracked_ns()},
      {Stage::kLocalMapTracked, t.pose_done_ns()},   {Stage::kKeyframeDecided, t.keyframe_decided_ns()},
      {Stage::kPosePublished, t.pose_published_ns()}};
  for (const auto& [stage, ns] : stamps)
    if (ns != 0) r.trace.stamp(stage, SteadyClock::time_point(std::chrono::nanoseconds(ns)));
  r.matching_ms = t.matching_ms();
  r.pose_optimisation_ms = t.pose_optimisation_ms();
  return r;
}

msg::Keyframe encodeKeyframe(const Keyframe& keyframe, std::uint64_t map_version,
                             const CameraPoseConversion& to_calibrated) {
  msg::Keyframe m;
  m.id(keyframe.sample.id.value);
  m.stamp(toTimeMessage(keyframe.sample.stamp));
  m.pose(toMessage(to_calibrated(keyframe.sample.T_world_camera)));
  std::uint32_t landmarks = 0;
  if (keyframe.landmarks)
    for (const LandmarkId& id : *keyframe.landmarks)
      landmarks += id.valid();
  m.landmarks(landmarks);
  // Sample ids are allocated per keyframe from 0, so the root is keyframe 0 and "parent 0" names it.
  m.parent(keyframe.parent.valid() ? keyframe.parent.value : 0);
  m.map_version(map_version);
  return m;
}

msg::MapPointChunk encodeMapPointChunk(const KeyframeMap& map, std::uint32_t chunk,
                                       std::uint32_t points_per_chunk, std::uint64_t map_version) {
  msg::MapPointChunk m;
  m.chunk(chunk);
  m.points_per_chunk(points_per_chunk);
  m.map_version(map_version);
  const std::uint64_t first = std::uint64_t(chunk) * points_per_chunk;
  for (std::uint64_t id = first; id < first + points_per_chunk; ++id) {
    const MapPoint* point = map.points.find(LandmarkId(id));
    if (!point) continue;
    msg::MapPoint p;
    p.id(id);
    p.position().x(point->landmark.position_world.x());
    p.position().y(point->landmark.position_world.y());
    p.position().z(point->landmark.position_world.z());
    p.observations(static_cast<std::uint32_t>(point->observations.size()));
    m.points().push_back(std::move(p));
  }
  return m;
}

MapUpdate mapUpdate(const KeyframeMap& previous, const Versioned<KeyframeMap>& current,
                    std::uint32_t points_per_chunk, const CameraPoseConversion& to_calibrated) {
  MapUpdate update;
  const KeyframeMap& now = current.value;
  const std::uint64_t version = current.version;

  const MapDifference changed = difference(previous, now);
  bool existing_keyframe_moved = false;
  for (const SampleId id : changed.keyframes_changed) {
    msg::Keyframe message = encodeKeyframe(*now.keyframes.find(id), version, to_calibrated);
    if (const Keyframe* before = previous.keyframes.find(id)) {
      const msg::Keyframe old = encodeKeyframe(*before, version, to_calibrated);
      if (old == message) continue;
      existing_keyframe_moved = existing_keyframe_moved || !(old.pose() == message.pose());
    }
    update.keyframes.push_back(std::move(message));
  }
  for (const SampleId id : changed.keyframes_removed)
    update.removed_keyframes.push_back(id.value);

  std::set<std::uint32_t> candidate_chunks;
  for (const LandmarkId id : changed.points_changed)
    candidate_chunks.insert(chunkOf(id, points_per_chunk));
  for (const LandmarkId id : changed.points_removed)
    candidate_chunks.insert(chunkOf(id, points_per_chunk));
  for (const std::uint32_t chunk : candidate_chunks) {
    msg::MapPointChunk message = encodeMapPointChunk(now, chunk, points_per_chunk, version);
    if (message.points().empty()) {
      update.emptied_chunks.push_back(chunk);  // only removals lead here, so the chunk held points before
      continue;
    }
    if (encodeMapPointChunk(previous, chunk, points_per_chunk, version).points() == message.points())
      continue;
    update.chunks.push_back(std::move(message));
  }

  if (existing_keyframe_moved) {
    msg::KeyframeTrajectory trajectory;
    trajectory.map_version(version);
    now.keyframes.forEach([&](const std::shared_ptr<const Keyframe>& keyframe) {
      msg::KeyframePose pose;
      pose.id(keyframe->sample.id.value);
      pose.stamp(toTimeMessage(keyframe->sample.stamp));
      pose.pose(toMessage(to_calibrated(keyframe->sample.T_world_camera)));
      trajectory.keyframes().push_back(std::move(pose));
    });
    update.trajectory = std::move(trajectory);
  }
  return update;
}

msg::Status encodeStatus(const DaemonHealth& health, const std::optional<PipelineCounters>& pipeline,
                         double wall_clock_seconds) {
  msg::Status m;
  m.stamp(toTimeMessage(wall_clock_seconds));
  m.uptime_s(health.uptime_s);
  m.state(toMessage(health.state));
  m.last_reason(health.last_reason);
  m.input_fps(health.input_fps);
  m.tracking_fps(health.tracking_fps);
  m.frames_received(health.frames_received);
  std::map<std::string, std::uint64_t> rejected = health.rejected;
  m.queues().push_back(queueStatus("receive", health.receive_queue));
  if (pipeline) {
    m.frames_tracked(pipeline->tracked);
    m.frames_lost(pipeline->lost);
    m.keyframes_inserted(pipeline->keyframes_inserted);
    m.queues().push_back(queueStatus("input", pipeline->input));
    m.queues().push_back(queueStatus("results", pipeline->results));
    m.queues().push_back(queueStatus("keyframes", pipeline->keyframes));
    m.queues().push_back(queueStatus("loop_keyframes", pipeline->loop_keyframes));
    m.loops_closed(pipeline->loops_closed);
    m.loops_refused(pipeline->loops_refused);
    m.maps_started(pipeline->maps_started);
    m.maps_merged(pipeline->maps_merged);
    m.mapping_failures(pipeline->mapping_failures);
    m.loop_closing_failures(pipeline->loop_closing_failures);
    for (const auto& [reason, count] : pipeline->rejected)
      rejected[reason] += count;
  }
  for (const auto& [reason, count] : rejected) {
    msg::NamedCount entry;
    entry.name(reason);
    entry.count(count);
    m.rejected().push_back(std::move(entry));
  }
  m.calibrated(health.calibrated);
  m.map_version(health.map_version);
  m.map_keyframes(health.map_keyframes);
  m.map_points(health.map_points);
  m.localization(health.localization);
  m.map_file(health.map_file);
  m.map_saves(health.map_saves);
  m.map_save_failures(health.map_save_failures);
  m.last_save_age_s(health.last_save_age_s);
  m.commands_handled(health.commands_handled);
  m.commands_refused(health.commands_refused);
  if (pipeline) {
    m.tracking_cpu_s(pipeline->tracking_cpu_s);
    m.mapping_cpu_s(pipeline->mapping_cpu_s);
    m.loop_closing_cpu_s(pipeline->loop_closing_cpu_s);
  }
  if (pipeline && pipeline->memory) {
    const MemoryTotals& t = *pipeline->memory;
    m.memory_valid(true);
    m.memory().iterations(t.iterations);
    m.memory().working_memory(static_cast<std::uint32_t>(t.working_memory));
    m.memory().long_term_memory(static_cast<std::uint32_t>(t.long_term_memory));
    m.memory().vocabulary_words(static_cast<std::uint32_t>(t.vocabulary_words));
    m.memory().transferred(t.transferred);
    m.memory().retrieved(t.retrieved);
    m.memory().merged(t.merged);
    m.memory().loops_closed_with_retrieved(t.loops_closed_with_retrieved);
    m.memory().last_iteration_ms(t.last_iteration_ms);
  }
  return m;
}

PipelineCounters decodeCounters(const msg::Status& m) {
  PipelineCounters c;
  std::map<std::string, QueueCounters*> queues = {{"input", &c.input},
                                                  {"results", &c.results},
                                                  {"keyframes", &c.keyframes},
                                                  {"loop_keyframes", &c.loop_keyframes}};
  for (const msg::QueueStatus& q : m.queues()) {
    const auto it = queues.find(q.name());
    if (it == queues.end()) continue;
    QueueCounters& counters = *it->second;
    counters.pushed = q.pushed();
    counters.dropped = q.dropped();
    counters.depth = q.depth();
    counters.high_water = q.high_water();
    counters.capacity = q.capacity();
    // Every item pushed and not dropped nor waiting was handed on.
    counters.popped = q.pushed() - std::min<std::uint64_t>(q.pushed(), q.dropped() + q.depth());
  }
  for (const msg::NamedCount& entry : m.rejected())
    c.rejected[entry.name()] += entry.count();
  c.tracked = m.frames_tracked();
  c.lost = m.frames_lost();
  c.keyframes_inserted = m.keyframes_inserted();
  c.mapping_failures = m.mapping_failures();
  c.loops_closed = m.loops_closed();
  c.loops_refused = m.loops_refused();
  c.maps_started = m.maps_started();
  c.maps_merged = m.maps_merged();
  c.loop_closing_failures = m.loop_closing_failures();
  c.tracking_cpu_s = m.tracking_cpu_s();
  c.mapping_cpu_s = m.mapping_cpu_s();
  c.loop_closing_cpu_s = m.loop_closing_cpu_s();
  if (m.memory_valid()) {
    MemoryTotals& t = c.memory.emplace();
    t.iterations = m.memory().iterations();
    t.working_memory = m.memory().working_memory();
    t.long_term_memory = m.memory().long_term_memory();
    t.vocabulary_words = m.memory().vocabulary_words();
    t.transferred = m.memory().transferred();
    t.retrieved = m.memory().retrieved();
    t.merged = m.memory().merged();
    t.loops_closed = m.loops_closed();
    t.loops_closed_with_retrieved = m.memory().loops_closed_with_retrieved();
    t.last_iteration_ms = m.memory().last_iteration_ms();
  }
  return c;
}

StageTimingWindow::StageTimingWindow(std::size_t frames) : capacity_(std::max<std::size_t>(frames, 1)) {}

void StageTimingWindow::add(const TrackingResult& result, const msg::LatencyTrace& trace) {
  static_assert(std::size(kPipelineStages) + std::size(kSpanNames) == kStages);
  FrameDurations durations;
  durations.fill(std::numeric_limits<double>::quiet_NaN());
  const auto set = [&](std::size_t index, const std::optional<double>& ms) {
    if (ms) durations[index] = *ms;
  };
  std::size_t index = 0;
  for (const Stage stage : kPipelineStages)
    set(index++, result.trace.stageMilliseconds(stage));
  set(index++, result.trace.millisecondsBetween(Stage::kDequeued, Stage::kPosePublished));
  set(index++, result.trace.millisecondsBetween(Stage::kReceived, Stage::kPosePublished));
  set(index++, nanosecondsToMilliseconds(trace.published_by_sensor_ns(), trace.received_ns()));
  set(index++, nanosecondsToMilliseconds(trace.published_by_sensor_ns(), trace.pose_published_ns()));
  frames_.push_back(durations);
  if (frames_.size() > capacity_) frames_.pop_front();
}

msg::StageTimings StageTimingWindow::summary(const msg::Time& stamp) const {
  msg::StageTimings m;
  m.stamp(stamp);
  m.window_frames(static_cast<std::uint32_t>(frames_.size()));
  for (std::size_t index = 0; index < kStages; ++index) {
    std::vector<double> samples;
    samples.reserve(frames_.size());
    for (const FrameDurations& frame : frames_)
      if (!std::isnan(frame[index])) samples.push_back(frame[index]);
    if (samples.empty()) continue;
    const LatencySummary s = summarizeLatency(std::move(samples));
    msg::StageStatistics stage;
    stage.stage(std::string(reportedStageName(index)));
    stage.count(s.count);
    stage.mean_ms(s.mean);
    stage.p50_ms(s.p50);
    stage.p90_ms(s.p90);
    stage.p99_ms(s.p99);
    stage.max_ms(s.max);
    m.stages().push_back(std::move(stage));
  }
  return m;
}

}  // namespace modslam::dds
