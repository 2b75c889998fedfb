// Working memory (DS) of the RTAB-Map-style composition: locations, links and their keyframe-map view.
#include "components/memory/working_memory_store.hpp"

#include <gtest/gtest.h>

namespace modslam {
namespace {

SE3 at(double x, double y = 0) {
  return SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(x, y, 0));
}

std::shared_ptr<const MemoryLocation> location(std::uint64_t id, const SE3& pose, int points = 3) {
  auto features = std::make_shared<FeatureSet>();
  features->pyramid = ScalePyramid::make(8, 1.2f);
  features->descriptors = cv::Mat(points, 32, CV_8UC1, cv::Scalar(static_cast<int>(id)));
  for (int i = 0; i < points; ++i) {
    Keypoint k;
    k.raw = k.undistorted = Eigen::Vector2f(10.0f * i, 20.0f);
    k.octave = i % 2;
    features->keypoints.push_back(k);
    features->depth.push_back(2.0f);
  }
  auto l = std::make_shared<MemoryLocation>();
  l->sample.id = SampleId(id);
  l->sample.T_world_camera = pose;
  l->sample.features = features;
  for (int i = 0; i < points; ++i)
    l->points_camera.push_back({FeatureIndex(i), Eigen::Vector3d(0.1 * i, 0, 2)});
  return l;
}

MemoryLink odometry(std::uint64_t from, std::uint64_t to) {
  MemoryLink link;
  link.from = SampleId(from);
  link.to = SampleId(to);
  link.kind = C6SampleSample::Kind::kOdometry;
  link.T_from_to = at(1);
  return link;
}

TEST(WorkingMemoryStore, AnEmptyMemoryHasAnEmptyMap) {
  const WorkingMemoryStore store;
  ASSERT_TRUE(store.snapshot()->value.map);  // the daemon publishes the map before any location exists
  EXPECT_TRUE(store.snapshot()->value.map->value.keyframes.empty());
  EXPECT_FALSE(store.snapshot()->value.newest.valid());
}

TEST(WorkingMemoryStore, LocationsAppearAsKeyframesObservingTheirOwnPoints) {
  WorkingMemoryStore store;
  WorkingMemoryChange change;
  change.insertions = {location(0, at(0)), location(1, at(1)), location(2, at(2))};
  change.added_links = {odometry(0, 1), odometry(1, 2), odometry(2, 7)};  // 7 is not in memory: skipped
  store.apply(change);
  const auto memory = store.snapshot();
  EXPECT_EQ(memory->version, 1u);
  ASSERT_EQ(memory->value.locations.size(), 3u);
  EXPECT_EQ(memory->value.links.size(), 2u);
  EXPECT_EQ(memory->value.newest, SampleId(2));
  const KeyframeMap& map = memory->value.map->value;
  EXPECT_EQ(map.keyframes.size(), 3u);
  EXPECT_EQ(map.points.size(), 9u);
  const Keyframe* keyframe = map.keyframes.find(SampleId(1));
  ASSERT_TRUE(keyframe);
  EXPECT_EQ(keyframe->parent, SampleId(0));
  const LandmarkId first = (*keyframe->landmarks)[2];
  ASSERT_TRUE(first.valid());
  const MapPoint* point = map.points.find(first);
  ASSERT_TRUE(point);
  EXPECT_LT((point->landmark.position_world - Eigen::Vector3d(1.2, 0, 2)).norm(), 1e-12);
  EXPECT_EQ(point->landmark.descriptor.at<std::uint8_t>(0, 0), 1);
  EXPECT_GT(point->landmark.max_distance, point->landmark.min_distance);
}

TEST(WorkingMemoryStore, OptimisedPosesMoveTheirPointsAndWeightsRise) {
  WorkingMemoryStore store;
  WorkingMemoryChange insert;
  insert.insertions = {location(0, at(0)), location(1, at(1))};
  store.apply(insert);
  WorkingMemoryChange update;
  update.optimised_poses = {{SampleId(1), at(1, 0.5)}};
  update.weight_increments = {SampleId(1), SampleId(1), SampleId(9)};
  store.apply(update);
  const auto memory = store.snapshot();
  EXPECT_DOUBLE_EQ(memory->value.location(SampleId(1))->sample.weight, 2.0);
  const KeyframeMap& map = memory->value.map->value;
  const MapPoint* point = map.points.find((*map.keyframes.find(SampleId(1))->landmarks)[0]);
  ASSERT_TRUE(point);
  EXPECT_LT((point->landmark.position_world - Eigen::Vector3d(1, 0.5, 2)).norm(), 1e-12);
  // The untouched location is the same object in both versions (structural sharing).
  EXPECT_EQ(memory->value.locations.at(SampleId(0)).get(), insert.insertions[0].get());
}

TEST(WorkingMemoryStore, PointsLagAPoseChangeByAtMostTheTolerance) {
  WorkingMemoryStore store(WorkingMemoryStore::Options{0.001});
  WorkingMemoryChange insert;
  insert.insertions = {location(0, at(0))};
  store.apply(insert);
  const auto pointOf = [&](const WorkingMemory& memory) {
    const KeyframeMap& map = memory.map->value;
    return map.points.find((*map.keyframes.find(SampleId(0))->landmarks)[2])->landmark.position_world;
  };
  const auto rotated = [](double angle, double x) {
    return SE3(Eigen::Quaterniond(Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitY())),
               Eigen::Vector3d(x, 0, 0));
  };
  const Eigen::Vector3d written = pointOf(store.snapshot()->value);

  // 0.2 mm and 0.1 mrad (0.2 mm at the 2 m point): within the tolerance, so the point stays where it was
  // written and so does its keyframe (one rigid body); the weight is the location's.
  WorkingMemoryChange nudge;
  nudge.optimised_poses = {{SampleId(0), rotated(1e-4, 2e-4)}};
  nudge.weight_increments = {SampleId(0)};
  store.apply(nudge);
  auto memory = store.snapshot();
  EXPECT_EQ(pointOf(memory->value), written);
  const Keyframe* keyframe = memory->value.map->value.keyframes.find(SampleId(0));
  EXPECT_EQ(keyframe->sample.T_world_camera.translation(), Eigen::Vector3d::Zero());
  EXPECT_DOUBLE_EQ(keyframe->sample.weight, 1.0);
  EXPECT_EQ(memory->value.location(SampleId(0))->sample.T_world_camera.translation(),
            Eigen::Vector3d(2e-4, 0, 0));

  // A second nudge of the same size: together over the tolerance (measured from where the points were
  // written, not from the last pose), so the points follow the pose exactly.
  WorkingMemoryChange further;
  further.optimised_poses = {{SampleId(0), rotated(3e-4, 6e-4)}};
  store.apply(further);
  memory = store.snapshot();
  const Eigen::Vector3d expected = rotated(3e-4, 6e-4) * Eigen::Vector3d(0.2, 0, 2);
  EXPECT_LT((pointOf(memory->value) - expected).norm(), 1e-12);
  EXPECT_EQ(memory->value.map->value.keyframes.find(SampleId(0))->sample.T_world_camera.translation(),
            Eigen::Vector3d(6e-4, 0, 0));
}

TEST(WorkingMemoryStore, ANegativeToleranceIsRefused) {
  EXPECT_THROW(WorkingMemoryStore(WorkingMemoryStore::Options{-1}), ConfigError);
}

TEST(WorkingMemoryStore, ATransferredLocationFollowsTheNextLocationStillInMemory) {
  WorkingMemoryStore store;
  WorkingMemoryChange insert;
  insert.insertions = {location(0, at(0)), location(1, at(1)), location(2, at(2))};
  insert.added_links = {odometry(0, 1), odometry(1, 2)};
  store.apply(insert);
  WorkingMemoryChange transfer;
  transfer.removals = {SampleId(0), SampleId(1)};
  store.apply(transfer);
  WorkingMemoryChange moved;
  moved.optimised_poses = {{SampleId(2), at(2, 1)}};
  store.apply(moved);
  const auto memory = store.snapshot();
  EXPECT_EQ(memory->value.locations.size(), 1u);
  EXPECT_TRUE(memory->value.links.empty());
  const KeyframeMap& map = memory->value.map->value;
  EXPECT_EQ(map.keyframes.size(), 1u);
  EXPECT_EQ(map.points.size(), 3u);  // the transferred locations' points left with them
  const auto pose0 = keyframePose(map, SampleId(0));
  ASSERT_TRUE(pose0);
  EXPECT_LT((pose0->translation() - Eigen::Vector3d(0, 1, 0)).norm(), 1e-12);

  // Retrieved again: a keyframe once more, no longer retired.
  WorkingMemoryChange retrieve;
  retrieve.insertions = {location(0, at(0, 1))};
  store.apply(retrieve);
  EXPECT_TRUE(store.snapshot()->value.map->value.keyframes.contains(SampleId(0)));
  EXPECT_FALSE(store.snapshot()->value.map->value.retired.contains(SampleId(0)));
}

}  // namespace
}  // namespace modslam
