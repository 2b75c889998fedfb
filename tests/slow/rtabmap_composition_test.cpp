// The RTAB-Map-style composition end to end on the synthetic 600-frame loop (synthetic_rgbd_rtabmap.yaml):
// every frame gets a pose from odometry, the Bayes filter detects the return to the start and the verified
// loop closes through the pose graph, the final trajectory is within 1 cm, and the long-term memory file is
// a real SQLite database; with an external odometry instead of visual odometry, loop closure removes its
// drift. Sequential, so the figures do not depend on the machine's load.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <string>

#include <gtest/gtest.h>
#include <sqlite3.h>

#include "components/component_catalogue.hpp"
#include "services/evaluation/trajectory_evaluation.hpp"
#include "services/offline/dataset_runner.hpp"
#include "services/synthetic/drifting_odometry.hpp"
#include "tests/support/synthetic_sequences.hpp"

namespace modslam {
namespace {

const std::filesystem::path kRtabmapConfig =
    std::filesystem::path(MODSLAM_SOURCE_DIR) / "bringup/config/synthetic_rgbd_rtabmap.yaml";

Composition rtabmapComposition(const std::filesystem::path& config = kRtabmapConfig) {
  Composition composition = Composition::load(config);
  composition.raw("camera");
  return composition;
}

std::size_t countRows(const std::filesystem::path& file, const char* table) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(file.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* statement = nullptr;
  const std::string sql = std::string("SELECT COUNT(*) FROM ") + table;
  std::size_t rows = 0;
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &statement, nullptr) == SQLITE_OK &&
      sqlite3_step(statement) == SQLITE_ROW)
    rows = static_cast<std::size_t>(sqlite3_column_int64(statement, 0));
  sqlite3_finalize(statement);
  sqlite3_close(db);
  return rows;
}

// The composition over the whole dataset, sequentially, with its long-term memory in `database` (removed
// first); every frame must get a pose.
DatasetRunResult runSequentially(const Dataset& dataset, Composition& composition,
                                 const std::filesystem::path& database,
                                 std::shared_ptr<const OdometryStream> external_odometry = nullptr) {
  DatasetRunOptions options;
  options.sequential = true;
  options.external_odometry = std::move(external_odometry);
  std::filesystem::remove(database);
  options.long_term_memory_file = database.string();
  DatasetRunResult run =
      runOnDataset(dataset, composition, builtinComponents(), dataset.calibration(), options);
  EXPECT_EQ(run.results.size(), dataset.size());
  for (const TrackingResult& r : run.results)
    EXPECT_TRUE(r.pose_valid) << "frame " << r.sequence << ": " << r.reason;
  return run;
}

TEST(RtabmapComposition, SyntheticLoopEveryFramePosedLoopClosedWithinOneCentimetre) {
  const auto dataset = openDataset(testing::cachedSyntheticSequence("loop", 600, false));
  Composition composition = rtabmapComposition();
  const auto database = std::filesystem::path(::testing::TempDir()) / "rtabmap_loop_ltm.db";
  const DatasetRunResult run = runSequentially(*dataset, composition, database);
  ASSERT_EQ(run.results.size(), dataset->size());
  std::size_t loops = 0, merged = 0;
  for (const MemoryIterationReport& m : run.memory) {
    loops += m.loop_closed;
    merged += m.merged;
  }
  EXPECT_GE(loops, 1u) << "the Bayes filter closed no loop";
  // Two locations per second of sensor time (synthetic_rgbd_rtabmap.yaml; 600 frames at 30 Hz), merged or
  // stored.
  EXPECT_EQ(run.memory.size(), 40u);
  const auto evaluation =
      evaluateTrajectory(dataset->groundTruth(), run.final_trajectory, EvaluationOptions{});
  const auto online = evaluateTrajectory(dataset->groundTruth(), run.trajectory, EvaluationOptions{});
  EXPECT_EQ(evaluation.matched_poses, dataset->size());
  EXPECT_LE(evaluation.ate_m.rmse, 0.010);
  ::testing::Test::RecordProperty("ate_cm", std::to_string(100 * evaluation.ate_m.rmse));
  std::printf("rtabmap: final ATE %.3f cm (online %.3f cm), %zu locations, %zu merged, %zu loops\n",
              100 * evaluation.ate_m.rmse, 100 * online.ate_m.rmse, run.memory.size(), merged, loops);
  // Nothing was transferred without a memory limit, but the database exists with its tables.
  EXPECT_TRUE(std::filesystem::exists(database));
  EXPECT_EQ(countRows(database, "locations"), 0u);
}

// Memory management end to end: two laps of the loop, the camera still for 3 s at each lap's start, with
// working memory limited to 24 locations, fewer than a lap's 35. The first lap's locations go to long-term
// memory as the lap goes on, except the heavy one rehearsal made of the dwell; at the second lap's start the
// Bayes filter's hypothesis is that location, its neighbours come back from long-term memory, and the loops
// of the second lap close with them.
TEST(RtabmapComposition, LoopsCloseWithLocationsRetrievedFromLongTermMemory) {
  const auto dataset = openDataset(
      testing::cachedSyntheticSequence("loop", 1200, false, 1.0, 0, 0, /*laps=*/2, /*dwell=*/3.0));
  const auto config = std::filesystem::path(::testing::TempDir()) / "rtabmap_working_memory_24.yaml";
  std::ofstream(config) << "extends: " << kRtabmapConfig.string() << "\n"
                        << "memory: {memory_manager: {params: {max_working_memory: 24}}}\n";
  Composition composition = rtabmapComposition(config);
  const auto database = std::filesystem::path(::testing::TempDir()) / "rtabmap_retrieval_ltm.db";
  const DatasetRunResult run = runSequentially(*dataset, composition, database);
  ASSERT_EQ(run.results.size(), dataset->size());
  std::size_t merged = 0, transferred = 0, retrieved = 0, loops = 0, loops_retrieved = 0, largest = 0;
  for (const MemoryIterationReport& m : run.memory) {
    merged += m.merged;
    transferred += m.transferred;
    retrieved += m.retrieved;
    loops += m.loop_closed;
    loops_retrieved += m.loop_closed && m.loop_location_was_retrieved;
    largest = std::max(largest, m.working_memory);
  }
  EXPECT_GE(merged, 5u) << "rehearsal did not merge the dwell's locations";
  EXPECT_GT(transferred, 0u);
  EXPECT_GT(retrieved, 0u);
  EXPECT_GE(loops_retrieved, 1u) << "no loop closed with a retrieved location (" << loops << " loops)";
  // The manager's bound (memory_manager.hpp): the larger of the limit and the locations it may not transfer,
  // recent_kept + 2 + max_retrieved * (immunity_iterations + 1) = 10 + 2 + 2 * 11 = 34 with the defaults.
  EXPECT_LE(largest, 34u);
  EXPECT_EQ(countRows(database, "locations"), run.memory.back().long_term_memory);
  EXPECT_GT(run.memory.back().long_term_memory, 0u);
  // The vocabulary follows working memory: its words are exactly those of the locations in it (the words
  // of locations transferred or merged are forgotten, those of retrieved ones relearnt).
  std::set<std::uint64_t> working_memory_words;
  run.map->value.keyframes.forEach([&](const std::shared_ptr<const Keyframe>& location) {
    for (const WordId w : location->sample.features->words)
      if (w.valid()) working_memory_words.insert(w.value);
  });
  EXPECT_EQ(run.memory.back().vocabulary_words, working_memory_words.size());
  const std::size_t most_words =
      std::max_element(run.memory.begin(), run.memory.end(), [](const auto& a, const auto& b) {
        return a.vocabulary_words < b.vocabulary_words;
      })->vocabulary_words;
  EXPECT_LT(run.memory.back().vocabulary_words, most_words);
  const auto evaluation =
      evaluateTrajectory(dataset->groundTruth(), run.final_trajectory, EvaluationOptions{});
  EXPECT_EQ(evaluation.matched_poses, dataset->size());
  EXPECT_LE(evaluation.ate_m.rmse, 0.010);
  std::printf(
      "rtabmap, working memory 24: final ATE %.3f cm, %zu transferred, %zu retrieved, %zu merged, "
      "%zu loops (%zu with a retrieved location), working memory at most %zu\n",
      100 * evaluation.ate_m.rmse, transferred, retrieved, merged, loops, loops_retrieved, largest);
}

TEST(RtabmapComposition, LoopClosureRemovesTheDriftOfAnExternalOdometry) {
  const auto dataset = openDataset(testing::cachedSyntheticSequence("loop", 600, false));
  // modslam_synth's simulated wheel odometry (0.5 % scale error, 0.5 degrees of heading per metre).
  const std::vector<OdometryMeasurement> odometry =
      synthetic::simulateDriftingOdometry(dataset->groundTruth(), synthetic::OdometryDrift{});
  auto stream = std::make_shared<OdometryStream>();
  stream->add(odometry);
  stream->close();
  Composition composition =
      rtabmapComposition(std::filesystem::path(MODSLAM_SOURCE_DIR) /
                         "bringup/config/synthetic_rgbd_rtabmap_external_odometry.yaml");
  const auto database = std::filesystem::path(::testing::TempDir()) / "rtabmap_external_odometry_ltm.db";
  const DatasetRunResult run = runSequentially(*dataset, composition, database, stream);
  ASSERT_EQ(run.results.size(), dataset->size());
  // Odometry is the source's, untouched: only map <- odom moves at a loop.
  for (std::size_t k = 0; k < run.results.size(); ++k) {
    ASSERT_TRUE(run.results[k].T_odom_camera) << "frame " << k;
    ASSERT_LT((run.results[k].T_odom_camera->pose.inverse() * odometry[k].T_odom_camera.pose).log().norm(),
              1e-9)
        << "frame " << k;
  }
  std::size_t loops = 0;
  for (const MemoryIterationReport& m : run.memory)
    loops += m.loop_closed;
  EXPECT_GE(loops, 1u) << "no loop closed: the drift stays";
  Trajectory raw;
  for (const OdometryMeasurement& m : odometry)
    raw.push_back({m.stamp, m.T_odom_camera.pose});
  const auto drifting = evaluateTrajectory(dataset->groundTruth(), raw, EvaluationOptions{});
  const auto evaluation =
      evaluateTrajectory(dataset->groundTruth(), run.final_trajectory, EvaluationOptions{});
  EXPECT_EQ(evaluation.matched_poses, dataset->size());
  EXPECT_LE(evaluation.ate_m.rmse, 0.010);
  EXPECT_LT(evaluation.ate_m.rmse, drifting.ate_m.rmse / 3);
  std::printf("rtabmap, external odometry: ATE %.2f cm of the odometry alone, %.2f cm final, %zu loops\n",
              100 * drifting.ate_m.rmse, 100 * evaluation.ate_m.rmse, loops);
}

}  // namespace
}  // namespace modslam
