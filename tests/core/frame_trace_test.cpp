#include "core/timing/frame_trace.hpp"

#include <gtest/gtest.h>

namespace modslam {
namespace {

TEST(FrameTrace, StageDurationsUseTheLatestEarlierStamp) {
  FrameTrace trace;
  const auto t0 = SteadyClock::now();
  trace.stamp(Stage::kReceived, t0);
  trace.stamp(Stage::kFeaturesDone, t0 + std::chrono::milliseconds(5));
  trace.stamp(Stage::kPosePublished, t0 + std::chrono::milliseconds(12));
  EXPECT_TRUE(trace.has(Stage::kFeaturesDone));
  EXPECT_FALSE(trace.has(Stage::kLocalMapTracked));
  EXPECT_NEAR(*trace.stageMilliseconds(Stage::kFeaturesDone), 5.0, 1e-9);
  // Skipped stages in between (motion, local map, keyframe) are attributed to the next stamped stage.
  EXPECT_NEAR(*trace.stageMilliseconds(Stage::kPosePublished), 7.0, 1e-9);
  EXPECT_NEAR(*trace.millisecondsBetween(Stage::kReceived, Stage::kPosePublished), 12.0, 1e-9);
  EXPECT_FALSE(trace.millisecondsBetween(Stage::kReceived, Stage::kLocalMapTracked).has_value());
  EXPECT_FALSE(trace.stageMilliseconds(Stage::kReceived).has_value());
  EXPECT_EQ(stageName(Stage::kLocalMapTracked), "local_map");
}

}  // namespace
}  // namespace modslam
