// Issue 17 on the synthetic loop flown twice (1200 frames, 600 a lap), sequentially (deterministic):
// - localisation: a map of the first half lap is loaded with localisation only, over frames it covers:
//   the first frame relocalises, every frame has a pose, the poses are in the map's frame (the first
//   session's alignment to the ground truth holds for them) and the map file is byte-identical afterwards;
// - multi-session: a second session loads that map and flies a whole lap starting on the side the first
//   never saw: lost there, it starts a new map, which a loop merges into the old one; at the end there is
//   one map, and both sessions' trajectories together are within 1.5 cm of the ground truth.
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "services/evaluation/trajectory_evaluation.hpp"
#include "services/maps/map_file.hpp"
#include "services/offline/dataset_runner.hpp"
#include "tests/support/synthetic_sequences.hpp"

namespace modslam {
namespace {

namespace fs = std::filesystem;
const fs::path kSource(MODSLAM_SOURCE_DIR);

std::string bytesOf(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

class MapSessions : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    directory_ = fs::temp_directory_path() / ("modslam_map_sessions_" + std::to_string(::getpid()));
    fs::create_directories(directory_);
    dataset_ = openDataset(testing::cachedSyntheticSequence("loop", 1200, false, 1.0, 0, 0, 2)).release();
    first_ = new DatasetRunResult(session(0, 300, nullptr, false, directory_ / "first.db"));
  }
  static void TearDownTestSuite() {
    delete first_;
    delete dataset_;
    fs::remove_all(directory_);
  }

  static DatasetRunResult session(std::size_t first_frame, std::size_t frames,
                                  std::shared_ptr<const SavedMap> map, bool localization,
                                  const fs::path& save) {
    Composition composition = Composition::load(kSource / "bringup/config/synthetic_rgbd.yaml");
    composition.raw("camera");
    DatasetRunOptions options;
    options.sequential = true;
    options.first_frame = first_frame;
    options.max_frames = frames;
    options.map = std::move(map);
    options.localization = localization;
    options.save_map_file = save;
    return runOnDataset(*dataset_, composition, builtinComponents(), dataset_->calibration(), options);
  }

  static inline fs::path directory_;
  static inline Dataset* dataset_ = nullptr;
  static inline DatasetRunResult* first_ = nullptr;
};

TEST_F(MapSessions, LocalisationInALoadedMapRelocalisesAtOnceAndChangesNoByte) {
  ASSERT_TRUE(first_->map_saved) << first_->map_save_error;
  const fs::path file = directory_ / "first.db";
  const std::string before = bytesOf(file);
  const auto map = std::make_shared<const SavedMap>(loadMap(file));
  const DatasetRunResult run = session(100, 200, map, true, {});
  ASSERT_EQ(run.results.size(), 200u);
  std::size_t first_pose = run.results.size();
  for (std::size_t i = 0; i < run.results.size(); ++i)
    if (run.results[i].pose_valid) {
      first_pose = std::min(first_pose, i);
    } else {
      ADD_FAILURE() << "frame " << run.results[i].sequence << " has no pose: " << run.results[i].reason;
    }
  EXPECT_LT(first_pose, 5u);
  EXPECT_EQ(run.results.front().state, TrackingState::kRelocalised);
  EXPECT_TRUE(run.mapping.empty()) << "localisation sent mapping " << run.mapping.size() << " keyframes";
  EXPECT_EQ(run.map->value.keyframes.size(), map->map.keyframes.size());
  EXPECT_EQ(bytesOf(file), before);

  EvaluationOptions in_map_frame;
  in_map_frame.fixed_alignment = alignmentOf(dataset_->groundTruth(), first_->final_trajectory, {});
  const double ate = evaluateTrajectory(dataset_->groundTruth(), run.trajectory, in_map_frame).ate_m.rmse;
  EXPECT_LT(ate, 0.01) << "ATE in the map's frame " << ate << " m";
}

TEST_F(MapSessions, ASessionStartingElsewhereStartsANewMapThatALoopMergesIntoTheOld) {
  ASSERT_TRUE(first_->map_saved) << first_->map_save_error;
  const auto map = std::make_shared<const SavedMap>(loadMap(directory_ / "first.db"));
  const fs::path second_file = directory_ / "second.db";
  const DatasetRunResult second = session(400, 600, map, false, second_file);
  ASSERT_TRUE(second.map_saved) << second.map_save_error;

  const auto started =
      std::find_if(second.results.begin(), second.results.end(),
                   [](const TrackingResult& r) { return r.reason.rfind("new map", 0) == 0; });
  ASSERT_NE(started, second.results.end()) << "no new map was started";
  EXPECT_GT(started->sequence, 400u) << "the first frames should have been lost (not in the old map)";
  std::size_t merges = 0;
  for (const LoopClosureReport& loop : second.loop_closures)
    merges += loop.merged_maps;
  EXPECT_GE(merges, 1u);
  EXPECT_EQ(second.counters.maps_started, 1u);  // as the status topic counts them
  EXPECT_EQ(second.counters.maps_merged, merges);
  const SavedMap saved = loadMap(second_file);
  EXPECT_EQ(mapCount(saved.map, saved.loop_edges), 1u);
  EXPECT_GT(saved.map.keyframes.size(), map->map.keyframes.size());

  Trajectory both = first_->final_trajectory;
  both.insert(both.end(), second.final_trajectory.begin(), second.final_trajectory.end());
  const auto evaluation = evaluateTrajectory(dataset_->groundTruth(), both, {});
  EXPECT_GE(evaluation.matched_poses, 850u);
  EXPECT_LT(evaluation.ate_m.rmse, 0.015) << "ATE of both sessions " << evaluation.ate_m.rmse << " m";
}

}  // namespace
}  // namespace modslam
