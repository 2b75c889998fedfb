// Runs the built modslam_eval on trajectory files written here and checks its JSON, CSV and exit status.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/geometry/trajectory.hpp"

namespace modslam {
namespace {

namespace fs = std::filesystem;

class EvaluationTool : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("modslam_eval_tool_test_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Exit status of modslam_eval with these arguments; stdout and stderr go to files in dir_.
  int run(const std::string& arguments) const {
    const std::string command = std::string(MODSLAM_BINARY_DIR "/bin/modslam_eval ") + arguments + " > " +
                                (dir_ / "stdout.txt").string() + " 2> " + (dir_ / "stderr.txt").string();
    const int status = std::system(command.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }

  std::string read(const std::string& name) const {
    std::ifstream file(dir_ / name);
    std::stringstream text;
    text << file.rdbuf();
    return text.str();
  }

  fs::path dir_;
};

TEST_F(EvaluationTool, WritesJsonAndCsvForKnownAte) {
  // The same two-lap construction as the alignment test: balanced offsets of length r give an ATE of exactly
  // r; here the estimate is also in another world frame.
  constexpr int kPerLap = 100;
  constexpr double kRadius = 0.05;
  std::mt19937 rng(2);
  std::normal_distribution<double> normal(0.0, 1.0);
  const SE3 T_other_world(so3Exp(Eigen::Vector3d(0.3, -1.2, 0.7)), Eigen::Vector3d(4.0, -2.0, 1.0));
  Trajectory gt;
  Trajectory est;
  std::vector<Eigen::Vector3d> offsets;
  for (int k = 0; k < 2 * kPerLap; ++k) {
    const double theta = 2.0 * std::numbers::pi * (k % kPerLap) / kPerLap;
    const Eigen::Vector3d p(3.0 * std::cos(theta), 2.0 * std::sin(theta), 0.5 * std::sin(2.0 * theta));
    if (k < kPerLap)
      offsets.push_back(kRadius * Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized());
    const Eigen::Vector3d d = k < kPerLap ? offsets[k] : -offsets[k - kPerLap];
    const double stamp = 1000.0 + 0.1 * k;
    gt.push_back({stamp, SE3(so3Exp(Eigen::Vector3d(0, 0, theta)), p)});
    est.push_back({stamp + 0.005, T_other_world * SE3(so3Exp(Eigen::Vector3d(0, 0, theta)), p + d)});
  }
  writeTumTrajectory(gt, dir_ / "gt.txt");
  writeTumTrajectory(est, dir_ / "est.txt");

  ASSERT_EQ(run("--gt " + (dir_ / "gt.txt").string() + " --est " + (dir_ / "est.txt").string() + " --json " +
                (dir_ / "out.json").string() + " --errors-csv " + (dir_ / "errors.csv").string()),
            0)
      << read("stderr.txt");
  const nlohmann::json j = nlohmann::json::parse(read("out.json"));
  EXPECT_EQ(j.at("matched_poses").get<int>(), 2 * kPerLap);
  EXPECT_EQ(j.at("gt_poses").get<int>(), 2 * kPerLap);
  EXPECT_EQ(j.at("est_poses").get<int>(), 2 * kPerLap);
  // Files carry 9 decimals of position, so agreement is to about a micrometre.
  EXPECT_NEAR(j.at("ate_rmse_m").get<double>(), kRadius, 1e-6);
  EXPECT_NEAR(j.at("ate_mean_m").get<double>(), kRadius, 1e-6);
  EXPECT_NEAR(j.at("ate_median_m").get<double>(), kRadius, 1e-6);
  EXPECT_NEAR(j.at("ate_max_m").get<double>(), kRadius, 1e-6);
  EXPECT_TRUE(j.at("rpe_trans_rmse_m").is_number());
  EXPECT_TRUE(j.at("rpe_rot_rmse_deg").is_number());
  EXPECT_GT(j.at("rpe_pairs").get<int>(), 0);
  EXPECT_EQ(j.at("alignment").at("type"), "se3");

  const std::string table = read("stdout.txt");
  EXPECT_NE(table.find("matched poses   200 (of gt 200, est 200"), std::string::npos) << table;

  const std::string csv = read("errors.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 2 * kPerLap);
}

TEST_F(EvaluationTool, FailsClearlyOnMissingFileAndTooFewMatches) {
  EXPECT_NE(run("--gt " + (dir_ / "absent.txt").string() + " --est " + (dir_ / "absent.txt").string()), 0);
  EXPECT_NE(read("stderr.txt").find("cannot open"), std::string::npos) << read("stderr.txt");

  Trajectory gt;
  for (int k = 0; k < 50; ++k)
    gt.push_back({0.1 * k, SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(k, 0, 0))});
  Trajectory est(gt.begin(), gt.begin() + 2);
  writeTumTrajectory(gt, dir_ / "gt.txt");
  writeTumTrajectory(est, dir_ / "est.txt");
  EXPECT_NE(run("--gt " + (dir_ / "gt.txt").string() + " --est " + (dir_ / "est.txt").string()), 0);
  EXPECT_NE(read("stderr.txt").find("only 2 poses matched"), std::string::npos) << read("stderr.txt");
}

}  // namespace
}  // namespace modslam
