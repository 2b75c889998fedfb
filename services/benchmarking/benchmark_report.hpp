// modslam_bench's report: the runs' figures aggregated (accuracy as the median over runs, latency pooled
// over every frame of every run), the peer baselines of the same frames with the ratio modslam / baseline,
// and published reference values (bench/reference_values.yaml) in a column of their own. With a second
// composition (--compare-config), report["comparison"] puts both compositions' figures side by side
// (benchmark_comparison.hpp). report.json holds every figure; report.md is rendered from that JSON alone
// (benchmark_markdown.hpp), so the two cannot disagree.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "services/baselines/opencv_rgbd_odometry.hpp"
#include "services/benchmarking/run_figures.hpp"

namespace modslam {

struct BaselineFigures {
  OdometryBaselineRun run;
  std::optional<TrajectoryEvaluation> accuracy;
  std::string note;  // why there is no accuracy
};

// A second composition's runs over the same dataset and frames (modslam_bench --compare-config).
struct ComparedComposition {
  std::filesystem::path config;
  std::string composition;  // Composition::name(): "orbslam2" or "rtabmap"
  std::string runs_folder;  // under the output folder
  std::vector<RunFigures> runs;
};

struct BenchmarkInputs {
  BenchmarkSettings settings;
  std::string composition;  // of settings.config (Composition::name())
  const Dataset* dataset = nullptr;
  std::vector<RunFigures> runs;
  std::optional<ComparedComposition> compared;  // report["comparison"] puts it beside runs
  std::vector<BaselineFigures> baselines;
  std::string baseline_note;                            // why there are none (e.g. a stereo dataset)
  nlohmann::json references = nlohmann::json::array();  // entries of bench/reference_values.yaml
  std::vector<std::string> plots;                       // file names in the output folder
};

// The run whose final ATE is the median of the successful runs (the first successful one without ground
// truth): the one the plots show. -1 when no run succeeded.
int medianRun(const std::vector<RunFigures>& runs);

// The entries of a reference-values YAML that name this dataset's folder; throws naming the file when it
// cannot be parsed.
nlohmann::json referenceValuesFor(const std::filesystem::path& file, const std::filesystem::path& dataset);

nlohmann::json benchmarkReport(const BenchmarkInputs& inputs);

}  // namespace modslam
