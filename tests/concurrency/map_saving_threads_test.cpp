// Saving a map while the composition runs (modslamd's map-saver thread): saveableMap() is read from another
// thread as tracking, mapping and loop closing write, and switching to localisation and back happens from a
// third; every file written loads, the last one after stop() holds the final map, and nothing is lost.
// Run under ThreadSanitizer in CI (label "threads").
#include <atomic>
#include <filesystem>
#include <thread>

#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "services/datasets/dataset.hpp"
#include "services/maps/map_file.hpp"
#include "services/pipeline/slam_system.hpp"
#include "tests/support/synthetic_sequences.hpp"

namespace modslam {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;

TEST(MapSavingThreads, SavesWhileTrackingAndMappingRunAreCompleteAndTheLastHoldsTheFinalMap) {
  const auto dataset = openDataset(testing::cachedSyntheticSequence("loop", 600, false, 1.0, 45));
  Composition composition =
      Composition::load(std::string(MODSLAM_SOURCE_DIR) + "/bringup/config/synthetic_rgbd.yaml");
  composition.raw("camera");
  PipelineOverrides overrides;
  overrides.input_policy = OverflowPolicy::kBlock;
  overrides.result_policy = OverflowPolicy::kBlock;
  const auto system = makeSlamSystem(composition, builtinComponents(), dataset->calibration(), overrides);
  system->start();
  const fs::path directory =
      fs::temp_directory_path() / ("modslam_saving_threads_" + std::to_string(::getpid()));
  fs::create_directories(directory);
  const fs::path file = directory / "map.db";

  std::atomic<bool> done{false};
  std::atomic<int> saves{0};
  std::thread saver([&] {
    while (!done.load()) {
      const auto saved = system->saveableMap();
      if (saved->map.keyframes.empty()) continue;
      saveMap(*saved, file);
      ++saves;
      EXPECT_EQ(loadMap(file).map.keyframes.size(), saved->map.keyframes.size());
    }
  });
  std::thread mode([&] {
    // Localisation for a moment in the middle, then mapping again (the tracker reads the flag per frame).
    std::this_thread::sleep_for(300ms);
    EXPECT_TRUE(system->setLocalization(true));
    std::this_thread::sleep_for(200ms);
    EXPECT_TRUE(system->setLocalization(false));
  });
  std::size_t results = 0;
  std::thread collector([&] {
    while (!done.load() || results < dataset->size())
      if (system->nextResult(20ms)) ++results;
  });
  for (std::size_t i = 0; i < dataset->size(); ++i) {
    system->submit(dataset->load(i));
    std::this_thread::sleep_for(20ms);  // about the camera's rate, so saves and frames interleave
  }
  mode.join();
  system->stop();
  done = true;
  saver.join();
  collector.join();

  EXPECT_EQ(results, dataset->size());
  EXPECT_GE(saves.load(), 1);
  const auto final_map = system->saveableMap();
  saveMap(*final_map, file);
  const SavedMap loaded = loadMap(file);
  EXPECT_EQ(loaded.map.keyframes.size(), system->map()->value.keyframes.size());
  EXPECT_EQ(loaded.map.points.size(), system->map()->value.points.size());
  EXPECT_FALSE(system->localization());
  fs::remove_all(directory);
}

}  // namespace
}  // namespace modslam
