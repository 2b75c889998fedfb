// modslam_run: runs a composition in-process, with its real threads and queues, over a recorded dataset and
// writes OUT/trajectory.txt (poses as published), OUT/final_trajectory.txt (the same frames through the final
// map), OUT/keyframes.txt, OUT/timings.json (and OUT/evaluation.json when the dataset has ground truth).
// Frames are paced at the recorded rate without dropping by default, so the result does not depend on how
// fast the machine tracks; --realtime, --unpaced and --sequential are the other modes (dataset_runner.hpp).
// A frame whose file cannot be read stops the run (outputs written for the frames before it, exit status 1)
// or, with --skip-unreadable, is skipped and counted.
#include <algorithm>
#include <fstream>
#include <iostream>
#include <limits>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "components/component_catalogue.hpp"
#include "core/logging/log.hpp"
#include "core/timing/stopwatch.hpp"
#include "services/datasets/odometry_file.hpp"
#include "services/evaluation/trajectory_evaluation.hpp"
#include "services/offline/dataset_runner.hpp"
#include "services/reporting/latency_statistics.hpp"
#include "services/tools/config_calibration.hpp"

using namespace modslam;

namespace {

// A paced run this much longer than its recording (as a fraction of it) is worth a warning.
constexpr double kNoticeableDelay = 0.05;

void printMode(const DatasetRunResult& run) {
  const std::uint64_t dropped = run.counters.input.dropped;
  if (run.mode == "paced")
    std::printf("mode: paced (frames at the recorded rate, the reader waiting for tracking: none dropped)");
  else if (run.mode == "realtime")
    std::printf("mode: realtime (frames at the recorded rate into the live input queue: %llu dropped)",
                static_cast<unsigned long long>(dropped));
  else if (run.mode == "unpaced")
    std::printf("mode: unpaced (frames as fast as tracking takes them)");
  else
    std::printf("mode: %s (tracking, mapping and loop closing on one thread: deterministic)",
                run.mode.c_str());
  if (run.lateness_ms.count > 0)
    std::printf("; reader late p99 %.1f ms, max %.1f ms, %zu frames late by > %lld ms", run.lateness_ms.p99,
                run.lateness_ms.max, run.late_frames, static_cast<long long>(kLateFrameThreshold.count()));
  std::printf("\n");
  // Paced, waiting costs only time; but a live camera on this machine would have lost frames (--realtime).
  if (run.mode == "paced" && run.behind_seconds > kNoticeableDelay * run.recorded_seconds)
    std::printf(
        "warning: this machine could not keep up with the recorded rate: the reader waited on %zu frames "
        "(every frame was still tracked, and mapping had at least the recorded time per frame), ending "
        "%.2f s behind %.2f s of recording; a live camera would have lost frames here (see --realtime)\n",
        run.late_frames, run.behind_seconds, run.recorded_seconds);
}

void printSummary(const DatasetRunResult& run, const nlohmann::json& timings) {
  printMode(run);
  std::map<std::string, int> states;
  for (const auto& r : run.results)
    ++states[trackingStateName(r.state)];
  std::cout << "frames: " << run.frames_submitted << " submitted, " << run.results.size() << " processed, "
            << run.trajectory.size() << " with a pose";
  for (const auto& [state, count] : states)
    std::cout << ", " << state << " " << count;
  if (!run.skipped.empty()) std::cout << ", " << run.skipped.size() << " unreadable skipped";
  std::vector<int> features, with_depth;
  for (const auto& r : run.results)
    if (!r.input_rejected) features.push_back(r.features), with_depth.push_back(r.depth_features);
  const auto median = [](std::vector<int> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  if (!features.empty())
    std::cout << "\nfeatures per frame: median " << median(features)
              << ", with a depth (RGB-D) or stereo match " << median(with_depth);
  std::cout << "\nkeyframes: " << run.keyframes.size() << ", map points: " << run.map->value.points.size()
            << ", wall time " << run.wall_seconds << " s ("
            << (run.wall_seconds > 0 ? double(run.results.size()) / run.wall_seconds : 0.0) << " fps)\n";
  std::cout << "timing (ms)           p50      p90      p99      max\n";
  for (const char* stage : {"features", "matching", "pose_optimisation", "motion_tracking", "local_map",
                            "keyframe_decision", "tracking", "end_to_end"}) {
    if (!timings["summary_ms"].contains(stage)) continue;
    const auto& s = timings["summary_ms"][stage];
    std::printf("  %-18s %8.2f %8.2f %8.2f %8.2f\n", stage, s["p50_ms"].get<double>(),
                s["p90_ms"].get<double>(), s["p99_ms"].get<double>(), s["max_ms"].get<double>());
  }
  if (timings.contains("memory")) {
    const auto& memory = timings["memory"];
    std::printf(
        "memory: %zu iterations, %.1f ms p50 (p99 %.1f, max %.1f); working memory at most %zu, long-term "
        "memory %zu; %zu transferred, %zu retrieved, %zu merged by rehearsal; %zu loops (%zu with a "
        "retrieved location)\n",
        memory["per_iteration"].size(), memory["iteration_ms"]["p50_ms"].get<double>(),
        memory["iteration_ms"]["p99_ms"].get<double>(), memory["iteration_ms"]["max_ms"].get<double>(),
        memory["working_memory_max"].get<std::size_t>(), memory["long_term_memory"].get<std::size_t>(),
        memory["transferred"].get<std::size_t>(), memory["retrieved"].get<std::size_t>(),
        memory["merged"].get<std::size_t>(), memory["loops_closed"].get<std::size_t>(),
        memory["loops_closed_with_retrieved"].get<std::size_t>());
  }
  const auto& mapping = timings["mapping"];
  if (mapping["counts"]["keyframes"].get<std::size_t>() == 0) return;
  const auto& per_keyframe = mapping["keyframe_ms"];
  const auto& counts = mapping["counts"];
  std::printf(
      "mapping: %zu keyframes, %.1f ms mean (p50 %.1f, p99 %.1f; CPU %.1f ms mean); local BA %d times "
      "(%d interrupted), median %.1f ms\n",
      counts["keyframes"].get<std::size_t>(), per_keyframe["mean_ms"].get<double>(),
      per_keyframe["p50_ms"].get<double>(), per_keyframe["p99_ms"].get<double>(),
      mapping["keyframe_cpu_ms"]["mean_ms"].get<double>(), counts.value("bundle_adjustments", 0),
      counts.value("bundle_adjustments_interrupted", 0),
      mapping["bundle_adjustment_ms"]["p50_ms"].get<double>());
  std::printf(
      "  landmarks: %d triangulated, %d fused, %d observations added, %d culled; %d keyframes culled\n",
      counts.value("landmarks_triangulated", 0), counts.value("landmarks_fused", 0),
      counts.value("observations_added", 0), counts.value("landmarks_culled", 0),
      counts.value("keyframes_culled", 0));
  const auto& loop_closing = timings["loop_closing"];
  if (loop_closing["keyframes_looked_up"].get<std::size_t>() == 0) return;
  std::printf(
      "loop closing: %zu keyframes looked up, place recognition p50 %.2f ms (p99 %.2f; CPU p50 %.2f, p99 "
      "%.2f); "
      "%zu loops\n",
      loop_closing["keyframes_looked_up"].get<std::size_t>(),
      loop_closing["place_recognition_ms"]["p50_ms"].get<double>(),
      loop_closing["place_recognition_ms"]["p99_ms"].get<double>(),
      loop_closing["place_recognition_cpu_ms"]["p50_ms"].get<double>(),
      loop_closing["place_recognition_cpu_ms"]["p99_ms"].get<double>(), loop_closing["loops"].size());
  for (const auto& loop : loop_closing["loops"])
    std::printf(
        "  loop at %.2f s: keyframe %llu <-> %llu, %d inliers, moved %.3f m / %.2f deg, %.1f ms "
        "(verification %.1f, fusion %.1f, essential graph of %zu keyframes %.1f)\n",
        loop["stamp"].get<double>(), loop["keyframe"].get<unsigned long long>(),
        loop["loop_keyframe"].get<unsigned long long>(), loop["inliers"].get<int>(),
        loop["correction_m"].get<double>(), loop["correction_deg"].get<double>(),
        loop["total_ms"].get<double>(), loop["verification_ms"].get<double>(),
        loop["fusion_ms"].get<double>(), loop["map_keyframes"].get<std::size_t>(),
        loop["essential_graph_ms"].get<double>());
}

// Where the first pose came (a run starting in a loaded map relocalises first) and what became of the map.
void printMapOutcome(const DatasetRunResult& run, const std::string& save_map_file,
                     const std::shared_ptr<const SavedMap>& options_map) {
  for (std::size_t i = 0; i < run.results.size(); ++i)
    if (run.results[i].pose_valid) {
      std::printf("first pose: frame %zu of the run (%s)\n", i, trackingStateName(run.results[i].state));
      break;
    }
  if (run.map && !run.map->value.keyframes.empty()) {
    std::vector<C6SampleSample> loops;
    std::size_t merges = 0;
    for (const LoopClosureReport& loop : run.loop_closures) {
      loops.push_back({loop.current, loop.loop, C6SampleSample::Kind::kLoopConstraint, 0, {}, {}});
      merges += loop.merged_maps;
    }
    if (options_map)
      loops.insert(loops.end(), options_map->loop_edges.begin(), options_map->loop_edges.end());
    std::printf("maps: %zu at the end (%zu merged by a loop between two)\n", mapCount(run.map->value, loops),
                merges);
  }
  if (run.map_saved)
    std::printf("map: saved %s (%.2f MiB) in %.1f ms\n", save_map_file.c_str(),
                double(run.map_saved->bytes) / (1 << 20), run.map_saved->write_ms);
  else if (!run.map_save_error.empty())
    std::fprintf(stderr, "modslam_run: map not saved: %s\n", run.map_save_error.c_str());
}

// The frames a run stopped at or skipped, on stderr: each names its file.
void reportUnreadable(const DatasetRunResult& run) {
  for (const UnreadableFrame& frame : run.skipped)
    std::fprintf(stderr, "modslam_run: skipped frame %zu (stamp %.6f): %s\n", frame.index, frame.stamp,
                 frame.error.c_str());
  if (!run.skipped.empty())
    std::printf("warning: %zu unreadable frames skipped (--skip-unreadable); see timings.json \"skipped\"\n",
                run.skipped.size());
  if (run.stopped_at)
    std::fprintf(stderr,
                 "modslam_run: stopped at frame %zu (stamp %.6f): %s\n"
                 "modslam_run: the outputs cover the %zu frames submitted before it (--skip-unreadable skips "
                 "such a frame instead)\n",
                 run.stopped_at->index, run.stopped_at->stamp, run.stopped_at->error.c_str(),
                 run.frames_submitted);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Run a modslam composition over a recorded dataset (TUM RGB-D, EuRoC, KITTI, synthetic)"};
  app.footer(
      "By default frames are paced at the dataset's recorded rate, as a live camera delivers them, but none "
      "is dropped: the reader waits when tracking falls behind, so every frame is tracked and mapping and "
      "loop closing get a live camera's time per frame on any machine.");
  std::string config, dataset_dir, out_dir, calibration_override, long_term_memory, odometry_file, map_file,
      save_map_file, log_level = "info";
  bool realtime = false, unpaced = false, sequential = false, insertion_only_mapping = false,
       no_loop_closing = false, skip_unreadable = false, localization = false;
  std::size_t max_frames = 0, first_frame = 0;
  bool list_components = false;
  app.add_option("--config", config, "camera/composition config (bringup/config/*.yaml)");
  app.add_option("--dataset", dataset_dir, "dataset folder");
  app.add_option("--out", out_dir, "output folder");
  app.add_flag("--list-components", list_components, "print every registered component and exit");
  app.add_option("--calibration", calibration_override, "calibration YAML overriding config and dataset");
  app.add_option("--long-term-memory", long_term_memory,
                 "RTAB-Map-style composition: its SQLite long-term memory, unless the composition names one "
                 "(default OUT/long_term_memory.db)");
  app.add_option("--odometry", odometry_file,
                 "RTAB-Map-style composition with the external_odometry estimator: the recorded odometry "
                 "(stamp tx ty tz qx qy qz qw [36 covariance values] per line; default the dataset's "
                 "odometry.txt when it has one)");
  app.add_option("--map", map_file,
                 "a map file to start from (saved by --save-map or modslamd): the run relocalises in it from "
                 "the first frame and continues it");
  app.add_option("--save-map", save_map_file,
                 "save the map to this map file when the run ends (may be the --map file: it is replaced "
                 "whole, atomically)");
  app.add_flag("--localization", localization,
               "with --map: localisation only; the map is not changed (the file stays byte-identical)");
  auto* realtime_flag = app.add_flag(
      "--realtime", realtime,
      "frames at the recorded rate into the live input queue (drop_oldest), as a live camera: frames "
      "tracking cannot keep up with are dropped and counted");
  auto* unpaced_flag = app.add_flag(
      "--unpaced", unpaced,
      "frames as fast as tracking takes them: the quickest run, but mapping and loop closing may see fewer "
      "keyframes than a live camera gives them, so the result depends on the machine's speed");
  auto* sequential_flag = app.add_flag("--sequential", sequential,
                                       "run all groups on one thread, frame by frame (deterministic)");
  realtime_flag->excludes(unpaced_flag)->excludes(sequential_flag);
  unpaced_flag->excludes(sequential_flag);
  app.add_flag("--skip-unreadable", skip_unreadable,
               "skip (and count) a frame whose file cannot be read, instead of stopping the run there");
  app.add_flag("--insertion-only-mapping", insertion_only_mapping,
               "mapping only inserts keyframes (no triangulation, fusion, local BA, culling); with "
               "--no-loop-closing, the tracking-only baseline");
  app.add_flag("--no-loop-closing", no_loop_closing,
               "run the composition's tracking and mapping without its loop-closing group");
  app.add_option("--first-frame", first_frame, "skip frames before this index");
  app.add_option("--max-frames", max_frames, "process at most this many frames (0 = all)");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off");
  CLI11_PARSE(app, argc, argv);
  if (list_components) {
    for (const auto& [name, summary] : builtinComponents().catalogue())
      std::printf("%-28s %s\n", name.c_str(), summary.c_str());
    return 0;
  }
  if (config.empty() || dataset_dir.empty() || out_dir.empty()) {
    std::cerr << "modslam_run: --config, --dataset and --out are required (see --help)\n";
    return 2;
  }

  try {
    log::configure(log_level);
    Composition composition = Composition::load(config);
    std::filesystem::path calibration_path = calibrationFromConfig(composition, config);
    if (!calibration_override.empty()) calibration_path = calibration_override;
    const auto dataset = openDataset(dataset_dir, calibration_path);
    const CameraCalibration calibration = dataset->calibration();

    DatasetRunOptions options;
    options.pacing = realtime ? Pacing::kRealtime : unpaced ? Pacing::kUnpaced : Pacing::kPaced;
    options.sequential = sequential;
    options.insertion_only_mapping = insertion_only_mapping;
    options.without_loop_closing = no_loop_closing;
    options.first_frame = first_frame;
    options.max_frames = max_frames;
    options.unreadable = skip_unreadable ? UnreadableFramePolicy::kSkip : UnreadableFramePolicy::kStop;
    std::filesystem::create_directories(out_dir);
    options.long_term_memory_file = long_term_memory.empty()
                                        ? (std::filesystem::path(out_dir) / "long_term_memory.db").string()
                                        : long_term_memory;
    if (!odometry_file.empty() && composition.name() != "rtabmap") {
      std::cerr << "modslam_run: --odometry: the " << composition.name()
                << " composition reads no external odometry (the rtabmap composition's external_odometry "
                   "estimator does)\n";
      return 2;
    }
    const std::filesystem::path dataset_odometry = std::filesystem::path(dataset_dir) / "odometry.txt";
    if (odometry_file.empty() && composition.name() == "rtabmap" &&
        std::filesystem::is_regular_file(dataset_odometry))
      odometry_file = dataset_odometry.string();
    if (!odometry_file.empty()) {
      auto stream = std::make_shared<OdometryStream>(std::numeric_limits<std::size_t>::max());
      stream->add(readOdometryFile(odometry_file));
      stream->close();
      options.external_odometry = std::move(stream);
    }
    if (localization && map_file.empty()) {
      std::cerr << "modslam_run: --localization needs --map: there is no map to localise in\n";
      return 2;
    }
    if (!map_file.empty()) {
      Stopwatch load;
      options.map = std::make_shared<const SavedMap>(loadMap(map_file));
      std::printf("map: loaded %s (%zu keyframes, %zu landmarks, %zu loop edges) in %.1f ms%s\n",
                  map_file.c_str(), options.map->map.keyframes.size(), options.map->map.points.size(),
                  options.map->loop_edges.size(), load.lapMs(), localization ? "; localisation only" : "");
    }
    options.localization = localization;
    options.save_map_file = save_map_file;
    if (unpaced)
      std::printf(
          "warning: --unpaced feeds frames as fast as tracking takes them: mapping and loop closing may see "
          "fewer keyframes than a live camera would give them, and the result depends on this machine's "
          "speed (the default, paced, does not)\n");
    const DatasetRunResult run =
        runOnDataset(*dataset, composition, builtinComponents(), calibration, options);
    writeRunOutputs(run, out_dir);
    reportUnreadable(run);
    printSummary(run, timingsJson(run));
    printMapOutcome(run, save_map_file, options.map);

    if (!dataset->groundTruth().empty() && run.trajectory.size() >= kMinimumMatchedPoses) {
      // Online: each pose as it was published. Final: re-expressed through the final map (after local BA
      // and loop corrections), the trajectory ORB-SLAM2 saves; the accuracy headline.
      const auto online = evaluateTrajectory(dataset->groundTruth(), run.trajectory, EvaluationOptions{});
      const auto evaluation =
          evaluateTrajectory(dataset->groundTruth(), run.final_trajectory, EvaluationOptions{});
      nlohmann::json figures = toJson(evaluation);
      figures["online"] = toJson(online);
      // The mode shapes the figures (how many keyframes mapping saw), so they carry it.
      figures["mode"] = run.mode;
      std::ofstream(std::filesystem::path(out_dir) / "evaluation.json") << figures.dump(1) << "\n";
      std::printf(
          "accuracy: ATE RMSE %.2f cm (median %.2f, max %.2f) over %zu matched poses; "
          "RPE(1 s) %.2f cm, %.3f deg\n",
          100 * evaluation.ate_m.rmse, 100 * evaluation.ate_m.median, 100 * evaluation.ate_m.max,
          evaluation.matched_poses, 100 * evaluation.rpe_translation_m.rmse,
          evaluation.rpe_rotation_deg.rmse);
      std::printf("  as published online: ATE RMSE %.2f cm; RPE(1 s) %.2f cm, %.3f deg\n",
                  100 * online.ate_m.rmse, 100 * online.rpe_translation_m.rmse, online.rpe_rotation_deg.rmse);
    } else if (dataset->groundTruth().empty()) {
      std::cout << "accuracy: the dataset has no ground truth\n";
    } else {
      std::cout << "accuracy: too few poses to evaluate (" << run.trajectory.size() << ")\n";
    }
    std::cout << "outputs in " << out_dir << "\n";
    if (run.stopped_at || !run.map_save_error.empty()) return 1;
  } catch (const std::exception& e) {
    std::cerr << "modslam_run: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
