#include "services/pipeline/dataset_runner.hpp"

#include <fstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "core/logging/log.hpp"
#include "services/reporting/latency_statistics.hpp"
#include "services/reporting/pipeline_reports.hpp"

namespace modslam {

namespace {
using namespace std::chrono_literals;

constexpr Stage kReportedStages[] = {Stage::kDequeued,        Stage::kFeaturesDone,    Stage::kMotionTracked,
                                     Stage::kLocalMapTracked, Stage::kKeyframeDecided, Stage::kPosePublished};
}  // namespace

void completeRun(DatasetRunResult& run, const SlamPipeline& pipeline) {
  for (const auto& r : run.results)
    if (r.pose_valid) run.trajectory.push_back({r.stamp, r.T_world_camera});
  run.counters = pipeline.counters();
  run.mapping = pipeline.mappingReports();
  run.place_recognition = pipeline.placeRecognitionReports();
  run.loop_closures = pipeline.loopClosureReports();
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

DatasetRunResult runOnDataset(const Dataset& dataset, Composition& composition,
                              const ComponentRegistry& registry, const CameraCalibration& calibration,
                              const DatasetRunOptions& options) {
  PipelineOverrides overrides;
  overrides.sequential = options.sequential;
  overrides.insertion_only_mapping = options.insertion_only_mapping;
  overrides.without_loop_closing = options.without_loop_closing;
  // Offline, every frame must be tracked: the reader waits for tracking instead of dropping frames.
  if (!options.realtime) overrides.input_policy = OverflowPolicy::kBlock;
  overrides.result_policy = OverflowPolicy::kBlock;
  SlamPipeline pipeline(composition, registry, calibration, overrides);
  composition.finish();
  pipeline.start();

  DatasetRunResult run;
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
  const double first_stamp = end > options.first_frame ? dataset.stamp(options.first_frame) : 0.0;
  for (std::size_t i = options.first_frame; i < end; ++i) {
    SensorFrame frame = dataset.load(i);
    if (options.modify_frame) options.modify_frame(i, frame);
    if (options.realtime)
      std::this_thread::sleep_until(start +
                                    std::chrono::duration_cast<SteadyClock::duration>(
                                        std::chrono::duration<double>(dataset.stamp(i) - first_stamp)));
    pipeline.submit(std::move(frame));
    ++run.frames_submitted;
  }
  pipeline.stop();
  feeding_done = true;
  collector.join();
  run.wall_seconds = std::chrono::duration<double>(SteadyClock::now() - start).count();

  completeRun(run, pipeline);
  return run;
}

nlohmann::json timingsJson(const DatasetRunResult& run) {
  nlohmann::json frames = nlohmann::json::array();
  std::map<std::string, std::vector<double>> per_stage;
  std::vector<double> end_to_end;
  for (const auto& r : run.results) {
    nlohmann::json f = {
        {"sequence", r.sequence}, {"stamp", r.stamp},       {"state", trackingStateName(r.state)},
        {"keyframe", r.keyframe}, {"features", r.features}, {"inliers", r.inliers}};
    for (const Stage stage : kReportedStages)
      if (const auto ms = r.trace.stageMilliseconds(stage)) {
        f[std::string(stageName(stage)) + "_ms"] = *ms;
        per_stage[std::string(stageName(stage))].push_back(*ms);
      }
    if (const auto tracking = r.trace.millisecondsBetween(Stage::kDequeued, Stage::kPosePublished)) {
      f["tracking_ms"] = *tracking;
      per_stage["tracking"].push_back(*tracking);
    }
    // The C2 and X slots' share of motion_tracking + local_map.
    if (r.trace.stageMilliseconds(Stage::kLocalMapTracked)) {
      f["matching_ms"] = r.matching_ms;
      f["pose_optimisation_ms"] = r.pose_optimisation_ms;
      per_stage["matching"].push_back(r.matching_ms);
      per_stage["pose_optimisation"].push_back(r.pose_optimisation_ms);
    }
    if (const auto total = r.trace.millisecondsBetween(Stage::kReceived, Stage::kPosePublished)) {
      f["end_to_end_ms"] = *total;
      end_to_end.push_back(*total);
    }
    frames.push_back(std::move(f));
  }
  nlohmann::json summary;
  for (const auto& [stage, samples] : per_stage)
    summary[stage] = toJson(summarizeLatency(samples));
  summary["end_to_end"] = toJson(summarizeLatency(end_to_end));

  return {{"frames", frames},
          {"summary_ms", summary},
          {"counters", countersJson(run.counters)},
          {"mapping", mappingJson(run.mapping)},
          {"loop_closing", loopClosingJson(run.place_recognition, run.loop_closures)},
          {"frames_submitted", run.frames_submitted},
          {"frames_tracked", run.trajectory.size()},
          {"keyframes", run.keyframes.size()},
          {"map_points", run.map ? run.map->value.points.size() : 0},
          {"wall_seconds", run.wall_seconds}};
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
