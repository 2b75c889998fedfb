// Acceptance of the tracking group on synthetic sequences with exact ground truth: every frame tracked and
// the ATE bounds of issue 3, with tracking + keyframe insertion only (no local BA, no loop closing).
#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "services/evaluation/trajectory_evaluation.hpp"
#include "services/pipeline/dataset_runner.hpp"
#include "tests/support/synthetic_sequences.hpp"

namespace modslam {
namespace {

struct AccuracyCase {
  const char* trajectory;
  bool stereo;
  double max_ate_m;
};

void PrintTo(const AccuracyCase& c, std::ostream* os) {
  *os << c.trajectory << (c.stereo ? " stereo" : " rgbd") << ", ATE <= " << c.max_ate_m << " m";
}

class TrackingAccuracy : public ::testing::TestWithParam<AccuracyCase> {};

TEST_P(TrackingAccuracy, EveryFrameTrackedWithinTheAteBound) {
  const AccuracyCase c = GetParam();
  const auto directory = testing::cachedSyntheticSequence(c.trajectory, 600, c.stereo);
  const auto dataset = openDataset(directory);
  Composition composition = Composition::load(std::string(MODSLAM_SOURCE_DIR) + "/bringup/config/" +
                                              (c.stereo ? "synthetic_stereo.yaml" : "synthetic_rgbd.yaml"));
  composition.raw("camera");
  const DatasetRunResult run =
      runOnDataset(*dataset, composition, builtinComponents(), dataset->calibration(), DatasetRunOptions{});

  ASSERT_EQ(run.results.size(), dataset->size());
  for (const auto& r : run.results)
    EXPECT_TRUE(r.pose_valid) << "frame " << r.sequence << ": " << r.reason;
  const auto evaluation = evaluateTrajectory(dataset->groundTruth(), run.trajectory, EvaluationOptions{});
  EXPECT_EQ(evaluation.matched_poses, dataset->size());
  EXPECT_LE(evaluation.ate_m.rmse, c.max_ate_m);
  RecordProperty("ate_rmse_cm", std::to_string(100 * evaluation.ate_m.rmse));
  std::printf("%s %s: ATE RMSE %.3f cm over %zu poses, %zu keyframes, %zu map points\n", c.trajectory,
              c.stereo ? "stereo" : "rgbd", 100 * evaluation.ate_m.rmse, evaluation.matched_poses,
              run.keyframes.size(), run.map->value.points.size());
}

INSTANTIATE_TEST_SUITE_P(Synthetic, TrackingAccuracy,
                         ::testing::Values(AccuracyCase{"loop", false, 0.010},
                                           AccuracyCase{"loop", true, 0.015}),
                         [](const auto& info) {
                           return std::string(info.param.stereo ? "Stereo" : "Rgbd") + "Loop";
                         });

}  // namespace
}  // namespace modslam
