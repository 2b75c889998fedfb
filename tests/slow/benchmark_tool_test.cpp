// modslam_bench end to end (issue 7), as a user runs it: on short synthetic sequences, in process and over
// the three DDS processes. The report must hold the figures of those runs, the baseline beside them, and
// plots that decode as images.
#include <cstdlib>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "tests/support/benchmark_comparison_rows.hpp"
#include "tests/support/synthetic_sequences.hpp"

namespace modslam {
namespace {

const std::filesystem::path kWork = std::filesystem::path(MODSLAM_BINARY_DIR) / "benchmark_tool_test";

nlohmann::json runBench(const std::filesystem::path& sequence, const std::string& name,
                        const std::string& options) {
  const auto out = kWork / name;
  std::filesystem::remove_all(out);
  const std::string command = (std::filesystem::path(MODSLAM_BINARY_DIR) / "bin/modslam_bench").string() +
                              " --dataset " + sequence.string() + " --out " + out.string() + " " + options +
                              " > " + (kWork / (name + ".log")).string() + " 2>&1";
  std::filesystem::create_directories(kWork);
  EXPECT_EQ(std::system(command.c_str()), 0) << command << " (see " << (kWork / (name + ".log")) << ")";
  nlohmann::json report;
  std::ifstream(out / "report.json") >> report;
  return report;
}

void expectPlots(const std::filesystem::path& out, const nlohmann::json& report) {
  for (const char* plot : {"trajectory_top.png", "trajectory_error.png", "latency_histogram.png",
                           "stage_timings.png", "map_size.png"}) {
    EXPECT_NE(std::find(report["plots"].begin(), report["plots"].end(), plot), report["plots"].end()) << plot;
    const cv::Mat image = cv::imread((out / plot).string());
    EXPECT_FALSE(image.empty()) << plot;
    EXPECT_EQ(image.cols, 1000) << plot;
  }
}

TEST(BenchmarkTool, InProcessRunsAreAggregatedBesideTheOpenCvBaseline) {
  const auto sequence = testing::cachedSyntheticSequence("loop", 600, false, 1.0, 90);
  // Paced: every frame is tracked whatever else loads the machine, so the counts below are exact (realtime,
  // the default, a live input queue may drop a frame by design).
  const nlohmann::json report = runBench(sequence, "inprocess", "--runs 2 --pacing paced --baselines rgbd");
  ASSERT_EQ(report["runs_succeeded"].get<int>(), 2);
  EXPECT_EQ(report["settings"]["pacing"], "paced");
  for (const auto& run : report["runs"])
    EXPECT_EQ(run["pacing"], "paced");
  const auto& final = report["aggregate"]["accuracy"]["final"];
  EXPECT_LT(final["ate_rmse_m"].get<double>(), 0.01);
  EXPECT_EQ(final["matched_poses"].get<double>(), 90);
  // Every frame of both runs is in the pooled latency, stage by stage.
  for (const char* stage : {"features", "matching", "pose_optimisation", "local_map", "keyframe_decision",
                            "tracking", "end_to_end"})
    EXPECT_GE(report["aggregate"]["latency_ms"][stage]["count"].get<int>(), 2 * 89) << stage;
  EXPECT_EQ(report["aggregate"]["frames"]["expected"].get<int>(), 90);
  EXPECT_EQ(report["aggregate"]["frames"]["dropped_max"].get<double>(), 0);
  EXPECT_GT(report["aggregate"]["frames"]["fps_median"].get<double>(), 5);
  EXPECT_GT(report["aggregate"]["mapping"]["keyframes_median"].get<double>(), 3);
  EXPECT_FALSE(report["aggregate"]["map_size_over_time"].empty());
  const auto& process = report["aggregate"]["resources"][0];
  EXPECT_EQ(process["name"], "modslam_run");
  EXPECT_GT(process["peak_rss_mib_median"].get<double>(), 20);
  EXPECT_GT(process["cpu_s_median"].get<double>(), 0.5);

  ASSERT_EQ(report["baselines"].size(), 1u);
  const auto& baseline = report["baselines"][0];
  EXPECT_EQ(baseline["name"], "opencv_rgbd_odometry");
  EXPECT_EQ(baseline["frames"].get<int>(), 90);
  const double baseline_ate = baseline["accuracy"]["ate_rmse_m"].get<double>();
  EXPECT_GT(baseline_ate, 0);
  EXPECT_LT(baseline_ate, 0.1);
  const auto& online = report["aggregate"]["accuracy"]["online"];
  EXPECT_DOUBLE_EQ(baseline["ratio"]["ate_rmse"].get<double>(),
                   online["ate_rmse_m"].get<double>() / baseline_ate);
  EXPECT_DOUBLE_EQ(baseline["ratio"]["final_ate_rmse"].get<double>(),
                   final["ate_rmse_m"].get<double>() / baseline_ate);
  // Every group's thread CPU per frame: tracking alone costs something, the total at least as much.
  const auto& compute = report["aggregate"]["compute"];
  EXPECT_GT(compute["tracking_cpu_ms_per_frame"].get<double>(), 0.5);
  EXPECT_GE(compute["cpu_ms_per_frame"].get<double>(), compute["tracking_cpu_ms_per_frame"].get<double>());
  EXPECT_GT(baseline["cpu_ms_per_frame"].get<double>(), 0);

  std::ifstream md_file(kWork / "inprocess" / "report.md");
  const std::string md((std::istreambuf_iterator<char>(md_file)), {});
  char ate[64];
  std::snprintf(ate, sizeof ate, "| ATE RMSE (cm) | **%.2f** | %.2f |",
                100 * online["ate_rmse_m"].get<double>(), 100 * final["ate_rmse_m"].get<double>());
  EXPECT_NE(md.find(ate), std::string::npos) << md;
  EXPECT_NE(md.find("pacing **paced**"), std::string::npos) << md;
  expectPlots(kWork / "inprocess", report);
}

TEST(BenchmarkTool, AStereoDatasetIsMeasuredAndSaysItHasNoRgbdBaseline) {
  const auto sequence = testing::cachedSyntheticSequence("loop", 600, true, 1.0, 60);
  // Paced, so that the accuracy bound holds on a loaded machine (realtime may drop frames there).
  const nlohmann::json report = runBench(sequence, "stereo", "--runs 1 --pacing paced");
  ASSERT_EQ(report["runs_succeeded"].get<int>(), 1);
  EXPECT_EQ(report["dataset"]["sensor"], "stereo");
  EXPECT_LT(report["aggregate"]["accuracy"]["final"]["ate_rmse_m"].get<double>(), 0.02);
  EXPECT_TRUE(report["baselines"].empty());
  EXPECT_NE(report["baseline_note"].get<std::string>().find("stereo"), std::string::npos);
  std::ifstream md_file(kWork / "stereo" / "report.md");
  const std::string md((std::istreambuf_iterator<char>(md_file)), {});
  EXPECT_NE(md.find("Baselines: none for this dataset: it is stereo"), std::string::npos);
}

// Issue 16: both compositions over the same frames in one invocation, side by side.
TEST(BenchmarkTool, TwoCompositionsRunOverTheSameFramesAndAreReportedSideBySide) {
  const auto sequence = testing::cachedSyntheticSequence("loop", 600, false, 1.0, 90);
  const std::filesystem::path configs = std::filesystem::path(MODSLAM_SOURCE_DIR) / "bringup" / "config";
  // Paced, so that every frame is tracked by both whatever else loads the machine.
  const nlohmann::json report = runBench(
      sequence, "compositions",
      "--config " + (configs / "synthetic_rgbd.yaml").string() + " --compare-config " +
          (configs / "synthetic_rgbd_rtabmap.yaml").string() + " --runs 1 --pacing paced --baselines none");
  ASSERT_TRUE(report.contains("comparison")) << report.dump().substr(0, 2000);
  const auto& compositions = report["comparison"]["compositions"];
  EXPECT_EQ(compositions[0]["composition"], "orbslam2");
  EXPECT_EQ(compositions[1]["composition"], "rtabmap");
  ASSERT_EQ(compositions[0]["runs_succeeded"].get<int>(), 1);
  ASSERT_EQ(compositions[1]["runs_succeeded"].get<int>(), 1);
  // The RTAB-Map-style run's long-term memory is in its own run's folder, beside nothing of A's.
  const auto out = kWork / "compositions";
  EXPECT_EQ(compositions[1]["runs_folder"], "runs_synthetic_rgbd_rtabmap");
  EXPECT_TRUE(std::filesystem::exists(out / "runs_synthetic_rgbd_rtabmap" / "0" / "long_term_memory.db"));
  EXPECT_TRUE(std::filesystem::exists(out / "runs" / "0" / "timings.json"));
  EXPECT_FALSE(std::filesystem::exists(out / "runs" / "0" / "long_term_memory.db"));

  // Both tracked every frame accurately; the ratio is B's figure over A's, from this one invocation.
  for (const char* figure : {"ATE RMSE, final", "ATE RMSE, online"}) {
    const auto& row = testing::comparisonRow(report, figure);
    for (int i = 0; i < 2; ++i)
      EXPECT_LT(row["values"][i].get<double>(), 0.02) << figure << " " << i;
    EXPECT_DOUBLE_EQ(row["ratio_b_over_a"].get<double>(),
                     row["values"][1].get<double>() / row["values"][0].get<double>());
  }
  EXPECT_EQ(testing::comparisonRow(report, "matched poses, final")["values"], nlohmann::json({90, 90}));
  for (const char* figure :
       {"tracking thread p50", "tracking thread p99", "features p50", "all threads' CPU per frame"}) {
    const auto& row = testing::comparisonRow(report, figure);
    EXPECT_GT(row["values"][0].get<double>(), 0) << figure;
    EXPECT_GT(row["values"][1].get<double>(), 0) << figure;
    EXPECT_DOUBLE_EQ(row["ratio_b_over_a"].get<double>(),
                     row["values"][1].get<double>() / row["values"][0].get<double>());
  }
  const auto& rss = testing::comparisonRow(report, "pipeline process peak RSS");
  EXPECT_GT(rss["values"][0].get<double>(), 20);
  EXPECT_GT(rss["values"][1].get<double>(), 20);

  // Per iteration: ORB-SLAM2-style local mapping per keyframe, RTAB-Map-style memory iterations; each n/a
  // for the other, with the reason.
  const auto& iteration = testing::comparisonRow(report, "memory iteration p50");
  EXPECT_TRUE(iteration["values"][0].is_null());
  EXPECT_TRUE(iteration["not_applicable"][0].is_string());
  EXPECT_GT(iteration["values"][1].get<double>(), 0);
  // Two locations per second of a 3 s clip.
  EXPECT_GE(testing::comparisonRow(report, "memory iterations per run")["values"][1].get<double>(), 4);
  EXPECT_GE(testing::comparisonRow(report, "working memory, max (locations)")["values"][1].get<double>(), 1);
  const auto& mapping = testing::comparisonRow(report, "local mapping per keyframe p50");
  EXPECT_GT(mapping["values"][0].get<double>(), 0);
  EXPECT_TRUE(mapping["values"][1].is_null());
  EXPECT_TRUE(mapping["not_applicable"][1].is_string());
  EXPECT_GT(testing::comparisonRow(report, "keyframes mapped per run")["values"][0].get<double>(), 3);

  std::ifstream md_file(out / "report.md");
  const std::string md((std::istreambuf_iterator<char>(md_file)), {});
  EXPECT_NE(md.find("| | figure | **A: orbslam2** | **B: rtabmap** | B / A |"), std::string::npos) << md;
  EXPECT_NE(md.find("| memory iteration p50 (ms) | n/a ["), std::string::npos) << md;
  // The plots show both compositions; the RTAB-Map-style one's memory has a plot of its own.
  expectPlots(out, report);
  EXPECT_NE(std::find(report["plots"].begin(), report["plots"].end(), "memory.png"), report["plots"].end());
  EXPECT_EQ(cv::imread((out / "memory.png").string()).cols, 1000);
}

// Over DDS the pose is timed from the sensor's publish to the subscriber's receipt, and modslam_record
// (--run-out) rebuilds the stage timings and the final trajectory from modslamd's topics.
TEST(BenchmarkTool, DdsModeRunsTheThreeProcesses) {
  const auto sequence = testing::cachedSyntheticSequence("loop", 600, false, 1.0, 90);
  const nlohmann::json report = runBench(sequence, "dds", "--mode dds --runs 1 --baselines none");
  ASSERT_EQ(report["runs_succeeded"].get<int>(), 1) << report["runs"].dump();
  // The player paces frames into the daemon's live queue; its report says so, and the daemon's own outputs
  // say it fed nothing itself.
  EXPECT_EQ(report["settings"]["pacing"], "realtime");
  EXPECT_EQ(report["runs"][0]["pacing"], "live");
  std::vector<std::string> names;
  for (const auto& p : report["aggregate"]["resources"])
    names.push_back(p["name"]);
  EXPECT_EQ(names, (std::vector<std::string>{"modslam_play", "modslam_record", "modslamd"}));
  // Under a loaded test machine a live daemon may drop a few frames by design (drop-oldest input).
  EXPECT_GE(report["aggregate"]["latency_ms"]["publish_to_receive"]["count"].get<int>(), 80);
  EXPECT_GE(report["aggregate"]["latency_ms"]["transport"]["count"].get<int>(), 80);
  EXPECT_GE(report["aggregate"]["latency_ms"]["features"]["count"].get<int>(), 80);
  EXPECT_LT(report["aggregate"]["accuracy"]["online"]["ate_rmse_m"].get<double>(), 0.02);
  EXPECT_LT(report["aggregate"]["accuracy"]["final"]["ate_rmse_m"].get<double>(), 0.02);
  EXPECT_EQ(report["baseline_note"], "none (--baselines none).");
  // The keyframe count comes from the daemon's status; the per-keyframe reports are not on the topics.
  EXPECT_FALSE(report["aggregate"]["mapping"]["per_keyframe_reports"].get<bool>());
  EXPECT_GT(report["aggregate"]["mapping"]["keyframes_median"].get<double>(), 0);
}

}  // namespace
}  // namespace modslam
