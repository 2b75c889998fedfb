// Dynamic scenes (issue 14): the synthetic loop with three people-sized movers walking through the view,
// covering up to half the image, against the same loop without them. Landmarks on the movers must not
// corrupt the pose, the map or loop closure: every frame tracked, the final trajectory within 1.5 cm, no loop
// correction larger than the 5 cm the drift can explain, and the map free of what the movers left behind
// (points in free space, away from every static surface of the room, once past the culler's probation).
// The whole composition runs in the deterministic sequential mode.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "services/evaluation/trajectory_evaluation.hpp"
#include "services/offline/dataset_runner.hpp"
#include "services/synthetic/textured_room_scene.hpp"
#include "tests/support/synthetic_sequences.hpp"

namespace modslam {
namespace {

// A landmark farther than this from every surface of the static room sits where only a mover was.
constexpr double kFreeSpaceClearance = 0.05;
// The recent landmark culler's watch_keyframes in the composition.
constexpr std::uint64_t kProbationKeyframes = 3;

struct DynamicRun {
  DatasetRunResult run;
  TrajectoryEvaluation final_evaluation, online_evaluation;
  std::size_t free_space_points = 0;
};

DynamicRun runLoop(int movers) {
  const auto directory = testing::cachedSyntheticSequence("loop", 600, false, 1.0, 0, movers);
  const auto dataset = openDataset(directory);
  Composition composition =
      Composition::load(std::filesystem::path(MODSLAM_SOURCE_DIR) / "bringup/config/synthetic_rgbd.yaml");
  composition.raw("camera");
  DatasetRunOptions options;
  options.sequential = true;
  DynamicRun result;
  result.run = runOnDataset(*dataset, composition, builtinComponents(), dataset->calibration(), options);
  result.final_evaluation =
      evaluateTrajectory(dataset->groundTruth(), result.run.final_trajectory, EvaluationOptions{});
  result.online_evaluation =
      evaluateTrajectory(dataset->groundTruth(), result.run.trajectory, EvaluationOptions{});
  // The map in the room's frame, through the alignment of its trajectory to the ground truth.
  const synthetic::TexturedRoomScene scene(1);  // the layout cachedSyntheticSequence renders
  result.run.map->value.points.forEach([&](const auto& point) {
    const Eigen::Vector3d in_room = result.final_evaluation.alignment.apply(point->landmark.position_world);
    // Landmarks of the newest keyframes are still on probation: the culler has not judged them yet.
    const bool on_probation = point->landmark.reference_sample.value + kProbationKeyframes >
                              result.run.map->value.newest_keyframe.value;
    if (!on_probation && scene.clearance(in_room) > kFreeSpaceClearance) ++result.free_space_points;
  });
  return result;
}

void describe(const char* name, const DynamicRun& r) {
  double largest_correction = 0;
  for (const auto& loop : r.run.loop_closures)
    largest_correction = std::max(largest_correction, loop.correction_m);
  std::printf(
      "%s: %zu of %zu frames tracked, ATE final %.3f cm, online %.3f cm; %zu loops (largest correction "
      "%.3f m); %zu keyframes, %zu map points, %zu in free space, %lu loops refused\n",
      name, r.run.trajectory.size(), r.run.results.size(), 100 * r.final_evaluation.ate_m.rmse,
      100 * r.online_evaluation.ate_m.rmse, r.run.loop_closures.size(), largest_correction,
      r.run.keyframes.size(), r.run.map->value.points.size(), r.free_space_points,
      static_cast<unsigned long>(r.run.counters.loops_refused));
}

TEST(DynamicScene, MoversCorruptNeitherPoseNorMapNorLoopClosure) {
  const DynamicRun still = runLoop(0);
  const DynamicRun moving = runLoop(3);
  describe("loop without movers", still);
  describe("loop with 3 movers", moving);

  for (const DynamicRun* r : {&still, &moving}) {
    ASSERT_EQ(r->run.results.size(), 600u);
    for (const auto& result : r->run.results)
      EXPECT_TRUE(result.pose_valid) << "frame " << result.sequence << ": " << result.reason;
    EXPECT_EQ(r->final_evaluation.matched_poses, 600u);
  }
  EXPECT_LE(still.final_evaluation.ate_m.rmse, 0.003);
  EXPECT_LE(moving.final_evaluation.ate_m.rmse, 0.015);
  for (const auto& loop : moving.run.loop_closures)
    EXPECT_LE(loop.correction_m, 0.05) << "loop " << loop.current.value << " <-> " << loop.loop.value;
  // Movers pass the camera for a third of the sequence; what they leave in the map must stay a tiny share of
  // it: a point on a mover is found only while the mover stands where it was seen, so the recent-landmark
  // culler's found ratio removes it during its probation.
  EXPECT_LE(static_cast<double>(moving.free_space_points),
            0.001 * static_cast<double>(moving.run.map->value.points.size()));
  EXPECT_EQ(moving.run.counters.loops_refused, 0u);
}

}  // namespace
}  // namespace modslam
