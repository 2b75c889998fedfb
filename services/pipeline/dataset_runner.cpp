#include "services/pipeline/dataset_runner.hpp"

#include <fstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "core/logging/log.hpp"
#include "services/reporting/latency_statistics.hpp"

namespace modslam {

namespace {
using namespace std::chrono_literals;

constexpr Stage kReportedStages[] = {Stage::kDequeued,        Stage::kFeaturesDone,    Stage::kMotionTracked,
                                     Stage::kLocalMapTracked, Stage::kKeyframeDecided, Stage::kPosePublished};
}  // namespace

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

  nlohmann::json mapping_frames = nlohmann::json::array();
  std::vector<double> mapping_total, mapping_cpu, bundle_adjustment;
  nlohmann::json mapping_counts = {{"keyframes", run.mapping.size()}};
  const auto count = [&](const char* key, int value) {
    mapping_counts[key] = mapping_counts.value(key, 0) + value;
  };
  for (const KeyframeMappingReport& m : run.mapping) {
    mapping_frames.push_back({{"keyframe", m.keyframe.value},
                              {"total_ms", m.total_ms},
                              {"cpu_ms", m.cpu_ms},
                              {"insertion_ms", m.insertion_ms},
                              {"landmark_culling_ms", m.landmark_culling_ms},
                              {"triangulation_ms", m.triangulation_ms},
                              {"fusion_ms", m.fusion_ms},
                              {"bundle_adjustment_ms", m.bundle_adjustment_ms},
                              {"keyframe_culling_ms", m.keyframe_culling_ms},
                              {"bundle_adjusted", m.bundle_adjusted},
                              {"bundle_adjustment_interrupted", m.bundle_adjustment_interrupted},
                              {"bundle_adjustment_keyframes", m.bundle_adjustment_keyframes},
                              {"bundle_adjustment_landmarks", m.bundle_adjustment_landmarks},
                              {"bundle_adjustment_fixed_keyframes", m.bundle_adjustment_fixed_keyframes},
                              {"bundle_adjustment_observations", m.bundle_adjustment_observations}});
    mapping_total.push_back(m.total_ms);
    mapping_cpu.push_back(m.cpu_ms);
    if (m.bundle_adjusted) bundle_adjustment.push_back(m.bundle_adjustment_ms);
    count("bundle_adjustments", m.bundle_adjusted);
    count("bundle_adjustments_interrupted", m.bundle_adjustment_interrupted);
    count("landmarks_culled", m.landmarks_culled);
    count("landmarks_triangulated", m.landmarks_triangulated);
    count("observations_added", m.observations_added);
    count("landmarks_fused", m.landmarks_fused);
    count("keyframes_culled", m.keyframes_culled);
    count("observations_rejected", m.rejected_observations);
  }
  nlohmann::json mapping = {{"per_keyframe", mapping_frames},
                            {"counts", mapping_counts},
                            {"keyframe_ms", toJson(summarizeLatency(mapping_total))},
                            {"keyframe_cpu_ms", toJson(summarizeLatency(mapping_cpu))},
                            {"bundle_adjustment_ms", toJson(summarizeLatency(bundle_adjustment))}};
  std::vector<double> place_recognition, place_recognition_cpu;
  nlohmann::json looked_up = nlohmann::json::array();
  for (const auto& p : run.place_recognition) {
    place_recognition.push_back(p.total_ms);
    place_recognition_cpu.push_back(p.cpu_ms);
    looked_up.push_back({{"keyframe", p.keyframe.value},
                         {"words_ms", p.words_ms},
                         {"detection_ms", p.detection_ms},
                         {"total_ms", p.total_ms},
                         {"cpu_ms", p.cpu_ms},
                         {"hypotheses", p.hypotheses}});
  }
  nlohmann::json closures = nlohmann::json::array();
  for (const auto& l : run.loop_closures)
    closures.push_back({{"keyframe", l.current.value},
                        {"loop_keyframe", l.loop.value},
                        {"stamp", l.stamp},
                        {"inliers", l.inliers},
                        {"verification_ms", l.verification_ms},
                        {"fusion_ms", l.fusion_ms},
                        {"essential_graph_ms", l.optimisation_ms},
                        {"total_ms", l.total_ms},
                        {"map_keyframes", l.keyframes},
                        {"landmarks_fused", l.landmarks_fused},
                        {"observations_added", l.observations_added},
                        {"loop_edges", l.loop_edges},
                        {"correction_m", l.correction_m},
                        {"correction_deg", l.correction_deg},
                        {"global_adjustment_ms", l.global_adjustment_ms},
                        {"global_adjustment_keyframes", l.global_adjustment_keyframes},
                        {"global_adjustment_landmarks", l.global_adjustment_landmarks},
                        {"global_adjustment_interrupted", l.global_adjustment_interrupted}});
  nlohmann::json loop_closing = {
      {"keyframes_looked_up", run.place_recognition.size()},
      {"per_keyframe", looked_up},
      {"place_recognition_ms", toJson(summarizeLatency(place_recognition))},
      {"place_recognition_cpu_ms", toJson(summarizeLatency(place_recognition_cpu))},
      {"loops", closures}};
  return {{"frames", frames},
          {"summary_ms", summary},
          {"mapping", mapping},
          {"loop_closing", loop_closing},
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
