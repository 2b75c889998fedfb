// Outdoor stereo at driving speed (issue 14): the shared KITTI clip, 51 frames at 10 Hz with about a metre
// between frames, far points and no motion prior at the start. The whole composition (tracking, mapping,
// loop closing) runs in the deterministic sequential mode, so the result does not depend on machine load.
// Ground truth and images of this clip disagree in scale by about 5%, so the ATE is taken after a Sim3
// alignment, as the dataset's README asks.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <vector>

#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "services/evaluation/trajectory_evaluation.hpp"
#include "services/offline/dataset_runner.hpp"

namespace modslam {
namespace {

const std::filesystem::path kClip = std::filesystem::path(MODSLAM_SHARED_DATA_DIR) / "kitti_vo_seq2_51";

TEST(KittiTracking, EveryFrameTrackedWithinOnePercentOfThePath) {
  if (!std::filesystem::exists(kClip / "sequences" / "00" / "times.txt"))
    GTEST_SKIP() << "shared KITTI clip not found at " << kClip << " (set MODSLAM_SHARED_DATA_DIR); skipping";
  const auto dataset = openDataset(kClip / "sequences" / "00");
  Composition composition =
      Composition::load(std::filesystem::path(MODSLAM_SOURCE_DIR) / "bringup/config/kitti.yaml");
  composition.raw("camera");
  DatasetRunOptions options;
  options.sequential = true;
  const DatasetRunResult run =
      runOnDataset(*dataset, composition, builtinComponents(), dataset->calibration(), options);

  ASSERT_EQ(run.results.size(), dataset->size());
  std::vector<int> with_depth;
  for (const auto& r : run.results) {
    EXPECT_TRUE(r.pose_valid) << "frame " << r.sequence << ": " << r.reason;
    with_depth.push_back(r.depth_features);
  }
  EvaluationOptions sim3;
  sim3.align_sim3 = true;
  const auto evaluation = evaluateTrajectory(dataset->groundTruth(), run.final_trajectory, sim3);
  const auto online = evaluateTrajectory(dataset->groundTruth(), run.trajectory, sim3);
  const double length = pathLength(dataset->groundTruth());
  std::sort(with_depth.begin(), with_depth.end());
  std::printf(
      "kitti_vo_seq2_51: %zu of %zu frames tracked, path %.1f m, Sim3 ATE final %.3f m (%.2f%%), "
      "online %.3f m, scale %.3f; features with a stereo depth per frame: median %d of %d; %zu "
      "keyframes, %zu map points\n",
      run.trajectory.size(), dataset->size(), length, evaluation.ate_m.rmse,
      100 * evaluation.ate_m.rmse / length, online.ate_m.rmse, evaluation.alignment.scale,
      with_depth[with_depth.size() / 2], run.results.front().features, run.keyframes.size(),
      run.map->value.points.size());
  EXPECT_EQ(evaluation.matched_poses, dataset->size());
  EXPECT_LE(evaluation.ate_m.rmse, 0.01 * length);
  EXPECT_LE(online.ate_m.rmse, 0.01 * length);
  // The stereo front end gives most features a depth (the row search finds what the right detector missed).
  EXPECT_GT(with_depth[with_depth.size() / 2], run.results.front().features / 2);
}

}  // namespace
}  // namespace modslam
