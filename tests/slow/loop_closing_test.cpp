// Acceptance of the loop-closing group (issue 6) on synthetic sequences with exact ground truth: a loop with
// injected odometry drift is detected when the start is revisited and closed; sequences that never revisit
// a place close no loop; a blackout at a revisited place is recovered by relocalisation; a trained
// vocabulary and the incremental one find the same loop.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "components/tracking/pose_optimizer.hpp"
#include "services/evaluation/trajectory_evaluation.hpp"
#include "services/offline/dataset_runner.hpp"
#include "tests/support/synthetic_sequences.hpp"

namespace modslam {
namespace {

const std::filesystem::path kSource(MODSLAM_SOURCE_DIR);
const std::filesystem::path kWork = std::filesystem::path(MODSLAM_BINARY_DIR) / "loop_closing_test";

// Odometry drift, injected where a real tracker's comes from: every pose the tracking group's pose
// optimiser returns is turned by a small yaw about the camera's vertical axis, so each keyframe and the
// landmarks it creates are built slightly rotated and the trajectory's heading drifts as the map is
// handed on. Swapped in through the composition like any other X component.
class DriftingPoseOptimizer : public XComponent<PoseOptimizationInput> {
 public:
  DriftingPoseOptimizer(Parameters& p)
      : optimizer_(p),
        bias_(so3Exp(Eigen::Vector3d(0, p.get<double>("yaw_deg_per_frame", 0.0) * M_PI / 180, 0)),
              Eigen::Vector3d::Zero()) {}
  SamplePoseEstimate estimate(const PoseOptimizationInput& input) override {
    SamplePoseEstimate estimate = optimizer_.estimate(input);
    if (estimate.valid) estimate.T_world_camera.pose = estimate.T_world_camera.pose * bias_;
    return estimate;
  }

 private:
  PoseOptimizer optimizer_;
  SE3 bias_;
};

const ComponentRegistry& testComponents() {
  static const ComponentRegistry registry = [] {
    ComponentRegistry r;
    registerBuiltinComponents(r);
    r.add<XComponent<PoseOptimizationInput>>(
        "drifting_pose_optimizer", "ceres_pose_optimizer whose every pose is turned by a small yaw (tests)",
        [](Parameters& p) -> std::unique_ptr<XComponent<PoseOptimizationInput>> {
          return std::make_unique<DriftingPoseOptimizer>(p);
        });
    return r;
  }();
  return registry;
}

// The synthetic RGB-D composition with `extra` YAML merged over it.
std::filesystem::path composition(const std::string& name, const std::string& extra) {
  std::filesystem::create_directories(kWork);
  const auto path = kWork / (name + ".yaml");
  std::ofstream(path) << "extends: " << (kSource / "bringup/config/synthetic_rgbd.yaml").string() << "\n"
                      << extra;
  return path;
}

const char* kDrift =
    "features:\n"
    "  pose: {component: drifting_pose_optimizer, params: {rounds: 4, iterations_per_round: 10, "
    "yaw_deg_per_frame: 0.15}}\n";

struct SlamRun {
  DatasetRunResult run;
  double ate_m = 0;  // of the final trajectory (through the final map)
};

SlamRun runSequential(const Dataset& dataset, const std::filesystem::path& config,
                      bool insertion_only = false, bool without_loop_closing = false,
                      std::function<void(std::size_t, SensorFrame&)> modify_frame = {}) {
  Composition c = Composition::load(config);
  c.raw("camera");
  DatasetRunOptions options;
  options.sequential = true;
  options.insertion_only_mapping = insertion_only;
  options.without_loop_closing = without_loop_closing;
  options.modify_frame = std::move(modify_frame);
  SlamRun r{runOnDataset(dataset, c, testComponents(), dataset.calibration(), options)};
  if (!dataset.groundTruth().empty() && r.run.final_trajectory.size() > 10)
    r.ate_m =
        evaluateTrajectory(dataset.groundTruth(), r.run.final_trajectory, EvaluationOptions{}).ate_m.rmse;
  return r;
}

void printLoops(const char* what, const SlamRun& r) {
  std::printf("%s: ATE %.2f cm, %zu loops\n", what, 100 * r.ate_m, r.run.loop_closures.size());
  for (const auto& l : r.run.loop_closures)
    std::printf("  keyframe %llu <-> %llu at %.2f s: %d inliers, moved %.3f m / %.2f deg, %.1f ms\n",
                static_cast<unsigned long long>(l.current.value),
                static_cast<unsigned long long>(l.loop.value), l.stamp, l.inliers, l.correction_m,
                l.correction_deg, l.total_ms);
}

// The loop is closed when the start is seen again, in the last tenth of the sequence, against one of the
// first keyframes.
void expectTheRevisitClosed(const SlamRun& r, const Dataset& dataset) {
  ASSERT_FALSE(r.run.loop_closures.empty()) << "the loop was not closed";
  const auto& first = r.run.loop_closures.front();
  EXPECT_GT(first.stamp, 0.85 * dataset.stamp(dataset.size() - 1));
  EXPECT_LT(first.loop.value, 10u) << "the loop keyframe is one of the first";
}

TEST(LoopClosing, ADriftedLoopIsClosedWhenTheStartIsRevisited) {
  const auto dataset = openDataset(testing::cachedSyntheticSequence("loop", 600, false));
  const auto config = composition("drift", kDrift);
  const SlamRun tracking_only = runSequential(*dataset, config, true, true);
  const SlamRun tracking_and_loops = runSequential(*dataset, config, true, false);
  const SlamRun mapping_only = runSequential(*dataset, config, false, true);
  const SlamRun slam = runSequential(*dataset, config);
  printLoops("tracking only", tracking_only);
  printLoops("tracking and loop closing (mapping inserts only)", tracking_and_loops);
  printLoops("tracking and mapping, no loop closing", mapping_only);
  printLoops("tracking, mapping and loop closing", slam);
  ::testing::Test::RecordProperty("ate_tracking_only_cm", std::to_string(100 * tracking_only.ate_m));
  ::testing::Test::RecordProperty("ate_tracking_and_loops_cm",
                                  std::to_string(100 * tracking_and_loops.ate_m));
  ::testing::Test::RecordProperty("ate_mapping_only_cm", std::to_string(100 * mapping_only.ate_m));
  ::testing::Test::RecordProperty("ate_cm", std::to_string(100 * slam.ate_m));
  EXPECT_GE(tracking_only.ate_m, 0.05) << "the injected drift is too small to test loop closing";
  EXPECT_TRUE(tracking_only.run.loop_closures.empty());
  // Loop closing alone must remove the drift tracking leaves in the map...
  expectTheRevisitClosed(tracking_and_loops, *dataset);
  EXPECT_LE(tracking_and_loops.ate_m, 0.015);
  // ... and the whole composition too.
  expectTheRevisitClosed(slam, *dataset);
  EXPECT_LE(slam.ate_m, 0.015);
}

// A place is never revisited on the line: whatever looks alike along it must fail verification.
TEST(LoopClosing, NoLoopOnASequenceThatNeverRevisits) {
  const auto dataset = openDataset(testing::cachedSyntheticSequence("line", 600, false));
  const SlamRun slam = runSequential(*dataset, kSource / "bringup/config/synthetic_rgbd.yaml");
  printLoops("line", slam);
  EXPECT_GT(slam.run.place_recognition.size(), 20u) << "place recognition did not run";
  EXPECT_TRUE(slam.run.loop_closures.empty());
}

// The clip is 95 frames (3 s), so the map holds only a few keyframes: loop detection is allowed from the
// start (min_map_keyframes 0) so that every keyframe is looked up.
TEST(LoopClosingReal, NoLoopOnTheEuRoCMicroClip) {
  const std::filesystem::path root = std::filesystem::path(MODSLAM_SHARED_DATA_DIR) / "euroc_v101_micro";
  if (!std::filesystem::exists(root))
    GTEST_SKIP() << "shared data set euroc_v101_micro not found at " << root << "; skipping";
  const auto dataset = openDataset(root);
  std::filesystem::create_directories(kWork);
  const auto config = kWork / "euroc_every_keyframe.yaml";
  std::ofstream(config) << "extends: " << (kSource / "bringup/config/euroc.yaml").string()
                        << "\nloop_closing:\n  settings: {min_map_keyframes: 0}\n";
  const SlamRun slam = runSequential(*dataset, config);
  printLoops("EuRoC V1_01 micro", slam);
  std::printf("  %zu keyframes looked up\n", slam.run.place_recognition.size());
  EXPECT_GE(slam.run.place_recognition.size(), 2u) << "place recognition did not run";
  EXPECT_TRUE(slam.run.loop_closures.empty());
}

// 30 black frames while the camera comes back to where it started: tracking is lost, and the first usable
// frame is at a place the map saw 18 s earlier, far from the last tracked pose.
TEST(Relocalisation, BackWithinFiveFramesAfterABlackoutAtARevisitedPlace) {
  const auto dataset = openDataset(testing::cachedSyntheticSequence("loop", 600, false));
  constexpr std::size_t kFirstBlack = 540, kBlackFrames = 30;
  const SlamRun slam = runSequential(*dataset, kSource / "bringup/config/synthetic_rgbd.yaml", false, false,
                                     [](std::size_t i, SensorFrame& f) {
                                       if (i >= kFirstBlack && i < kFirstBlack + kBlackFrames)
                                         std::get<RgbdFrame>(f).color.setTo(cv::Scalar::all(0));
                                     });
  ASSERT_EQ(slam.run.results.size(), dataset->size());
  std::size_t back = slam.run.results.size();
  for (std::size_t i = kFirstBlack + kBlackFrames; i < slam.run.results.size(); ++i)
    if (slam.run.results[i].pose_valid) {
      back = i;
      break;
    }
  const std::size_t waited = back - (kFirstBlack + kBlackFrames);
  std::printf("blackout of %zu frames: pose again %zu frames after it (state %s)\n", kBlackFrames, waited,
              back < slam.run.results.size() ? trackingStateName(slam.run.results[back].state) : "-");
  ::testing::Test::RecordProperty("frames_to_relocalise", std::to_string(waited));
  EXPECT_LT(waited, 5u);
  for (std::size_t i = kFirstBlack; i < kFirstBlack + kBlackFrames; ++i)
    EXPECT_FALSE(slam.run.results[i].pose_valid) << "frame " << i << " is black";
  // The recovered poses are right, not merely present.
  const auto evaluation =
      evaluateTrajectory(dataset->groundTruth(), slam.run.final_trajectory, EvaluationOptions{});
  EXPECT_LT(evaluation.ate_m.max, 0.03);
}

// A vocabulary trained (modslam_vocab) on another sequence of the room finds the loop the incremental one
// finds: the same revisit, against the same early keyframes.
TEST(LoopClosing, ATrainedVocabularyFindsTheLoopTheIncrementalOneFinds) {
  const auto training = testing::cachedSyntheticSequence("figure8", 600, false);
  const auto vocabulary = kWork / "figure8_k10_l4.txt";
  std::filesystem::create_directories(kWork);
  const std::string train = (std::filesystem::path(MODSLAM_BINARY_DIR) / "bin/modslam_vocab").string() +
                            " train --k 10 --levels 4 --images " + (training / "rgb").string() + " --out " +
                            vocabulary.string() + " > " + (kWork / "train.log").string();
  ASSERT_EQ(std::system(train.c_str()), 0) << train;

  const auto dataset = openDataset(testing::cachedSyntheticSequence("loop", 600, false));
  const SlamRun incremental = runSequential(*dataset, composition("drift", kDrift), true, false);
  const SlamRun trained = runSequential(
      *dataset,
      composition("drift_trained",
                  std::string(kDrift) +
                      "loop_closing:\n  vocabulary: {component: dbow2_vocabulary, params: {file: " +
                      vocabulary.string() + "}}\n"),
      true, false);
  printLoops("incremental vocabulary", incremental);
  printLoops("trained vocabulary", trained);
  expectTheRevisitClosed(incremental, *dataset);
  expectTheRevisitClosed(trained, *dataset);
  ASSERT_EQ(trained.run.loop_closures.size(), incremental.run.loop_closures.size());
  for (std::size_t l = 0; l < trained.run.loop_closures.size(); ++l) {
    const auto& a = incremental.run.loop_closures[l];
    const auto& b = trained.run.loop_closures[l];
    EXPECT_NEAR(double(a.current.value), double(b.current.value), 3.0) << "loop " << l;
    EXPECT_NEAR(double(a.loop.value), double(b.loop.value), 3.0) << "loop " << l;
  }
}

// A composition naming a broken vocabulary file fails at start-up with a message naming the file.
TEST(LoopClosing, ACorruptedVocabularyIsRejectedAtStartUp) {
  std::filesystem::create_directories(kWork);
  const auto broken = kWork / "broken_vocabulary.txt";
  std::ofstream(broken) << "10 6 0 0\n0 0 12 200 garbage\n";
  const auto config = composition(
      "broken_vocabulary", "loop_closing:\n  vocabulary: {component: dbow2_vocabulary, params: {file: " +
                               broken.string() + "}}\n");
  const auto dataset = openDataset(testing::cachedSyntheticSequence("loop", 600, false));
  try {
    runSequential(*dataset, config);
    FAIL() << "a broken vocabulary was accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find(broken.string()), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace modslam
