// Bad frames must not crash tracking or corrupt the map: a black frame, a texture-less frame and frames
// with all-zero depth make the state LOST, and tracking comes back when the scene returns.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "components/component_catalogue.hpp"
#include "services/evaluation/trajectory_evaluation.hpp"
#include "services/offline/dataset_runner.hpp"
#include "tests/support/synthetic_sequences.hpp"

namespace modslam {
namespace {

DatasetRunResult run(const Dataset& dataset, const DatasetRunOptions& options) {
  Composition composition =
      Composition::load(std::string(MODSLAM_SOURCE_DIR) + "/bringup/config/synthetic_rgbd.yaml");
  composition.raw("camera");
  return runOnDataset(dataset, composition, builtinComponents(), dataset.calibration(), options);
}

TEST(TrackingRobustness, BadFramesGoLostAndTrackingComesBack) {
  const auto dataset = openDataset(testing::cachedSyntheticSequence("loop", 600, false));
  DatasetRunOptions options;
  options.sequential = true;
  options.max_frames = 150;
  // 40: black; 60-62: all-zero depth; 90: texture-less grey.
  options.modify_frame = [](std::size_t i, SensorFrame& frame) {
    auto& rgbd = std::get<RgbdFrame>(frame);
    if (i == 40) rgbd.color.setTo(cv::Scalar::all(0));
    if (i >= 60 && i <= 62) rgbd.depth.setTo(cv::Scalar::all(0));
    if (i == 90) rgbd.color.setTo(cv::Scalar::all(128));
  };
  const DatasetRunResult result = run(*dataset, options);
  ASSERT_EQ(result.results.size(), 150u);
  for (const std::size_t bad : {40u, 60u, 61u, 62u, 90u}) {
    EXPECT_EQ(result.results[bad].state, TrackingState::kLost) << "frame " << bad;
    EXPECT_FALSE(result.results[bad].pose_valid);
    EXPECT_FALSE(result.results[bad].reason.empty());
  }
  // Back within 5 frames after each bad stretch.
  for (const std::size_t after : {41u, 63u, 91u}) {
    bool back = false;
    for (std::size_t k = after; k < after + 5; ++k)
      back = back || result.results[k].pose_valid;
    EXPECT_TRUE(back) << "no pose within 5 frames after frame " << after << ": "
                      << result.results[after].reason;
  }
  std::size_t valid = 0;
  for (const auto& r : result.results)
    valid += r.pose_valid;
  EXPECT_GE(valid, 140u);
  // The map was not corrupted: the recovered trajectory is still accurate.
  const auto evaluation = evaluateTrajectory(dataset->groundTruth(), result.trajectory, EvaluationOptions{});
  EXPECT_LT(evaluation.ate_m.rmse, 0.02);
}

TEST(TrackingRobustness, MisSizedFrameIsRejectedAndCounted) {
  const auto dataset = openDataset(testing::cachedSyntheticSequence("loop", 600, false));
  DatasetRunOptions options;
  options.sequential = true;
  options.max_frames = 30;
  options.modify_frame = [](std::size_t i, SensorFrame& frame) {
    if (i == 10)
      cv::resize(std::get<RgbdFrame>(frame).depth, std::get<RgbdFrame>(frame).depth, cv::Size(320, 240));
  };
  const DatasetRunResult result = run(*dataset, options);
  EXPECT_TRUE(result.results[10].input_rejected);
  EXPECT_EQ(result.counters.rejected.at("bad_frame"), 1u);
  EXPECT_TRUE(result.results[11].pose_valid);  // a rejected frame does not lose tracking
}

}  // namespace
}  // namespace modslam
