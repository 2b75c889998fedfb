// Large motion between frames without the shared KITTI clip (issue 14): the synthetic loop in 100 frames
// instead of 600, about 8 cm and 3.6 degrees between frames, as when five of six frames are dropped at the
// input of a loaded machine. Every frame must be tracked from the previous one (the motion model, descriptor
// matching with the last frame and reference keyframe, a widened search), not recovered by relocalisation
// against the map. Sequential, so the outcome does not depend on the machine.
#include <filesystem>

#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "services/evaluation/trajectory_evaluation.hpp"
#include "services/offline/dataset_runner.hpp"
#include "tests/support/synthetic_sequences.hpp"

namespace modslam {
namespace {

TEST(LargeMotion, EveryFrameOfAFastLoopTrackedWithoutRelocalisation) {
  const auto dataset = openDataset(testing::cachedSyntheticSequence("loop", 100, false));
  Composition composition =
      Composition::load(std::filesystem::path(MODSLAM_SOURCE_DIR) / "bringup/config/synthetic_rgbd.yaml");
  composition.raw("camera");
  DatasetRunOptions options;
  options.sequential = true;
  const DatasetRunResult run =
      runOnDataset(*dataset, composition, builtinComponents(), dataset->calibration(), options);
  ASSERT_EQ(run.results.size(), dataset->size());
  for (const auto& r : run.results) {
    EXPECT_TRUE(r.pose_valid) << "frame " << r.sequence << ": " << r.reason;
    EXPECT_NE(r.state, TrackingState::kRelocalised) << "frame " << r.sequence;
  }
  const auto evaluation =
      evaluateTrajectory(dataset->groundTruth(), run.final_trajectory, EvaluationOptions{});
  std::printf("loop in 100 frames: %zu tracked, ATE final %.3f cm, %zu keyframes\n", run.trajectory.size(),
              100 * evaluation.ate_m.rmse, run.keyframes.size());
  EXPECT_EQ(evaluation.matched_poses, dataset->size());
  EXPECT_LE(evaluation.ate_m.rmse, 0.01);
}

}  // namespace
}  // namespace modslam
