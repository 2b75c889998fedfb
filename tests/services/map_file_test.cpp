// The map file (issue 17): a map made by a short sequential run of the ORB-SLAM2-style composition is saved
// and loaded back field for field; loading changes no byte; a save that fails leaves the previous file; a
// file of another format version, not a map, or made with another camera, composition or descriptor kind is
// refused with a reason; a loaded map continues with fresh ids and its keyframe database.
#include "services/maps/map_file.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <sqlite3.h>

#include "components/component_catalogue.hpp"
#include "services/offline/dataset_runner.hpp"
#include "tests/services/dataset_test_support.hpp"
#include "tests/support/synthetic_sequences.hpp"

namespace modslam {
namespace {

namespace fs = std::filesystem;
using dataset_test::TempDirectory;

const fs::path kSource(MODSLAM_SOURCE_DIR);
constexpr std::size_t kFrames = 45;

std::string bytesOf(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

// The first 45 frames of the synthetic loop, sequentially (deterministic), saved to `file` at the end.
DatasetRunResult mapAndSave(const fs::path& file, std::shared_ptr<const SavedMap> start = nullptr,
                            std::size_t first_frame = 0) {
  const auto dataset = openDataset(testing::cachedSyntheticSequence("loop", 600, false, 1.0, kFrames));
  Composition composition = Composition::load(kSource / "bringup/config/synthetic_rgbd.yaml");
  composition.raw("camera");
  DatasetRunOptions options;
  options.sequential = true;
  options.first_frame = first_frame;
  options.save_map_file = file;
  options.map = std::move(start);
  return runOnDataset(*dataset, composition, builtinComponents(), dataset->calibration(), options);
}

void expectSameKeyframes(const KeyframeMap& a, const KeyframeMap& b) {
  ASSERT_EQ(a.keyframes.size(), b.keyframes.size());
  a.keyframes.forEach([&](const std::shared_ptr<const Keyframe>& k) {
    const auto l = b.keyframe(k->sample.id);
    ASSERT_TRUE(l) << "keyframe " << k->sample.id.value;
    EXPECT_EQ(k->sample.stamp, l->sample.stamp);
    EXPECT_TRUE(k->sample.T_world_camera.matrix().isApprox(l->sample.T_world_camera.matrix(), 1e-12));
    EXPECT_EQ(k->parent, l->parent);
    EXPECT_EQ(k->children, l->children);
    ASSERT_EQ(k->covisible.size(), l->covisible.size());
    for (std::size_t i = 0; i < k->covisible.size(); ++i) {
      EXPECT_EQ(k->covisible[i].id, l->covisible[i].id);
      EXPECT_EQ(k->covisible[i].shared_landmarks, l->covisible[i].shared_landmarks);
    }
    EXPECT_EQ(*k->landmarks, *l->landmarks);
    const FeatureSet& f = *k->sample.features;
    const FeatureSet& g = *l->sample.features;
    EXPECT_EQ(f.descriptor_kind, g.descriptor_kind);
    ASSERT_EQ(f.size(), g.size());
    EXPECT_EQ(cv::norm(f.descriptors, g.descriptors, cv::NORM_HAMMING), 0);
    EXPECT_EQ(f.depth, g.depth);
    EXPECT_EQ(f.right_u, g.right_u);
    EXPECT_EQ(f.words, g.words);
    EXPECT_EQ(f.pyramid.levels, g.pyramid.levels);
    EXPECT_EQ(f.pyramid.sigma2, g.pyramid.sigma2);
    for (std::size_t i = 0; i < f.size(); ++i) {
      EXPECT_EQ(f.keypoints[i].undistorted, g.keypoints[i].undistorted);
      EXPECT_EQ(f.keypoints[i].octave, g.keypoints[i].octave);
      EXPECT_EQ(f.keypoints[i].angle_deg, g.keypoints[i].angle_deg);
    }
  });
}

void expectSamePoints(const KeyframeMap& a, const KeyframeMap& b) {
  ASSERT_EQ(a.points.size(), b.points.size());
  a.points.forEach([&](const std::shared_ptr<const MapPoint>& p) {
    const auto q = b.point(p->landmark.id);
    ASSERT_TRUE(q) << "landmark " << p->landmark.id.value;
    EXPECT_EQ(p->landmark.position_world, q->landmark.position_world);
    EXPECT_EQ(cv::norm(p->landmark.descriptor, q->landmark.descriptor, cv::NORM_HAMMING), 0);
    EXPECT_EQ(p->landmark.mean_viewing_direction, q->landmark.mean_viewing_direction);
    EXPECT_EQ(p->landmark.min_distance, q->landmark.min_distance);
    EXPECT_EQ(p->landmark.max_distance, q->landmark.max_distance);
    EXPECT_EQ(p->landmark.reference_sample, q->landmark.reference_sample);
    EXPECT_EQ(p->landmark.visible_count, q->landmark.visible_count);
    EXPECT_EQ(p->landmark.found_count, q->landmark.found_count);
    ASSERT_EQ(p->observations.size(), q->observations.size());
    for (std::size_t i = 0; i < p->observations.size(); ++i) {
      EXPECT_EQ(p->observations[i].sample, q->observations[i].sample);
      EXPECT_EQ(p->observations[i].feature, q->observations[i].feature);
    }
  });
}

void setMeta(const fs::path& file, const std::string& key, const std::string& value) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(file.c_str(), &db), SQLITE_OK);
  const std::string sql = "UPDATE meta SET value = '" + value + "' WHERE key = '" + key + "'";
  EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
}

std::string refusalOf(const fs::path& file) {
  try {
    loadMap(file);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return {};
}

TEST(MapFile, AMapIsSavedAndLoadedBackFieldForFieldWithoutChangingAByte) {
  TempDirectory directory;
  const fs::path file = directory.path() / "map.db";
  const DatasetRunResult run = mapAndSave(file);
  ASSERT_TRUE(run.map_saved) << run.map_save_error;
  EXPECT_EQ(run.map_saved->bytes, fs::file_size(file));
  EXPECT_FALSE(fs::exists(file.string() + ".tmp"));
  ASSERT_GE(run.map->value.keyframes.size(), 3u);

  const std::string before = bytesOf(file);
  const SavedMap loaded = loadMap(file);
  EXPECT_EQ(bytesOf(file), before);
  EXPECT_EQ(loaded.composition, "orbslam2");
  ASSERT_TRUE(loaded.descriptors);
  EXPECT_EQ(loaded.descriptors->name, "orb256");
  EXPECT_EQ(loaded.vocabulary_component, "incremental_vocabulary");
  EXPECT_FALSE(loaded.vocabulary.empty());
  EXPECT_EQ(loaded.map.newest_keyframe, run.map->value.newest_keyframe);
  EXPECT_GE(loaded.next_sample_id, loaded.map.newest_keyframe.value + 1);
  // Sequential: loop closing has looked up every keyframe mapping finished.
  EXPECT_EQ(loaded.keyframe_bags.size(), loaded.map.keyframes.size());
  expectSameKeyframes(run.map->value, loaded.map);
  expectSamePoints(run.map->value, loaded.map);

  // Saved again from what was loaded: the same tables, so the same content.
  const fs::path again = directory.path() / "again.db";
  saveMap(loaded, again);
  const SavedMap reloaded = loadMap(again);
  expectSameKeyframes(loaded.map, reloaded.map);
  expectSamePoints(loaded.map, reloaded.map);
  EXPECT_EQ(reloaded.vocabulary, loaded.vocabulary);
  EXPECT_EQ(reloaded.keyframe_bags, loaded.keyframe_bags);
}

TEST(MapFile, ASaveThatFailsLeavesThePreviousFileAsItWas) {
  TempDirectory directory;
  const fs::path file = directory.path() / "map.db";
  ASSERT_TRUE(mapAndSave(file).map_saved);
  const std::string before = bytesOf(file);
  SavedMap broken = loadMap(file);
  // A keyframe without features cannot be stored: the save is refused half way through the tables.
  PersistentTable<SampleId, Keyframe>::Editor editor(broken.map.keyframes);
  Keyframe empty = *broken.map.keyframe(broken.map.newest_keyframe);
  empty.sample.features.reset();
  editor.set(broken.map.newest_keyframe, std::make_shared<const Keyframe>(empty));
  broken.map.keyframes = std::move(editor).commit();
  std::ofstream(file.string() + ".tmp") << "left by a save killed half way";
  EXPECT_THROW(saveMap(broken, file), std::runtime_error);
  EXPECT_EQ(bytesOf(file), before);
  EXPECT_FALSE(fs::exists(file.string() + ".tmp"));
}

TEST(MapFile, AnotherFormatVersionOrAFileThatIsNoMapIsRefusedWithTheReason) {
  TempDirectory directory;
  const fs::path file = directory.path() / "map.db";
  ASSERT_TRUE(mapAndSave(file).map_saved);
  setMeta(file, "format_version", "99");
  EXPECT_NE(refusalOf(file).find("map format version 99, this build reads version 1"), std::string::npos)
      << refusalOf(file);

  const fs::path other = directory.path() / "other.db";
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(other.c_str(), &db), SQLITE_OK);
  sqlite3_exec(db, "CREATE TABLE meta (key TEXT, value TEXT)", nullptr, nullptr, nullptr);
  sqlite3_close(db);
  EXPECT_NE(refusalOf(other).find("not a modslam map file"), std::string::npos) << refusalOf(other);

  const fs::path text = directory.path() / "notes.txt";
  std::ofstream(text) << "not a database at all";
  EXPECT_NE(refusalOf(text).find(text.string()), std::string::npos) << refusalOf(text);
  EXPECT_NE(refusalOf(directory.path() / "missing.db").find("no such file"), std::string::npos);
}

TEST(MapFile, AMapOfAnotherCameraCompositionOrDescriptorIsIncompatible) {
  TempDirectory directory;
  const fs::path file = directory.path() / "map.db";
  ASSERT_TRUE(mapAndSave(file).map_saved);
  const SavedMap saved = loadMap(file);
  const DescriptorKind orb = *saved.descriptors;
  EXPECT_EQ(incompatibility(saved, "orbslam2", saved.camera, orb), "");
  MapCamera other = saved.camera;
  other.fx += 1;
  EXPECT_NE(incompatibility(saved, "orbslam2", other, orb).find("fx"), std::string::npos);
  other = saved.camera;
  other.width = 1280;
  EXPECT_NE(incompatibility(saved, "orbslam2", other, orb).find("1280"), std::string::npos);
  EXPECT_NE(incompatibility(saved, "rtabmap", saved.camera, orb).find("rtabmap"), std::string::npos);
  DescriptorKind brisk{"brisk512", 512, DescriptorMetric::kHamming};
  EXPECT_NE(incompatibility(saved, "orbslam2", saved.camera, brisk).find("brisk512"), std::string::npos);

  // The pipeline refuses it at construction, saying why.
  const auto dataset = openDataset(testing::cachedSyntheticSequence("loop", 600, false, 1.0, kFrames));
  Composition composition = Composition::load(kSource / "bringup/config/synthetic_rgbd_brisk.yaml");
  composition.raw("camera");
  PipelineOverrides overrides;
  overrides.map = std::make_shared<const SavedMap>(saved);
  try {
    makeSlamSystem(composition, builtinComponents(), dataset->calibration(), overrides);
    ADD_FAILURE() << "a map of ORB features was loaded by a BRISK composition";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("the map cannot be loaded"), std::string::npos) << e.what();
  }
}

TEST(MapFile, ALoadedMapContinuesWithFreshIdsAndIsFoundAgain) {
  TempDirectory directory;
  const fs::path first = directory.path() / "first.db";
  ASSERT_TRUE(mapAndSave(first).map_saved);
  const auto saved = std::make_shared<const SavedMap>(loadMap(first));
  // The same frames again, starting in the saved map: the first frame relocalises in it (no new map at
  // identity), and keyframes made later take ids after the saved ones.
  const fs::path second = directory.path() / "second.db";
  const DatasetRunResult run = mapAndSave(second, saved, 20);
  ASSERT_TRUE(run.map_saved);
  ASSERT_FALSE(run.results.empty());
  EXPECT_EQ(run.results.front().state, TrackingState::kRelocalised) << run.results.front().reason;
  for (const TrackingResult& result : run.results)
    EXPECT_TRUE(result.pose_valid) << "frame " << result.sequence << ": " << result.reason;
  const SavedMap continued = loadMap(second);
  EXPECT_GE(continued.map.keyframes.size(), saved->map.keyframes.size() - 1);  // a culled one at most
  continued.map.keyframes.forEach([&](const std::shared_ptr<const Keyframe>& keyframe) {
    if (!saved->map.keyframes.contains(keyframe->sample.id)) {
      EXPECT_GE(keyframe->sample.id.value, saved->next_sample_id);
    }
  });
  EXPECT_GE(continued.next_landmark_id, saved->next_landmark_id);
}

}  // namespace
}  // namespace modslam
