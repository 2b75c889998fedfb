#include "services/offline/dataset_runner.hpp"

#include <exception>
#include <fstream>
#include <stdexcept>
#include <thread>

#include <nlohmann/json.hpp>

#include "core/logging/log.hpp"
#include "services/reporting/latency_statistics.hpp"
#include "services/reporting/pipeline_reports.hpp"

namespace modslam {

namespace {
using namespace std::chrono_literals;

nlohmann::json unreadableJson(const UnreadableFrame& frame) {
  return {{"index", frame.index}, {"stamp", frame.stamp}, {"error", frame.error}};
}

// Fills the trajectories, counters, reports and map from a stopped pipeline and the `results` it produced;
// what the feeding measured (frame counts, lateness, times) is left as it is.
void completeRun(DatasetRunResult& run, const SlamSystem& pipeline) {
  for (const auto& r : run.results)
    if (r.pose_valid) run.trajectory.push_back({r.stamp, r.T_world_camera});
  run.counters = pipeline.counters();
  run.mapping = pipeline.mappingReports();
  run.place_recognition = pipeline.placeRecognitionReports();
  run.loop_closures = pipeline.loopClosureReports();
  run.memory = pipeline.memoryReports();
  run.map = pipeline.map();
  for (const auto& r : run.results) {
    if (!r.pose_valid) continue;
    const auto T_world_reference = keyframePose(run.map->value, r.reference_keyframe);
    if (!T_world_reference) ++run.final_unreferenced;
    run.final_trajectory.push_back(
        {r.stamp, T_world_reference ? pipeline.toCalibratedCamera(*T_world_reference * r.T_reference_camera)
                                    : r.T_world_camera});
  }
  run.map->value.keyframes.forEach([&](const auto& keyframe) {
    run.keyframes.push_back(
        {keyframe->sample.stamp, pipeline.toCalibratedCamera(keyframe->sample.T_world_camera)});
  });
}

}  // namespace

const char* pacingName(Pacing pacing) {
  switch (pacing) {
    case Pacing::kPaced:
      return "paced";
    case Pacing::kRealtime:
      return "realtime";
    case Pacing::kUnpaced:
      return "unpaced";
  }
  return "unknown";
}

Pacing parsePacing(const std::string& name) {
  for (const Pacing pacing : {Pacing::kPaced, Pacing::kRealtime, Pacing::kUnpaced})
    if (name == pacingName(pacing)) return pacing;
  throw std::invalid_argument("unknown pacing '" + name + "' (paced, realtime or unpaced)");
}

std::string runModeName(const DatasetRunOptions& options) {
  return options.sequential ? "sequential" : pacingName(options.pacing);
}

namespace {

// When the reader hands each frame over, and how late it did. Realtime: on the recorded schedule from the
// first frame, as a live camera delivers frames whatever tracking does. Paced: the same schedule until the
// reader is held up (a full queue, a slow load); then the recorded interval after the late frame, so it
// resumes at the recorded pace instead of catching up in a burst that would shorten mapping's time per frame.
class ReaderSchedule {
 public:
  explicit ReaderSchedule(Pacing pacing) : pacing_(pacing) {}

  SteadyClock::time_point due(double stamp) const {
    if (lateness_ms_.empty()) return SteadyClock::now();
    return anchor_ + std::chrono::duration_cast<SteadyClock::duration>(
                         std::chrono::duration<double>(stamp - anchor_stamp_));
  }

  void handedOver(double stamp, SteadyClock::time_point due) {
    const auto now = SteadyClock::now();
    const bool first = lateness_ms_.empty();
    lateness_ms_.push_back(std::chrono::duration<double, std::milli>(now - due).count());
    if (first) {
      anchor_ = first_due_ = due;
      anchor_stamp_ = first_stamp_ = stamp;
    } else if (pacing_ == Pacing::kPaced && now - due > kLateFrameThreshold) {
      anchor_ = now;
      anchor_stamp_ = stamp;
    }
    last_handed_over_ = now;
    last_stamp_ = stamp;
  }

  const std::vector<double>& latenessMs() const { return lateness_ms_; }
  // How much later than the recording's own timing the last frame was handed over.
  double behindSeconds() const {
    if (lateness_ms_.empty()) return 0;
    return std::chrono::duration<double>(last_handed_over_ - first_due_).count() -
           (last_stamp_ - first_stamp_);
  }

 private:
  const Pacing pacing_;
  // The frame the next ones are scheduled from: the first, or (paced) the last one handed over late.
  SteadyClock::time_point anchor_{};
  double anchor_stamp_ = 0;
  std::vector<double> lateness_ms_;  // one per frame handed over
  SteadyClock::time_point first_due_{}, last_handed_over_{};
  double first_stamp_ = 0, last_stamp_ = 0;
};

}  // namespace

DatasetRunResult runOnDataset(const Dataset& dataset, Composition& composition,
                              const ComponentRegistry& registry, const CameraCalibration& calibration,
                              const DatasetRunOptions& options) {
  PipelineOverrides overrides;
  overrides.sequential = options.sequential;
  overrides.insertion_only_mapping = options.insertion_only_mapping;
  overrides.without_loop_closing = options.without_loop_closing;
  // Offline, every frame must be tracked: the reader waits for tracking instead of dropping frames, except
  // in realtime mode, which keeps the composition's live input policy on purpose.
  if (options.sequential || options.pacing != Pacing::kRealtime)
    overrides.input_policy = OverflowPolicy::kBlock;
  overrides.result_policy = OverflowPolicy::kBlock;
  overrides.long_term_memory_file = options.long_term_memory_file;
  overrides.external_odometry = options.external_odometry;
  overrides.map = options.map;
  overrides.localization = options.localization;
  const std::unique_ptr<SlamSystem> system = makeSlamSystem(composition, registry, calibration, overrides);
  SlamSystem& pipeline = *system;
  composition.finish();
  pipeline.start();

  DatasetRunResult run;
  run.mode = runModeName(options);
  std::atomic<bool> feeding_done{false};
  std::thread collector([&] {
    while (true) {
      auto result = pipeline.nextResult(20ms);
      if (result) {
        run.results.push_back(std::move(*result));
        continue;
      }
      if (feeding_done.load()) break;
    }
  });

  const auto start = SteadyClock::now();
  const std::size_t end = options.max_frames
                              ? std::min(dataset.size(), options.first_frame + options.max_frames)
                              : dataset.size();
  run.frames_in_range = end > options.first_frame ? end - options.first_frame : 0;
  const bool scheduled = !options.sequential && options.pacing != Pacing::kUnpaced;
  ReaderSchedule schedule(options.pacing);
  std::optional<double> first_stamp, last_stamp;
  // Whatever happens while feeding, the pipeline is stopped and the collector joined before this returns or
  // throws: a joinable thread left behind by an unwinding exception would abort the process.
  std::exception_ptr failure;
  try {
    for (std::size_t i = options.first_frame; i < end; ++i) {
      SensorFrame frame;
      try {
        frame = dataset.load(i);
      } catch (const DatasetError& e) {
        UnreadableFrame unreadable{i, dataset.stamp(i), e.what()};
        if (options.unreadable == UnreadableFramePolicy::kStop) {
          run.stopped_at = std::move(unreadable);
          break;
        }
        log::get("dataset")->warn("frame {} skipped: {}", i, unreadable.error);
        run.skipped.push_back(std::move(unreadable));
        continue;
      }
      if (options.modify_frame) options.modify_frame(i, frame);
      const double stamp = dataset.stamp(i);
      const auto due = scheduled ? schedule.due(stamp) : SteadyClock::time_point{};
      if (scheduled) std::this_thread::sleep_until(due);
      pipeline.submit(std::move(frame));
      if (scheduled) schedule.handedOver(stamp, due);
      ++run.frames_submitted;
      if (!first_stamp) first_stamp = stamp;
      last_stamp = stamp;
    }
  } catch (...) {
    failure = std::current_exception();
  }
  pipeline.stop();
  feeding_done = true;
  collector.join();
  if (failure) std::rethrow_exception(failure);
  if (!options.save_map_file.empty()) {
    try {
      const auto saved = pipeline.saveableMap();
      if (!saved)
        throw std::runtime_error("the " + composition.name() +
                                 " composition cannot save its map to a map file");
      run.map_saved = saveMap(*saved, options.save_map_file);
    } catch (const std::exception& e) {
      run.map_save_error = e.what();
      log::get("dataset")->error("map not saved: {}", run.map_save_error);
    }
  }
  run.wall_seconds = std::chrono::duration<double>(SteadyClock::now() - start).count();
  if (first_stamp) run.recorded_seconds = *last_stamp - *first_stamp;
  for (const double late_ms : schedule.latenessMs())
    run.late_frames += late_ms > std::chrono::duration<double, std::milli>(kLateFrameThreshold).count();
  run.lateness_ms = summarizeLatency(schedule.latenessMs());
  run.behind_seconds = schedule.behindSeconds();

  completeRun(run, pipeline);
  return run;
}

nlohmann::json timingsJson(const DatasetRunResult& run) {
  const nlohmann::json frames = frameTimingsJson(run.results);
  nlohmann::json timings = {{"mode", run.mode},
                            {"frames", frames["frames"]},
                            {"summary_ms", frames["summary_ms"]},
                            {"counters", countersJson(run.counters)},
                            {"mapping", mappingJson(run.mapping)},
                            {"loop_closing", loopClosingJson(run.place_recognition, run.loop_closures)},
                            {"frames_in_range", run.frames_in_range},
                            {"frames_submitted", run.frames_submitted},
                            {"frames_tracked", run.trajectory.size()},
                            {"frames_skipped", run.skipped.size()},
                            {"skipped", nlohmann::json::array()},
                            {"stopped_at", nullptr},
                            {"keyframes", run.keyframes.size()},
                            {"map_points", run.map ? run.map->value.points.size() : 0},
                            {"recorded_seconds", run.recorded_seconds},
                            {"wall_seconds", run.wall_seconds}};
  if (!run.memory.empty()) {
    nlohmann::json memory = memoryJson(run.memory);
    for (const char* total :
         {"working_memory_max", "long_term_memory", "transferred", "retrieved", "loops_closed"})
      timings[total] = memory[total];
    timings["memory"] = std::move(memory);
  }
  if (run.map_saved)
    timings["map_file"] = {{"bytes", run.map_saved->bytes}, {"write_ms", run.map_saved->write_ms}};
  else if (!run.map_save_error.empty())
    timings["map_file"] = {{"error", run.map_save_error}};
  for (const UnreadableFrame& frame : run.skipped)
    timings["skipped"].push_back(unreadableJson(frame));
  if (run.stopped_at) timings["stopped_at"] = unreadableJson(*run.stopped_at);
  // Only a paced or realtime run has a schedule to be late against.
  if (run.lateness_ms.count > 0)
    timings["reader"] = {{"lateness_ms", toJson(run.lateness_ms)},
                         {"late_frames", run.late_frames},
                         {"behind_seconds", run.behind_seconds},
                         {"late_threshold_ms", kLateFrameThreshold.count()}};
  return timings;
}

void writeRunOutputs(const DatasetRunResult& run, const std::filesystem::path& directory) {
  std::filesystem::create_directories(directory);
  writeTumTrajectory(run.trajectory, directory / "trajectory.txt");
  writeTumTrajectory(run.keyframes, directory / "keyframes.txt");
  writeTumTrajectory(run.final_trajectory, directory / "final_trajectory.txt");
  std::ofstream timings(directory / "timings.json");
  timings << timingsJson(run).dump(1) << "\n";
}

}  // namespace modslam
