// The tracking and mapping groups in their own threads, joined by the queues and the map snapshot: the
// threaded run tracks every frame as accurately as the sequential one and shuts down with nothing lost.
// Run under ThreadSanitizer in CI (label "threads"), on a short clip so it fits the sanitizer's slowdown.
#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "services/evaluation/trajectory_evaluation.hpp"
#include "services/offline/dataset_runner.hpp"
#include "tests/support/synthetic_sequences.hpp"

namespace modslam {
namespace {

DatasetRunResult run(const Dataset& dataset, bool sequential) {
  Composition composition =
      Composition::load(std::string(MODSLAM_SOURCE_DIR) + "/bringup/config/synthetic_rgbd.yaml");
  composition.raw("camera");
  DatasetRunOptions options;
  // Threaded: paced, modslam_run's default. Its queue blocks instead of dropping, so the counts below are
  // exact however loaded the machine (or slow the sanitizer) is; the ATE tolerance covers keyframes taken a
  // frame later when mapping is busy.
  options.pacing = Pacing::kPaced;
  options.sequential = sequential;
  return runOnDataset(dataset, composition, builtinComponents(), dataset.calibration(), options);
}

TEST(PipelineThreads, ThreadedRunMatchesSequentialAndLosesNothing) {
  // The first 45 frames of the 600-frame loop: real speed, several keyframes.
  const auto dataset = openDataset(testing::cachedSyntheticSequence("loop", 600, false, 1.0, 45));
  const auto sequential = run(*dataset, true);
  const auto threaded = run(*dataset, false);
  ASSERT_EQ(sequential.trajectory.size(), dataset->size());
  ASSERT_EQ(threaded.trajectory.size(), dataset->size());
  EXPECT_EQ(threaded.counters.input.dropped, 0u);
  EXPECT_EQ(threaded.counters.keyframes.dropped, 0u);
  // Every keyframe tracking sent reached the map before shutdown.
  EXPECT_EQ(threaded.map->value.keyframes.size(), threaded.counters.keyframes_inserted);
  EXPECT_GE(threaded.counters.keyframes_inserted, 2u);
  const auto es = evaluateTrajectory(dataset->groundTruth(), sequential.trajectory, EvaluationOptions{});
  const auto et = evaluateTrajectory(dataset->groundTruth(), threaded.trajectory, EvaluationOptions{});
  // Threaded tracking may see a keyframe a frame later than sequential, so poses differ slightly.
  EXPECT_NEAR(es.ate_m.rmse, et.ate_m.rmse, 0.005);
  EXPECT_LT(et.ate_m.rmse, 0.01);
}

}  // namespace
}  // namespace modslam
