// modslam_bench: one command for trustworthy numbers. Runs the pipeline on a dataset N times (in-process, or
// as the three DDS processes), runs OpenCV's RGB-D odometry over the same frames as a peer baseline, and
// writes OUT/report.json (every figure), OUT/report.md (the tables, rendered from report.json) and PNG plots.
// With --compare-config, a second composition's runs alternate with the first's over the same frames, and the
// report puts the two side by side.
// docs/benchmarks.md explains each figure and how it is measured.
#include <fstream>
#include <iostream>
#include <unistd.h>

#include <CLI/CLI.hpp>

#include "core/logging/log.hpp"
#include "services/benchmarking/benchmark_markdown.hpp"
#include "services/benchmarking/benchmark_plots.hpp"
#include "services/benchmarking/benchmark_report.hpp"
#include "services/tools/config_calibration.hpp"

using namespace modslam;

namespace {

std::filesystem::path ownFolder() {
  return std::filesystem::read_symlink("/proc/self/exe").parent_path();
}

// The config bringup/ ships for the dataset's layout, when the folder tells it unambiguously.
std::filesystem::path defaultConfig(const std::filesystem::path& dataset) {
  const std::filesystem::path configs = std::filesystem::path(MODSLAM_SOURCE_DIR) / "bringup" / "config";
  const std::string name = std::filesystem::weakly_canonical(dataset).filename().string();
  // modslam_synth's sequences carry their calibration (the stereo ones in EuRoC's layout).
  if (std::filesystem::exists(dataset / "calibration.yaml"))
    return configs / (std::holds_alternative<StereoCalibration>(openDataset(dataset)->calibration())
                          ? "synthetic_stereo.yaml"
                          : "synthetic_rgbd.yaml");
  if (std::filesystem::exists(dataset / "mav0")) return configs / "euroc.yaml";
  if (name.find("7scenes") != std::string::npos) return configs / "7scenes.yaml";
  throw std::runtime_error("cannot tell which config suits " + dataset.string() +
                           "; pass --config bringup/config/<name>.yaml");
}

std::vector<OdometryBaselineKind> parseBaselines(const std::string& list) {
  std::vector<OdometryBaselineKind> kinds;
  if (list == "none") return kinds;
  std::stringstream items(list);
  for (std::string item; std::getline(items, item, ',');) {
    if (item == "rgbd")
      kinds.push_back(OdometryBaselineKind::kRgbd);
    else if (item == "icp")
      kinds.push_back(OdometryBaselineKind::kIcp);
    else if (item == "fast_icp")
      kinds.push_back(OdometryBaselineKind::kFastIcp);
    else
      throw std::invalid_argument("--baselines: unknown '" + item + "' (rgbd, icp, fast_icp or none)");
  }
  return kinds;
}

void runBaselines(BenchmarkInputs& inputs, const std::vector<OdometryBaselineKind>& kinds) {
  const Dataset& dataset = *inputs.dataset;
  if (std::holds_alternative<StereoCalibration>(dataset.calibration())) {
    inputs.baseline_note =
        "none for this dataset: it is stereo, and OpenCV's RGB-D odometry needs a depth image per frame.";
    return;
  }
  if (kinds.empty()) {
    inputs.baseline_note = "none (--baselines none).";
    return;
  }
  for (const OdometryBaselineKind kind : kinds) {
    std::cout << "baseline " << odometryBaselineName(kind) << " ..." << std::flush;
    BaselineFigures figures{runOdometryBaseline(dataset, kind, inputs.settings.max_frames), std::nullopt, {}};
    if (dataset.groundTruth().empty()) {
      figures.note = "the dataset has no ground truth";
    } else {
      try {
        figures.accuracy =
            evaluateTrajectory(dataset.groundTruth(), figures.run.trajectory, EvaluationOptions{});
      } catch (const std::exception& e) {
        figures.note = e.what();
      }
    }
    std::cout << " " << figures.run.frames << " frames, " << figures.run.failures << " failed";
    if (figures.accuracy) std::printf(", ATE %.2f cm", 100 * figures.accuracy->ate_m.rmse);
    std::cout << "\n";
    inputs.baselines.push_back(std::move(figures));
  }
}

RunFigures benchmarkRun(const BenchmarkSettings& settings, int index, const Dataset& dataset,
                        std::size_t frames) {
  std::cout << "run " << index + 1 << "/" << settings.runs << " of " << settings.config.filename().string()
            << " (" << benchmarkModeName(settings.mode) << ", " << pacingName(settings.pacing) << ", "
            << frames << " frames) ..." << std::flush;
  RunFigures run = analyseRun(runPipelineOnce(settings, index, frames), dataset, frames);
  if (!run.succeeded)
    std::cout << " failed: " << run.failure << "\n";
  else if (run.final_accuracy)
    std::printf(" ATE %.2f cm, %.1f fps\n", 100 * run.final_accuracy->ate_m.rmse, run.fps);
  else
    std::printf(" %.1f fps (%s)\n", run.fps, run.accuracy_note.c_str());
  return run;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Benchmark modslam on a dataset: accuracy, latency and resources over N runs, beside OpenCV's "
      "RGB-D odometry; writes report.json, report.md and PNG plots"};
  BenchmarkSettings settings;
  std::string mode = "inprocess", baselines = "rgbd,icp,fast_icp", log_level = "warn";
  std::filesystem::path references =
      std::filesystem::path(MODSLAM_SOURCE_DIR) / "bench" / "reference_values.yaml";
  std::string pacing = pacingName(Pacing::kRealtime);
  std::filesystem::path compare_config;
  app.add_option("--dataset", settings.dataset, "dataset folder (TUM / synthetic, EuRoC, KITTI)")
      ->required()
      ->check(CLI::ExistingDirectory);
  app.add_option("--config", settings.config, "camera/composition config (default: chosen from the dataset)")
      ->check(CLI::ExistingFile);
  app.add_option("--compare-config", compare_config,
                 "a second config (e.g. the other composition) run as often over the same frames, its runs "
                 "alternating with --config's; the report shows the two side by side, B / A")
      ->check(CLI::ExistingFile);
  app.add_option("--mode", mode,
                 "inprocess (modslam_run) or dds (modslam_play -> modslamd -> modslam_record)")
      ->check(CLI::IsMember({"inprocess", "dds"}))
      ->capture_default_str();
  app.add_option("--runs", settings.runs, "pipeline runs")->check(CLI::Range(1, 100))->capture_default_str();
  app.add_option("--out", settings.out, "output folder")->required();
  app.add_option(
         "--pacing", pacing,
         "realtime: at the recorded rate into the live queue, frames may be dropped (as a live camera); "
         "in process also paced (the recorded rate, none dropped) or unpaced (as fast as tracking "
         "takes them)")
      ->check(CLI::IsMember({"realtime", "paced", "unpaced"}))
      ->capture_default_str();
  app.add_option("--max-frames", settings.max_frames, "use at most this many frames (0 = all)");
  app.add_option("--baselines", baselines, "comma-separated: rgbd, icp, fast_icp; or none")
      ->capture_default_str();
  app.add_option("--references", references, "published reference values (YAML)")->capture_default_str();
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off");
  CLI11_PARSE(app, argc, argv);

  try {
    log::configure(log_level);
    settings.mode = mode == "dds" ? BenchmarkMode::dds : BenchmarkMode::inprocess;
    settings.pacing = parsePacing(pacing);
    if (settings.pacing != Pacing::kRealtime && settings.mode == BenchmarkMode::dds)
      throw std::invalid_argument("--pacing " + pacing +
                                  " applies to --mode inprocess (DDS runs are realtime: the player paces "
                                  "frames into the daemon's live queue)");
    settings.binaries = ownFolder();
    if (settings.config.empty()) settings.config = defaultConfig(settings.dataset);
    settings.config = std::filesystem::absolute(settings.config);
    settings.dataset = std::filesystem::absolute(settings.dataset);
    std::filesystem::create_directories(settings.out);
    Composition composition = Composition::load(settings.config);
    const auto dataset = openDataset(settings.dataset, calibrationFromConfig(composition, settings.config));
    const std::size_t frames =
        settings.max_frames ? std::min(settings.max_frames, dataset->size()) : dataset->size();

    BenchmarkInputs inputs;
    inputs.settings = settings;
    inputs.dataset = dataset.get();
    inputs.composition = composition.name();
    inputs.references = referenceValuesFor(references, settings.dataset);
    BenchmarkSettings compared_settings = settings;
    if (!compare_config.empty()) {
      compared_settings.config = std::filesystem::absolute(compare_config);
      compared_settings.runs_folder = "runs_" + compared_settings.config.stem().string();
      inputs.compared = ComparedComposition{compared_settings.config,
                                            Composition::load(compared_settings.config).name(),
                                            compared_settings.runs_folder,
                                            {}};
    }
    // Alternating, so that the machine's load (its speed varies between sessions and within one) falls on
    // both compositions alike.
    for (int i = 0; i < settings.runs; ++i) {
      inputs.runs.push_back(benchmarkRun(settings, i, *dataset, frames));
      if (inputs.compared)
        inputs.compared->runs.push_back(benchmarkRun(compared_settings, i, *dataset, frames));
    }
    runBaselines(inputs, parseBaselines(baselines));
    inputs.plots = writeBenchmarkPlots(inputs, settings.out);
    const nlohmann::json report = benchmarkReport(inputs);
    std::ofstream(settings.out / "report.json") << report.dump(1) << "\n";
    std::ofstream(settings.out / "report.md") << benchmarkMarkdown(report);
    std::cout << "\n"
              << benchmarkSummary(report) << "report: " << (settings.out / "report.md").string() << "\n";
    // A comparison needs a successful run of each composition.
    const bool compared_ok =
        !report.contains("comparison") || report["comparison"]["compositions"][1]["runs_succeeded"] > 0;
    return report["runs_succeeded"].get<int>() > 0 && compared_ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::cerr << "modslam_bench: " << e.what() << "\n";
    return 1;
  }
}
