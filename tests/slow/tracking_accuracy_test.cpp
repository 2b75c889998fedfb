// Acceptance of the tracking group: every frame tracked and the ATE bounds of issue 3, with tracking +
// keyframe insertion only (no local BA, no loop closing), on synthetic sequences with exact ground truth and
// on the shared real 7-Scenes clip when it is present.
#include <filesystem>

#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "services/evaluation/trajectory_evaluation.hpp"
#include "services/offline/dataset_runner.hpp"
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

// Runs the pipeline over the whole dataset and checks the acceptance figures. Sequential: the keyframe
// decision reads whether mapping is busy, so a threaded run's keyframes, and with them its ATE, depend on the
// machine's load; run on one thread the figures are the same on every machine. What the threads add is
// tests/concurrency/pipeline_threads_test.cpp's.
void expectEveryFrameTrackedWithin(const Dataset& dataset, Composition& composition, double max_ate_m,
                                   const std::string& name) {
  composition.raw("camera");
  DatasetRunOptions options;
  options.sequential = true;
  // The tracking group alone; tests/slow/mapping_accuracy_test.cpp and loop_closing_test.cpp cover what
  // mapping and loop closing add.
  options.insertion_only_mapping = true;
  options.without_loop_closing = true;
  const DatasetRunResult run =
      runOnDataset(dataset, composition, builtinComponents(), dataset.calibration(), options);
  ASSERT_EQ(run.results.size(), dataset.size());
  for (const auto& r : run.results)
    EXPECT_TRUE(r.pose_valid) << "frame " << r.sequence << ": " << r.reason;
  const auto evaluation = evaluateTrajectory(dataset.groundTruth(), run.trajectory, EvaluationOptions{});
  EXPECT_EQ(evaluation.matched_poses, dataset.size());
  EXPECT_LE(evaluation.ate_m.rmse, max_ate_m);
  ::testing::Test::RecordProperty("ate_rmse_cm", std::to_string(100 * evaluation.ate_m.rmse));
  std::printf("%s: ATE RMSE %.3f cm over %zu poses, %zu keyframes, %zu map points\n", name.c_str(),
              100 * evaluation.ate_m.rmse, evaluation.matched_poses, run.keyframes.size(),
              run.map->value.points.size());
}

TEST_P(TrackingAccuracy, EveryFrameTrackedWithinTheAteBound) {
  const AccuracyCase c = GetParam();
  const auto directory = testing::cachedSyntheticSequence(c.trajectory, 600, c.stereo);
  const auto dataset = openDataset(directory);
  Composition composition = Composition::load(std::string(MODSLAM_SOURCE_DIR) + "/bringup/config/" +
                                              (c.stereo ? "synthetic_stereo.yaml" : "synthetic_rgbd.yaml"));
  expectEveryFrameTrackedWithin(*dataset, composition, c.max_ate_m,
                                std::string(c.trajectory) + (c.stereo ? " stereo" : " rgbd"));
}

INSTANTIATE_TEST_SUITE_P(Synthetic, TrackingAccuracy,
                         ::testing::Values(AccuracyCase{"loop", false, 0.010},
                                           AccuracyCase{"loop", true, 0.015}),
                         [](const auto& info) {
                           return std::string(info.param.stereo ? "Stereo" : "Rgbd") + "Loop";
                         });

// Real Kinect data with the shipped 7-Scenes configuration.
TEST(TrackingAccuracyReal, SevenScenesEveryFrameTrackedWithinSixCentimetres) {
  const std::filesystem::path root = std::filesystem::path(MODSLAM_SHARED_DATA_DIR) / "7scenes_tsdf1000";
  if (!std::filesystem::exists(root))
    GTEST_SKIP() << "shared data set 7scenes_tsdf1000 not found at " << root << "; skipping";
  const std::filesystem::path source(MODSLAM_SOURCE_DIR);
  const auto dataset = openDataset(root, source / "bringup/calibration/7scenes.yaml");
  Composition composition = Composition::load(source / "bringup/config/7scenes.yaml");
  expectEveryFrameTrackedWithin(*dataset, composition, 0.06, "7scenes_tsdf1000");
}

}  // namespace
}  // namespace modslam
