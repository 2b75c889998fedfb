// modslam_bench's aggregation and rendering (issue 7): median over runs, pooled latency, baseline ratios,
// reference values, and report.md showing exactly the figures of report.json.
#include "services/benchmarking/benchmark_report.hpp"

#include <fstream>

#include <gtest/gtest.h>

#include "services/benchmarking/benchmark_markdown.hpp"
#include "tests/support/benchmark_comparison_rows.hpp"

namespace modslam {
namespace {

// A one-frame dataset is enough: the report reads only its description and ground truth.
class DescribedDataset : public Dataset {
 public:
  explicit DescribedDataset(Trajectory ground_truth) : ground_truth_(std::move(ground_truth)) {}
  std::string kind() const override { return "tum"; }
  const std::filesystem::path& root() const override { return root_; }
  const CameraCalibration& calibration() const override { return calibration_; }
  std::size_t size() const override { return ground_truth_.size(); }
  double stamp(std::size_t i) const override { return ground_truth_[i].stamp; }
  SensorFrame load(std::size_t) const override { throw DatasetError("not needed"); }
  const Trajectory& groundTruth() const override { return ground_truth_; }

 private:
  std::filesystem::path root_ = "/tmp/described";
  CameraCalibration calibration_ = RgbdCamera{};
  Trajectory ground_truth_;
};

Trajectory straightLine(int poses) {
  Trajectory t;
  for (int i = 0; i < poses; ++i)
    t.push_back({0.1 * i, SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.05 * i, 0, 0))});
  return t;
}

// The line with every pose moved sideways by +-error_m in turn: an ATE that alignment cannot remove.
Trajectory zigzag(const Trajectory& line, double error_m) {
  Trajectory t = line;
  for (std::size_t i = 0; i < t.size(); ++i)
    t[i].T_world_camera =
        SE3(Eigen::Quaterniond::Identity(),
            t[i].T_world_camera.translation() + Eigen::Vector3d(0, i % 2 ? error_m : -error_m, 0));
  return t;
}

RunFigures run(int index, const Trajectory& ground_truth, double error_m, std::vector<double> tracking_ms) {
  RunFigures r;
  r.index = index;
  r.succeeded = true;
  r.final_accuracy = evaluateTrajectory(ground_truth, zigzag(ground_truth, error_m), EvaluationOptions{});
  // Online poses are worse than the final ones, as before a loop correction.
  r.online_accuracy =
      evaluateTrajectory(ground_truth, zigzag(ground_truth, 2 * error_m), EvaluationOptions{});
  r.stage_ms["tracking"] = std::move(tracking_ms);
  r.frames_expected = ground_truth.size();
  r.frames_processed = ground_truth.size() - index;  // run i drops i frames
  r.fps = 30;
  r.timings = {
      {"mapping", {{"per_keyframe", nlohmann::json::array()}, {"counts", {{"keyframes", 0}}}}},
      {"counters", {{"cpu_s", {{"tracking", 0.4}, {"mapping", 0.3}, {"loop_closing", 0.1}, {"total", 0.8}}}}},
      {"loop_closing", {{"per_keyframe", nlohmann::json::array()}, {"loops", nlohmann::json::array()}}}};
  ProcessUsage usage;
  usage.exit_code = 0;
  usage.wall_seconds = 10;
  usage.user_cpu_seconds = 4 + index;
  usage.peak_rss_mib = 100 + 10 * index;
  r.processes.push_back({"modslam_run", usage});
  return r;
}

class BenchmarkReportTest : public ::testing::Test {
 protected:
  BenchmarkReportTest() : dataset(straightLine(40)) {
    inputs.settings.dataset = "/tmp/described";
    inputs.settings.config = "config.yaml";
    inputs.settings.runs = 3;
    inputs.dataset = &dataset;
    // ATE 1, 3 and 2 cm: the median run is the third.
    inputs.runs.push_back(run(0, dataset.groundTruth(), 0.01, {10, 11}));
    inputs.runs.push_back(run(1, dataset.groundTruth(), 0.03, {12}));
    inputs.runs.push_back(run(2, dataset.groundTruth(), 0.02, {13, 14, 15}));
    BaselineFigures baseline;
    baseline.run.kind = OdometryBaselineKind::kRgbd;
    baseline.run.frame_ms = {40, 40, 40};
    baseline.run.frames = 40;
    baseline.run.cpu_seconds = 2;  // 50 ms of CPU per frame
    baseline.accuracy = evaluateTrajectory(dataset.groundTruth(), zigzag(dataset.groundTruth(), 0.08), {});
    inputs.baselines.push_back(baseline);
  }
  DescribedDataset dataset;
  BenchmarkInputs inputs;
};

TEST_F(BenchmarkReportTest, AccuracyIsTheMedianOverRunsAndTheRatioComparesOnlineWithTheBaseline) {
  EXPECT_EQ(medianRun(inputs.runs), 2);
  const nlohmann::json report = benchmarkReport(inputs);
  const double median = inputs.runs[2].final_accuracy->ate_m.rmse;
  EXPECT_NEAR(median, 0.02, 0.002);
  EXPECT_DOUBLE_EQ(report["aggregate"]["accuracy"]["final"]["ate_rmse_m"].get<double>(), median);
  EXPECT_EQ(report["aggregate"]["accuracy"]["final"]["ate_rmse_m_per_run"].size(), 3u);
  const double online_median = inputs.runs[2].online_accuracy->ate_m.rmse;
  EXPECT_NEAR(online_median, 0.04, 0.004);
  // A frame-to-frame odometry is compared with what modslam published frame by frame; the final
  // trajectory's ratio is kept beside it under its own name.
  const double baseline = inputs.baselines[0].accuracy->ate_m.rmse;
  EXPECT_DOUBLE_EQ(report["baselines"][0]["ratio"]["ate_rmse"].get<double>(), online_median / baseline);
  EXPECT_DOUBLE_EQ(report["baselines"][0]["ratio"]["final_ate_rmse"].get<double>(), median / baseline);
  EXPECT_EQ(report["baselines"][0]["name"], "opencv_rgbd_odometry");
}

TEST_F(BenchmarkReportTest, CpuPerFrameIsEveryGroupsCpuAgainstTheBaselinesCpu) {
  const nlohmann::json report = benchmarkReport(inputs);
  // 0.8 s of thread CPU over 40, 39 and 38 processed frames: the median run processed 39.
  const double per_frame = 800.0 / 39;
  EXPECT_DOUBLE_EQ(report["aggregate"]["compute"]["cpu_ms_per_frame"].get<double>(), per_frame);
  EXPECT_DOUBLE_EQ(report["aggregate"]["compute"]["tracking_cpu_ms_per_frame"].get<double>(), 400.0 / 39);
  EXPECT_DOUBLE_EQ(report["baselines"][0]["cpu_ms_per_frame"].get<double>(), 50);
  EXPECT_DOUBLE_EQ(report["baselines"][0]["ratio"]["cpu_per_frame"].get<double>(), per_frame / 50);
  const std::string md = benchmarkMarkdown(report);
  EXPECT_NE(md.find("| CPU per frame (ms; modslam: all threads' compute) |"), std::string::npos) << md;
}

TEST_F(BenchmarkReportTest, LatencyIsPooledOverEveryFrameOfEveryRun) {
  const nlohmann::json report = benchmarkReport(inputs);
  const auto& tracking = report["aggregate"]["latency_ms"]["tracking"];
  EXPECT_EQ(tracking["count"].get<int>(), 6);
  EXPECT_DOUBLE_EQ(tracking["max_ms"].get<double>(), 15);
  EXPECT_DOUBLE_EQ(tracking["p50_ms"].get<double>(), 12.5);
  // Tracking p50 12.5 ms against the baseline's 40 ms per frame.
  EXPECT_DOUBLE_EQ(report["baselines"][0]["ratio"]["time_per_frame_p50"].get<double>(), 12.5 / 40);
  EXPECT_DOUBLE_EQ(report["aggregate"]["frames"]["dropped_median"].get<double>(), 1);
  EXPECT_DOUBLE_EQ(report["aggregate"]["frames"]["dropped_max"].get<double>(), 2);
  const auto& process = report["aggregate"]["resources"][0];
  EXPECT_EQ(process["name"], "modslam_run");
  EXPECT_DOUBLE_EQ(process["cpu_s_median"].get<double>(), 5);
  EXPECT_DOUBLE_EQ(process["peak_rss_mib_max"].get<double>(), 120);
}

TEST_F(BenchmarkReportTest, MarkdownShowsTheReportsOwnFigures) {
  const nlohmann::json report = benchmarkReport(inputs);
  const std::string md = benchmarkMarkdown(report);
  char expected[128];
  std::snprintf(expected, sizeof expected, "| ATE RMSE (cm) | **%.2f** | %.2f |",
                100 * report["aggregate"]["accuracy"]["online"]["ate_rmse_m"].get<double>(),
                100 * report["aggregate"]["accuracy"]["final"]["ate_rmse_m"].get<double>());
  EXPECT_NE(md.find(expected), std::string::npos) << md;
  std::snprintf(expected, sizeof expected, "| ×%.2g |",
                report["baselines"][0]["ratio"]["ate_rmse"].get<double>());
  EXPECT_NE(md.find(expected), std::string::npos);
  EXPECT_NE(md.find("opencv_rgbd_odometry | ratio |"), std::string::npos);
  EXPECT_NE(md.find("| tracking | tracking thread"), std::string::npos);
  EXPECT_EQ(md.find("published:"), std::string::npos);  // no reference values were given
  const std::string summary = benchmarkSummary(report);
  EXPECT_NE(summary.find("ATE RMSE, online (cm)"), std::string::npos) << summary;
  EXPECT_NE(summary.find("ATE RMSE, final (cm)"), std::string::npos);
  EXPECT_NE(summary.find("CPU per frame (ms, all threads)"), std::string::npos);
}

TEST_F(BenchmarkReportTest, ReferenceValuesAreMatchedByFolderNameAndShownInTheirOwnColumn) {
  const auto file = std::filesystem::temp_directory_path() / "modslam_reference_values_test.yaml";
  std::ofstream(file) << "references:\n"
                         "  - {dataset: described, system: Other SLAM, source: a paper, ate_rmse_cm: 4.2}\n"
                         "  - {dataset: elsewhere, system: Unrelated, source: b, ate_rmse_cm: 9}\n";
  inputs.references = referenceValuesFor(file, "/tmp/described");
  ASSERT_EQ(inputs.references.size(), 1u);
  const std::string md = benchmarkMarkdown(benchmarkReport(inputs));
  EXPECT_NE(md.find("published: Other SLAM"), std::string::npos);
  EXPECT_NE(md.find("| 4.2 |"), std::string::npos);
  EXPECT_NE(md.find("*published: Other SLAM*: a paper"), std::string::npos);
  EXPECT_EQ(md.find("Unrelated"), std::string::npos);

  std::ofstream(file) << "references: 3\n";
  EXPECT_THROW(referenceValuesFor(file, "/tmp/described"), std::runtime_error);
  std::ofstream(file) << "references:\n  - {dataset: described, system: No source given}\n";
  EXPECT_THROW(referenceValuesFor(file, "/tmp/described"), std::runtime_error);
  std::filesystem::remove(file);
}

TEST_F(BenchmarkReportTest, AFailedRunIsReportedAndLeftOutOfTheFigures) {
  RunFigures failed;
  failed.index = 3;
  failed.failure = "modslam_run exited with status 1";
  inputs.runs.push_back(failed);
  const nlohmann::json report = benchmarkReport(inputs);
  EXPECT_EQ(report["runs_succeeded"].get<int>(), 3);
  EXPECT_EQ(report["aggregate"]["latency_ms"]["tracking"]["count"].get<int>(), 6);
  EXPECT_NE(benchmarkMarkdown(report).find("failed: modslam_run exited with status 1"), std::string::npos);
}

// An ORB-SLAM2-style run's per-keyframe local mapping report (timings.json mapping.per_keyframe).
nlohmann::json mappedKeyframe(double stamp, double total_ms) {
  return {{"stamp", stamp},           {"total_ms", total_ms}, {"cpu_ms", total_ms / 2},
          {"bundle_adjusted", false}, {"map_keyframes", 3},   {"map_landmarks", 300}};
}

// An RTAB-Map-style run: odometry tracking and a memory section of two iterations.
RunFigures rtabmapRun(int index, const Trajectory& ground_truth, double error_m,
                      std::vector<double> tracking_ms) {
  RunFigures r = run(index, ground_truth, error_m, std::move(tracking_ms));
  nlohmann::json iterations = nlohmann::json::array();
  for (const double ms : {40.0 + index, 60.0 + index})
    iterations.push_back({{"total_ms", ms}, {"cpu_ms", ms - 10}, {"words_ms", 5.0}, {"detection_ms", 2.0}});
  r.timings["memory"] = {{"per_iteration", iterations},
                         {"working_memory_max", 12 + index},
                         {"long_term_memory", 3},
                         {"transferred", 5},
                         {"retrieved", 2},
                         {"merged", 1},
                         {"loops_closed", 1}};
  r.processes[0].usage.peak_rss_mib = 200 + 10 * index;
  return r;
}

class CompositionComparisonTest : public BenchmarkReportTest {
 protected:
  CompositionComparisonTest() {
    inputs.composition = "orbslam2";
    for (auto& r : inputs.runs)
      r.timings["mapping"]["per_keyframe"] = {mappedKeyframe(0.5, 20), mappedKeyframe(1.0, 30)};
    ComparedComposition b{"rtabmap.yaml", "rtabmap", "runs_rtabmap", {}};
    // ATE 2, 4 and 6 cm: B's median run is the second, at twice A's median ATE.
    b.runs.push_back(rtabmapRun(0, dataset.groundTruth(), 0.02, {20, 22}));
    b.runs.push_back(rtabmapRun(1, dataset.groundTruth(), 0.04, {24}));
    b.runs.push_back(rtabmapRun(2, dataset.groundTruth(), 0.06, {26, 28, 30}));
    inputs.compared = std::move(b);
  }
};

TEST_F(CompositionComparisonTest, EachCompositionsFiguresAreBesideTheOthersWithTheRatioBOverA) {
  const nlohmann::json report = benchmarkReport(inputs);
  ASSERT_TRUE(report.contains("comparison"));
  EXPECT_EQ(report["settings"]["compare_config"], "rtabmap.yaml");
  const auto& compositions = report["comparison"]["compositions"];
  ASSERT_EQ(compositions.size(), 2u);
  EXPECT_EQ(compositions[0]["composition"], "orbslam2");
  EXPECT_EQ(compositions[0]["runs_folder"], "runs");
  EXPECT_EQ(compositions[1]["composition"], "rtabmap");
  EXPECT_EQ(compositions[1]["runs_folder"], "runs_rtabmap");
  EXPECT_EQ(compositions[1]["runs"].size(), 3u);

  const auto& ate = testing::comparisonRow(report, "ATE RMSE, final");
  const double a_ate = inputs.runs[2].final_accuracy->ate_m.rmse;
  const double b_ate = inputs.compared->runs[1].final_accuracy->ate_m.rmse;
  EXPECT_DOUBLE_EQ(ate["values"][0].get<double>(), a_ate);
  EXPECT_DOUBLE_EQ(ate["values"][1].get<double>(), b_ate);
  EXPECT_DOUBLE_EQ(ate["ratio_b_over_a"].get<double>(), b_ate / a_ate);

  // Tracking pooled over each composition's frames: p50 12.5 ms (A) and 25 ms (B).
  const auto& tracking = testing::comparisonRow(report, "tracking thread p50");
  EXPECT_EQ(tracking["unit"], "ms");
  EXPECT_DOUBLE_EQ(tracking["values"][0].get<double>(), 12.5);
  EXPECT_DOUBLE_EQ(tracking["values"][1].get<double>(), 25);
  EXPECT_DOUBLE_EQ(tracking["ratio_b_over_a"].get<double>(), 2);
  EXPECT_TRUE(tracking["not_applicable"][0].is_null());
  EXPECT_TRUE(tracking["not_applicable"][1].is_null());

  // The pipeline's process memory (modslam_run's peak RSS): medians 110 and 210 MiB.
  const auto& rss = testing::comparisonRow(report, "pipeline process peak RSS");
  EXPECT_DOUBLE_EQ(rss["values"][0].get<double>(), 110);
  EXPECT_DOUBLE_EQ(rss["values"][1].get<double>(), 210);
  EXPECT_DOUBLE_EQ(rss["ratio_b_over_a"].get<double>(), 210.0 / 110);
  // Counts are shown side by side, not divided.
  EXPECT_FALSE(testing::comparisonRow(report, "matched poses, final").contains("ratio_b_over_a"));
}

TEST_F(CompositionComparisonTest, AFigureWithoutItsGroupIsNotApplicableWithTheReasonNeverZero) {
  const nlohmann::json report = benchmarkReport(inputs);
  // RTAB-Map-style memory iterations, pooled over the three runs' six: 40, 41, 42, 60, 61, 62 ms.
  const auto& iteration = testing::comparisonRow(report, "memory iteration p50");
  EXPECT_TRUE(iteration["values"][0].is_null());
  EXPECT_NE(iteration["not_applicable"][0].get<std::string>().find("ORB-SLAM2-style: no memory group"),
            std::string::npos);
  EXPECT_DOUBLE_EQ(iteration["values"][1].get<double>(), 51);
  EXPECT_TRUE(iteration["not_applicable"][1].is_null());
  EXPECT_TRUE(iteration["ratio_b_over_a"].is_null());
  EXPECT_DOUBLE_EQ(testing::comparisonRow(report, "memory iteration CPU p50")["values"][1].get<double>(), 41);
  EXPECT_DOUBLE_EQ(testing::comparisonRow(report, "memory iteration max")["values"][1].get<double>(), 62);
  EXPECT_DOUBLE_EQ(
      testing::comparisonRow(report, "working memory, max (locations)")["values"][1].get<double>(), 13);
  EXPECT_DOUBLE_EQ(
      testing::comparisonRow(report, "retrieved from long-term memory")["values"][1].get<double>(), 2);
  EXPECT_DOUBLE_EQ(
      report["comparison"]["compositions"][1]["aggregate"]["memory"]["phase_ms"]["words_ms"]["p50_ms"]
          .get<double>(),
      5);

  // ORB-SLAM2-style local mapping per keyframe, pooled: 20 and 30 ms in each run.
  const auto& mapping = testing::comparisonRow(report, "local mapping per keyframe p50");
  EXPECT_DOUBLE_EQ(mapping["values"][0].get<double>(), 25);
  EXPECT_TRUE(mapping["values"][1].is_null());
  EXPECT_NE(mapping["not_applicable"][1].get<std::string>().find("RTAB-Map-style: no local-mapping"),
            std::string::npos);

  // A percentile of nothing (no loop was corrected) is not measured, not 0 ms.
  EXPECT_TRUE(testing::comparisonRow(report, "loop correction max")["values"][0].is_null());

  // Each composition's loops where it counts them: A's loop-closing group closed none, B's memory one.
  const auto& loops = testing::comparisonRow(report, "loops closed");
  EXPECT_DOUBLE_EQ(loops["values"][0].get<double>(), 0);
  EXPECT_DOUBLE_EQ(loops["values"][1].get<double>(), 1);
}

TEST_F(CompositionComparisonTest, MarkdownShowsTheTableTheReasonsAndTheRatios) {
  const nlohmann::json report = benchmarkReport(inputs);
  const std::string md = benchmarkMarkdown(report);
  EXPECT_NE(md.find("## Compositions side by side"), std::string::npos) << md;
  EXPECT_NE(md.find("| | figure | **A: orbslam2** | **B: rtabmap** | B / A |"), std::string::npos) << md;
  EXPECT_NE(md.find("| tracking | tracking thread p50 (ms) | 12.50 | 25.00 | ×2 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| per_iteration | memory iterations per run | n/a [1] | 2 |"), std::string::npos) << md;
  EXPECT_NE(md.find("|  | local mapping per keyframe p50 (ms) | 25.00 | n/a [2] | - |"), std::string::npos)
      << md;
  EXPECT_NE(md.find("[1] ORB-SLAM2-style: no memory group"), std::string::npos) << md;
  EXPECT_NE(md.find("[2] RTAB-Map-style: no local-mapping"), std::string::npos) << md;
  EXPECT_NE(md.find("runs in `runs_rtabmap/`"), std::string::npos) << md;
  const std::string summary = benchmarkSummary(report);
  EXPECT_NE(summary.find("B: rtabmap"), std::string::npos) << summary;
  EXPECT_NE(summary.find("n/a [1]"), std::string::npos) << summary;
}

TEST_F(BenchmarkReportTest, OneConfigHasNoComparison) {
  const nlohmann::json report = benchmarkReport(inputs);
  EXPECT_FALSE(report.contains("comparison"));
  EXPECT_EQ(benchmarkMarkdown(report).find("Compositions side by side"), std::string::npos);
}

}  // namespace
}  // namespace modslam
