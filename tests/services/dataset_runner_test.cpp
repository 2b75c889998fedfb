// runOnDataset and modslam_run over a dataset with a truncated image (issue 14): the run stops cleanly at
// that frame, names the file and keeps the outputs of the frames before it, or, when asked, skips and counts
// the frame. And the feeding modes: paced waits for slow tracking instead of dropping and reports how late
// the reader ran; realtime drops and counts what tracking cannot keep up with.
#include "services/offline/dataset_runner.hpp"

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <sys/wait.h>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "components/component_catalogue.hpp"
#include "components/tracking/pose_optimizer.hpp"
#include "services/datasets/dataset_files.hpp"
#include "tests/services/dataset_test_support.hpp"
#include "tests/support/synthetic_sequences.hpp"

namespace modslam {
namespace {

namespace fs = std::filesystem;
using dataset_test::TempDirectory;

const fs::path kSource(MODSLAM_SOURCE_DIR);
constexpr std::size_t kFrames = 45;     // the first 45 frames of the 600-frame loop (shared with other tests)
constexpr std::size_t kTruncated = 20;  // the frame whose depth image is cut short

std::string readFile(const fs::path& path) {
  std::ifstream file(path);
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

nlohmann::json readJson(const fs::path& path) {
  nlohmann::json j;
  std::ifstream(path) >> j;
  return j;
}

// A copy of the cached synthetic sequence whose frame kTruncated has its depth PNG cut to 500 bytes, as a
// copy interrupted mid-file leaves it. Returns that file.
fs::path copyWithATruncatedDepthImage(const fs::path& copy) {
  const fs::path source = testing::cachedSyntheticSequence("loop", 600, false, 1.0, kFrames);
  fs::copy(source, copy, fs::copy_options::recursive);
  // Synthetic sequences list one depth image per frame, in frame order.
  const auto lines = dataset_files::readTextLines(copy / "depth.txt", "depth index");
  const fs::path depth = copy / dataset_files::splitFields(lines.at(kTruncated).text).at(1);
  fs::resize_file(depth, 500);
  return depth;
}

DatasetRunResult run(const Dataset& dataset, const DatasetRunOptions& options,
                     const ComponentRegistry& registry = builtinComponents(),
                     const fs::path& config = kSource / "bringup/config/synthetic_rgbd.yaml") {
  Composition composition = Composition::load(config);
  composition.raw("camera");
  return runOnDataset(dataset, composition, registry, dataset.calibration(), options);
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// The threaded pipeline (default, paced) meets the unreadable frame while its threads run: it must stop and
// join them, not abort.
TEST(DatasetRunner, AnUnreadableFrameStopsTheRunThereAndNamesTheFile) {
  TempDirectory dir;
  const fs::path truncated = copyWithATruncatedDepthImage(dir.path() / "sequence");
  const auto dataset = openDataset(dir.path() / "sequence");
  const DatasetRunResult result = run(*dataset, DatasetRunOptions{});
  ASSERT_TRUE(result.stopped_at.has_value());
  EXPECT_EQ(result.stopped_at->index, kTruncated);
  EXPECT_DOUBLE_EQ(result.stopped_at->stamp, dataset->stamp(kTruncated));
  EXPECT_TRUE(contains(result.stopped_at->error, truncated.string())) << result.stopped_at->error;
  EXPECT_TRUE(result.skipped.empty());
  // Every frame before it was submitted and tracked (paced: the queue blocks, nothing is dropped).
  EXPECT_EQ(result.frames_submitted, kTruncated);
  ASSERT_EQ(result.results.size(), kTruncated);
  for (std::size_t i = 0; i < kTruncated; ++i)
    EXPECT_EQ(result.results[i].sequence, i);
  EXPECT_GT(result.trajectory.size(), kTruncated / 2);

  writeRunOutputs(result, dir.path() / "out");
  const nlohmann::json timings = readJson(dir.path() / "out/timings.json");
  EXPECT_EQ(timings["stopped_at"]["index"].get<std::size_t>(), kTruncated);
  EXPECT_TRUE(contains(timings["stopped_at"]["error"].get<std::string>(), truncated.string()));
  EXPECT_EQ(timings["frames_submitted"].get<std::size_t>(), kTruncated);
  EXPECT_EQ(timings["frames_in_range"].get<std::size_t>(), kFrames);
}

TEST(DatasetRunner, WithSkipEveryOtherFrameIsProcessedAndTheSkipCounted) {
  TempDirectory dir;
  const fs::path truncated = copyWithATruncatedDepthImage(dir.path() / "sequence");
  const auto dataset = openDataset(dir.path() / "sequence");
  DatasetRunOptions options;
  options.unreadable = UnreadableFramePolicy::kSkip;
  const DatasetRunResult result = run(*dataset, options);
  EXPECT_FALSE(result.stopped_at.has_value());
  ASSERT_EQ(result.skipped.size(), 1u);
  EXPECT_EQ(result.skipped[0].index, kTruncated);
  EXPECT_TRUE(contains(result.skipped[0].error, truncated.string())) << result.skipped[0].error;
  EXPECT_EQ(result.frames_submitted, kFrames - 1);
  ASSERT_EQ(result.results.size(), kFrames - 1);
  for (const auto& r : result.results)
    EXPECT_NE(r.sequence, kTruncated);
  // A one-frame gap does not lose tracking on this slow trajectory.
  EXPECT_TRUE(result.results[kTruncated].pose_valid) << result.results[kTruncated].reason;

  writeRunOutputs(result, dir.path() / "out");
  const nlohmann::json timings = readJson(dir.path() / "out/timings.json");
  EXPECT_EQ(timings["frames_skipped"].get<std::size_t>(), 1u);
  EXPECT_EQ(timings["skipped"][0]["index"].get<std::size_t>(), kTruncated);
  EXPECT_TRUE(timings["stopped_at"].is_null());
}

// The binary as a user runs it: exit status, what it prints and what it leaves behind.
class ModslamRun : public ::testing::Test {
 protected:
  void SetUp() override { truncated_ = copyWithATruncatedDepthImage(dir_.path() / "sequence"); }

  // Exit status of modslam_run over the copy into OUT = dir/<out>; stdout and stderr go to files there.
  int runTool(const std::string& out, const std::string& options) {
    const fs::path folder = dir_.path() / out;
    fs::create_directories(folder);
    const std::string command = std::string(MODSLAM_BINARY_DIR "/bin/modslam_run --config ") +
                                (kSource / "bringup/config/synthetic_rgbd.yaml").string() + " --dataset " +
                                (dir_.path() / "sequence").string() + " --out " + folder.string() + " " +
                                options + " --log-level warn > " + (folder / "stdout.txt").string() + " 2> " +
                                (folder / "stderr.txt").string();
    const int status = std::system(command.c_str());
    EXPECT_FALSE(WIFSIGNALED(status)) << "modslam_run was killed by signal " << WTERMSIG(status);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }

  TempDirectory dir_;
  fs::path truncated_;
};

TEST_F(ModslamRun, StopsAtTheUnreadableFrameWritesTheOutputsAndFails) {
  EXPECT_EQ(runTool("stop", ""), 1);
  const fs::path out = dir_.path() / "stop";
  const std::string errors = readFile(out / "stderr.txt");
  EXPECT_TRUE(contains(errors, truncated_.string())) << errors;
  EXPECT_TRUE(contains(errors, "stopped at frame 20")) << errors;
  const nlohmann::json timings = readJson(out / "timings.json");
  EXPECT_EQ(timings["mode"], "paced");
  EXPECT_EQ(timings["frames_submitted"].get<std::size_t>(), kTruncated);
  EXPECT_EQ(timings["frames"].size(), kTruncated);
  const Trajectory trajectory = readTumTrajectory(out / "final_trajectory.txt");
  EXPECT_GT(trajectory.size(), kTruncated / 2);
  EXPECT_LT(trajectory.back().stamp,
            readTumTrajectory(dir_.path() / "sequence/groundtruth.txt")[kTruncated].stamp);
  const nlohmann::json evaluation = readJson(out / "evaluation.json");
  EXPECT_EQ(evaluation["mode"], "paced");
  EXPECT_EQ(evaluation["matched_poses"].get<std::size_t>(), trajectory.size());
}

TEST_F(ModslamRun, WithSkipUnreadableSkipsCountsAndSucceeds) {
  EXPECT_EQ(runTool("skip", "--skip-unreadable --unpaced"), 0);
  const fs::path out = dir_.path() / "skip";
  const std::string errors = readFile(out / "stderr.txt");
  EXPECT_TRUE(contains(errors, truncated_.string())) << errors;
  const std::string printed = readFile(out / "stdout.txt");
  EXPECT_TRUE(contains(printed, "1 unreadable frames skipped")) << printed;
  EXPECT_TRUE(contains(printed, "mapping and loop closing may see fewer keyframes")) << printed;
  const nlohmann::json timings = readJson(out / "timings.json");
  EXPECT_EQ(timings["mode"], "unpaced");
  EXPECT_EQ(timings["frames_skipped"].get<std::size_t>(), 1u);
  EXPECT_EQ(timings["frames"].size(), kFrames - 1);
}

// A pose optimiser that takes at least `sleep_ms` per call, so that tracking is slower than the recorded
// 30 Hz however fast the machine is.
class SlowPoseOptimizer : public XComponent<PoseOptimizationInput> {
 public:
  explicit SlowPoseOptimizer(Parameters& p)
      : optimizer_(p), sleep_(std::chrono::milliseconds(p.get<int>("sleep_ms", 0))) {}
  SamplePoseEstimate estimate(const PoseOptimizationInput& input) override {
    std::this_thread::sleep_for(sleep_);
    return optimizer_.estimate(input);
  }

 private:
  PoseOptimizer optimizer_;
  std::chrono::milliseconds sleep_;
};

const ComponentRegistry& slowTracking() {
  static const ComponentRegistry registry = [] {
    ComponentRegistry r;
    registerBuiltinComponents(r);
    r.add<XComponent<PoseOptimizationInput>>(
        "slow_pose_optimizer", "ceres_pose_optimizer that sleeps first (tests)",
        [](Parameters& p) -> std::unique_ptr<XComponent<PoseOptimizationInput>> {
          return std::make_unique<SlowPoseOptimizer>(p);
        });
    return r;
  }();
  return registry;
}

class SlowTracking : public ::testing::Test {
 protected:
  void SetUp() override {
    std::ofstream(dir_.path() / "slow.yaml")
        << "extends: " << (kSource / "bringup/config/synthetic_rgbd.yaml").string() << "\n"
        << "features:\n  pose: {component: slow_pose_optimizer, params: {sleep_ms: 100}}\n";
  }
  DatasetRunResult runSlow(Pacing pacing) {
    DatasetRunOptions options;
    options.pacing = pacing;
    options.max_frames = kFramesFed;
    return run(*dataset_, options, slowTracking(), dir_.path() / "slow.yaml");
  }

  // One second at 30 Hz; the pose optimiser runs at least once per tracked frame, so tracking takes at least
  // 100 ms per frame and at most about 15 frames get through a live queue of 4 (measured: 10).
  static constexpr std::size_t kFramesFed = 30;
  TempDirectory dir_;
  std::unique_ptr<Dataset> dataset_ =
      openDataset(testing::cachedSyntheticSequence("loop", 600, false, 1.0, kFrames));
};

TEST_F(SlowTracking, PacedWaitsForTrackingTracksEveryFrameAndReportsHowLateTheReaderRan) {
  const DatasetRunResult result = runSlow(Pacing::kPaced);
  EXPECT_EQ(result.mode, "paced");
  EXPECT_EQ(result.results.size(), kFramesFed);
  EXPECT_EQ(result.counters.input.dropped, 0u);
  // The reader was held up on most frames, by up to seconds; all of it is in the report.
  EXPECT_EQ(result.lateness_ms.count, kFramesFed);
  EXPECT_GT(result.late_frames, kFramesFed / 2);
  EXPECT_GT(result.lateness_ms.max, 50);
  EXPECT_GT(result.wall_seconds, 0.1 * kFramesFed);
  const nlohmann::json timings = timingsJson(result);
  EXPECT_EQ(timings["reader"]["late_frames"].get<std::size_t>(), result.late_frames);
  EXPECT_DOUBLE_EQ(timings["reader"]["lateness_ms"]["max_ms"].get<double>(), result.lateness_ms.max);
}

TEST_F(SlowTracking, RealtimeDropsWhatTrackingCannotKeepUpWithAndCountsIt) {
  const DatasetRunResult result = runSlow(Pacing::kRealtime);
  EXPECT_EQ(result.mode, "realtime");
  EXPECT_EQ(result.frames_submitted, kFramesFed);
  EXPECT_GT(result.counters.input.dropped, kFramesFed / 3);
  // Every frame is accounted for: tracked, or dropped by the live queue.
  EXPECT_EQ(result.results.size() + result.counters.input.dropped, kFramesFed);
}

// With tracking fast enough, paced takes the recording's time and unpaced and sequential have no schedule.
TEST(DatasetRunner, PacedTakesTheRecordedTimeAndOnlyScheduledModesReportLateness) {
  const auto dataset = openDataset(testing::cachedSyntheticSequence("loop", 600, false, 1.0, kFrames));
  DatasetRunOptions options;
  options.max_frames = 30;
  const DatasetRunResult paced = run(*dataset, options);
  EXPECT_EQ(paced.results.size(), 30u);
  EXPECT_NEAR(paced.recorded_seconds, dataset->stamp(29) - dataset->stamp(0), 1e-9);
  EXPECT_GE(paced.wall_seconds, paced.recorded_seconds);
  EXPECT_EQ(paced.lateness_ms.count, 30u);
  options.pacing = Pacing::kUnpaced;
  const DatasetRunResult unpaced = run(*dataset, options);
  EXPECT_EQ(unpaced.mode, "unpaced");
  EXPECT_EQ(unpaced.results.size(), 30u);
  EXPECT_EQ(unpaced.lateness_ms.count, 0u);
  EXPECT_FALSE(timingsJson(unpaced).contains("reader"));
  options.sequential = true;
  const DatasetRunResult sequential = run(*dataset, options);
  EXPECT_EQ(sequential.mode, "sequential");
  EXPECT_EQ(sequential.results.size(), 30u);
  EXPECT_EQ(timingsJson(sequential)["mode"], "sequential");
}

TEST(Pacing, NamesRoundTripAndAnUnknownOneIsRejected) {
  for (const Pacing pacing : {Pacing::kPaced, Pacing::kRealtime, Pacing::kUnpaced})
    EXPECT_EQ(parsePacing(pacingName(pacing)), pacing);
  EXPECT_THROW(parsePacing("fast"), std::invalid_argument);
}

}  // namespace
}  // namespace modslam
