// Acceptance of the mapping group (issue 5): the same composition run with local mapping and as its own
// tracking-only baseline (keyframe insertion only) on noisy synthetic sequences with exact ground truth;
// map growth while hovering over one view; and the real 7-Scenes clip when it is present.
#include <filesystem>

#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "services/evaluation/trajectory_evaluation.hpp"
#include "services/offline/dataset_runner.hpp"
#include "tests/support/synthetic_sequences.hpp"

namespace modslam {
namespace {

const std::filesystem::path kSource(MODSLAM_SOURCE_DIR);

struct MappedRun {
  DatasetRunResult run;
  double ate_m = 0;
};

// Sequential: mapping finishes every keyframe (fusion, BA, culling) before the next frame, so the figures do
// not depend on how busy the machine is.
MappedRun runSequential(const Dataset& dataset, const std::filesystem::path& config, bool insertion_only) {
  Composition composition = Composition::load(config);
  composition.raw("camera");
  DatasetRunOptions options;
  options.sequential = true;
  options.insertion_only_mapping = insertion_only;
  options.without_loop_closing = true;  // what mapping adds; tests/slow/loop_closing_test.cpp covers the rest
  MappedRun mapped{runOnDataset(dataset, composition, builtinComponents(), dataset.calibration(), options)};
  const auto evaluation =
      evaluateTrajectory(dataset.groundTruth(), mapped.run.trajectory, EvaluationOptions{});
  EXPECT_EQ(evaluation.matched_poses, dataset.size());
  mapped.ate_m = evaluation.ate_m.rmse;
  return mapped;
}

// Every keyframe slot names a landmark that lists the keyframe as an observer and vice versa, and every
// covisibility edge has its mirror: the invariants the store's edits must keep.
void expectConsistentMap(const KeyframeMap& map) {
  std::size_t observations = 0;
  map.points.forEach([&](const std::shared_ptr<const MapPoint>& point) {
    ASSERT_FALSE(point->observations.empty()) << "landmark " << point->landmark.id.value;
    for (const C5LandmarkSample& o : point->observations) {
      const Keyframe* keyframe = map.keyframes.find(o.sample);
      ASSERT_NE(keyframe, nullptr) << "landmark " << o.landmark.value << " seen by missing "
                                   << o.sample.value;
      ASSERT_EQ((*keyframe->landmarks)[o.feature], point->landmark.id);
      ++observations;
    }
  });
  std::size_t slots = 0;
  map.keyframes.forEach([&](const std::shared_ptr<const Keyframe>& keyframe) {
    for (const LandmarkId id : *keyframe->landmarks)
      slots += id.valid();
    for (const CovisibleKeyframe& edge : keyframe->covisible) {
      const Keyframe* other = map.keyframes.find(edge.id);
      ASSERT_NE(other, nullptr);
      EXPECT_TRUE(std::any_of(other->covisible.begin(), other->covisible.end(),
                              [&](const CovisibleKeyframe& e) { return e.id == keyframe->sample.id; }));
    }
  });
  EXPECT_EQ(slots, observations);
}

class MappingAccuracy : public ::testing::TestWithParam<const char*> {};

// Noise level 3: three times the Kinect-like depth and pixel noise of the default sequences. At level 1 the
// loop's tracking-only ATE (0.25 cm) is already at the floor set by unrefined FAST keypoint positions, and
// mapping leaves it there (0.27 cm; RPE improves by 18%); figure8 improves at both levels.
constexpr double kNoiseLevel = 3.0;

TEST_P(MappingAccuracy, LocalMappingCutsTheAteByAtLeastThirtyPercent) {
  const auto dataset = openDataset(testing::cachedSyntheticSequence(GetParam(), 600, false, kNoiseLevel));
  const auto config = kSource / "bringup/config/synthetic_rgbd.yaml";
  const MappedRun tracking_only = runSequential(*dataset, config, true);
  const MappedRun mapped = runSequential(*dataset, config, false);
  std::printf(
      "%s rgbd, noise 3: ATE %.3f cm tracking only (%zu keyframes), %.3f cm with mapping (%zu keyframes, %zu "
      "map points)\n",
      GetParam(), 100 * tracking_only.ate_m, tracking_only.run.keyframes.size(), 100 * mapped.ate_m,
      mapped.run.keyframes.size(), mapped.run.map->value.points.size());
  ::testing::Test::RecordProperty("ate_tracking_only_cm", std::to_string(100 * tracking_only.ate_m));
  ::testing::Test::RecordProperty("ate_mapping_cm", std::to_string(100 * mapped.ate_m));
  EXPECT_LE(mapped.ate_m, 0.7 * tracking_only.ate_m);
  for (const auto& r : mapped.run.results)
    EXPECT_TRUE(r.pose_valid) << "frame " << r.sequence << ": " << r.reason;
  expectConsistentMap(mapped.run.map->value);
}

INSTANTIATE_TEST_SUITE_P(Synthetic, MappingAccuracy, ::testing::Values("loop", "figure8"),
                         [](const auto& info) { return std::string(info.param); });

// 300 frames of handheld hovering over one view: the map must not grow with time spent there.
TEST(MapGrowth, HoveringOverOneViewAddsFewerThanTenKeyframes) {
  const auto dataset = openDataset(testing::cachedSyntheticSequence("shake", 300, false));
  const MappedRun mapped = runSequential(*dataset, kSource / "bringup/config/synthetic_rgbd.yaml", false);
  std::printf("hover: %llu keyframes inserted, %zu in the map, %zu map points, ATE %.3f cm\n",
              static_cast<unsigned long long>(mapped.run.counters.keyframes_inserted),
              mapped.run.keyframes.size(), mapped.run.map->value.points.size(), 100 * mapped.ate_m);
  EXPECT_LT(mapped.run.keyframes.size(), 10u);
  EXPECT_LT(mapped.run.counters.keyframes_inserted, 10u);
  expectConsistentMap(mapped.run.map->value);
}

// Real Kinect data; the original ORB-SLAM2 gets 4.7 cm here. Sequential, because fed as fast as the
// threads go, a busy mapper rightly receives fewer keyframes, and how many depends on the machine's load;
// bench/mapping_latency.sh measures the threaded service at the camera's rate.
TEST(MappingAccuracyReal, SevenScenesWithinFourAndAHalfCentimetres) {
  const std::filesystem::path root = std::filesystem::path(MODSLAM_SHARED_DATA_DIR) / "7scenes_tsdf1000";
  if (!std::filesystem::exists(root))
    GTEST_SKIP() << "shared data set 7scenes_tsdf1000 not found at " << root << "; skipping";
  const auto dataset = openDataset(root, kSource / "bringup/calibration/7scenes.yaml");
  Composition composition = Composition::load(kSource / "bringup/config/7scenes.yaml");
  composition.raw("camera");
  DatasetRunOptions options;
  options.sequential = true;
  options.without_loop_closing = true;
  const DatasetRunResult run =
      runOnDataset(*dataset, composition, builtinComponents(), dataset->calibration(), options);
  ASSERT_EQ(run.results.size(), dataset->size());
  for (const auto& r : run.results)
    EXPECT_TRUE(r.pose_valid) << "frame " << r.sequence << ": " << r.reason;
  const auto evaluation = evaluateTrajectory(dataset->groundTruth(), run.trajectory, EvaluationOptions{});
  std::printf("7scenes_tsdf1000 with mapping: ATE %.3f cm, %zu keyframes, %zu map points\n",
              100 * evaluation.ate_m.rmse, run.keyframes.size(), run.map->value.points.size());
  ::testing::Test::RecordProperty("ate_rmse_cm", std::to_string(100 * evaluation.ate_m.rmse));
  EXPECT_LE(evaluation.ate_m.rmse, 0.045);
  expectConsistentMap(run.map->value);
}

}  // namespace
}  // namespace modslam
