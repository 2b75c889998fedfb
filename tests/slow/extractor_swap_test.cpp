// The modularity claim at the level of the whole system: the ORB-SLAM2 composition runs the synthetic
// 600-frame loop with each binary extractor swapped in by its YAML config alone (synthetic_rgbd.yaml for
// ORB, synthetic_rgbd_brisk.yaml, synthetic_rgbd_akaze.yaml), and every one tracks every frame, ends within
// 1 cm ATE and closes the loop. Sequential, so the figures do not depend on the machine's load.
#include <cstdio>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "services/evaluation/trajectory_evaluation.hpp"
#include "services/offline/dataset_runner.hpp"
#include "tests/support/synthetic_sequences.hpp"

namespace modslam {
namespace {

struct SwapCase {
  const char* extractor;
  const char* config;  // in bringup/config/
};

void PrintTo(const SwapCase& c, std::ostream* os) {
  *os << c.extractor << " (" << c.config << ")";
}

class ExtractorSwap : public ::testing::TestWithParam<SwapCase> {};

TEST_P(ExtractorSwap, EveryFrameTrackedWithinOneCentimetreAndTheLoopClosed) {
  const SwapCase c = GetParam();
  const auto dataset = openDataset(testing::cachedSyntheticSequence("loop", 600, false));
  Composition composition =
      Composition::load(std::filesystem::path(MODSLAM_SOURCE_DIR) / "bringup/config" / c.config);
  composition.raw("camera");
  DatasetRunOptions options;
  options.sequential = true;
  const DatasetRunResult run =
      runOnDataset(*dataset, composition, builtinComponents(), dataset->calibration(), options);

  ASSERT_EQ(run.results.size(), dataset->size());
  std::size_t features = 0;
  for (const TrackingResult& r : run.results) {
    EXPECT_TRUE(r.pose_valid) << "frame " << r.sequence << ": " << r.reason;
    EXPECT_NE(r.state, TrackingState::kRelocalised) << "frame " << r.sequence << " was relocalised";
    features += static_cast<std::size_t>(r.features);
  }
  const auto evaluation =
      evaluateTrajectory(dataset->groundTruth(), run.final_trajectory, EvaluationOptions{});
  EXPECT_EQ(evaluation.matched_poses, dataset->size());
  EXPECT_LE(evaluation.ate_m.rmse, 0.010);
  EXPECT_GE(run.loop_closures.size(), 1u) << "the loop was not closed";
  ::testing::Test::RecordProperty("ate_cm", std::to_string(100 * evaluation.ate_m.rmse));
  std::printf("%s: final ATE %.3f cm over %zu poses, %zu keyframes, %zu loops, %.0f features per frame\n",
              c.extractor, 100 * evaluation.ate_m.rmse, evaluation.matched_poses, run.keyframes.size(),
              run.loop_closures.size(), static_cast<double>(features) / run.results.size());
}

INSTANTIATE_TEST_SUITE_P(SyntheticLoop, ExtractorSwap,
                         ::testing::Values(SwapCase{"orb", "synthetic_rgbd.yaml"},
                                           SwapCase{"brisk", "synthetic_rgbd_brisk.yaml"},
                                           SwapCase{"akaze", "synthetic_rgbd_akaze.yaml"}),
                         [](const auto& info) { return std::string(info.param.extractor); });

}  // namespace
}  // namespace modslam
