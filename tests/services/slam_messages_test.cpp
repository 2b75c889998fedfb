// SLAM output messages: a pose carries its frame's latency trace on the host monotonic clock; a map update
// between two versions holds exactly the keyframes and point chunks that changed on the wire (removals
// included); status merges the daemon's and the pipeline's rejections; stage timings summarise a window.
#include "services/dds/slam_messages.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "services/dds/common_messages.hpp"

namespace modslam::dds {
namespace {

using namespace std::chrono_literals;
using KeyframeEditor = PersistentTable<SampleId, Keyframe>::Editor;
using PointEditor = PersistentTable<LandmarkId, MapPoint>::Editor;

constexpr std::uint32_t kPerChunk = 1024;

const CameraPoseConversion kIdentity = [](const SE3& pose) { return pose; };

std::shared_ptr<const MapPoint> makePoint(std::uint64_t id, int observations) {
  MapPoint point;
  point.landmark.id = LandmarkId(id);
  point.landmark.position_world = Eigen::Vector3d(double(id), 0.5 * double(id), 2.0);
  for (int i = 0; i < observations; ++i)
    point.observations.push_back(
        C5LandmarkSample{LandmarkId(id), SampleId(std::uint64_t(i)), FeatureIndex(i)});
  return std::make_shared<const MapPoint>(std::move(point));
}

std::shared_ptr<const Keyframe> makeKeyframe(std::uint64_t id, double x, int landmarks) {
  Keyframe keyframe;
  keyframe.sample.id = SampleId(id);
  keyframe.sample.stamp = 100.0 + double(id);
  keyframe.sample.T_world_camera = SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(x, 0, 0));
  auto observed = std::make_shared<std::vector<LandmarkId>>(std::size_t(landmarks + 5));  // 5 without one
  for (int i = 0; i < landmarks; ++i)
    (*observed)[std::size_t(i)] = LandmarkId(std::uint64_t(i));
  keyframe.landmarks = observed;
  if (id > 0) keyframe.parent = SampleId(id - 1);
  return std::make_shared<const Keyframe>(std::move(keyframe));
}

// Edits `base` the way the map store does: every changed entry is a new value object, the rest is shared.
template <class Edit>
Versioned<KeyframeMap> edited(const Versioned<KeyframeMap>& base, Edit&& edit) {
  KeyframeMap next = base.value;
  KeyframeEditor keyframes(next.keyframes);
  PointEditor points(next.points);
  edit(keyframes, points);
  next.keyframes = std::move(keyframes).commit();
  next.points = std::move(points).commit();
  return {base.version + 1, std::move(next)};
}

// Version 1: keyframes 0..2, points 0..2499 (chunks 0, 1 and 2 of 1024).
Versioned<KeyframeMap> initialMap() {
  return edited(Versioned<KeyframeMap>{}, [](KeyframeEditor& keyframes, PointEditor& points) {
    for (std::uint64_t id = 0; id < 3; ++id)
      keyframes.set(SampleId(id), makeKeyframe(id, double(id), 10));
    for (std::uint64_t id = 0; id < 2500; ++id)
      points.set(LandmarkId(id), makePoint(id, 2));
  });
}

std::vector<std::uint32_t> chunksOf(const MapUpdate& update) {
  std::vector<std::uint32_t> chunks;
  for (const auto& chunk : update.chunks)
    chunks.push_back(chunk.chunk());
  return chunks;
}

// An RGB-D camera: tracked and calibrated cameras are the same.
SE3 asTracked(const SE3& T_world_tracked) {
  return T_world_tracked;
}

TEST(SlamMessages, PoseCarriesTheResultAndItsLatencyTrace) {
  TrackingResult result;
  result.sequence = 77;
  result.stamp = 12.5;
  result.state = TrackingState::kOk;
  result.pose_valid = true;
  result.T_world_camera = SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1, 2, 3));
  result.keyframe = true;
  result.keyframe_id = SampleId(4);
  result.reason = "few tracked points";
  result.features = 950;
  result.inliers = 300;
  result.map_version = 9;
  const SteadyClock::time_point received = SteadyClock::now();
  result.trace.stamp(Stage::kReceived, received);
  result.trace.stamp(Stage::kDequeued, received + 1ms);
  result.trace.stamp(Stage::kFeaturesDone, received + 6ms);
  result.trace.stamp(Stage::kLocalMapTracked, received + 15ms);
  const InputStamps input{1'000'000'000, 1'000'400'000};

  const msg::PoseEstimate m = encodePose(result, input, 1'020'000'000, asTracked);
  EXPECT_EQ(m.frame_number(), 77u);
  EXPECT_DOUBLE_EQ(toSeconds(m.stamp()), 12.5);
  EXPECT_EQ(m.state(), msg::TRACKING_OK);
  EXPECT_TRUE(m.pose_valid());
  EXPECT_DOUBLE_EQ(m.pose().pose().translation().y(), 2.0);
  EXPECT_FALSE(m.pose().covariance_known());
  EXPECT_TRUE(m.is_keyframe());
  EXPECT_EQ(m.keyframe_id(), 4u);
  EXPECT_EQ(m.reason(), "few tracked points");
  EXPECT_EQ(m.features(), 950u);
  EXPECT_EQ(m.inliers(), 300u);
  EXPECT_EQ(m.map_version(), 9u);
  EXPECT_EQ(m.trace().published_by_sensor_ns(), 1'000'000'000);
  EXPECT_EQ(m.trace().received_ns(), 1'000'400'000);
  EXPECT_EQ(m.trace().features_done_ns(), 1'000'400'000 + 6'000'000);
  EXPECT_EQ(m.trace().pose_done_ns(), 1'000'400'000 + 15'000'000);
  EXPECT_EQ(m.trace().pose_published_ns(), 1'020'000'000);
}

TEST(SlamMessages, LostFrameHasNoPoseAndUnreachedStagesAreZero) {
  TrackingResult result;
  result.state = TrackingState::kLost;
  result.pose_valid = false;
  result.T_world_camera = SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(9, 9, 9));
  result.trace.stamp(Stage::kReceived);
  result.trace.stamp(Stage::kFeaturesDone);
  const msg::PoseEstimate m = encodePose(result, InputStamps{0, 5'000'000}, 6'000'000, asTracked);
  EXPECT_EQ(m.state(), msg::TRACKING_LOST);
  EXPECT_FALSE(m.pose_valid());
  EXPECT_EQ(m.pose().pose().translation().x(), 0.0);
  EXPECT_EQ(m.pose().pose().rotation().w(), 1.0);
  EXPECT_FALSE(m.is_keyframe());
  EXPECT_EQ(m.trace().published_by_sensor_ns(), 0);
  EXPECT_GE(m.trace().features_done_ns(), 5'000'000);
  EXPECT_EQ(m.trace().pose_done_ns(), 0);
}

// A subscriber composes a frame's pose relative to its reference keyframe with that keyframe's latest
// pose on the keyframes topic: with a rig whose calibrated camera differs from the tracked one (a raw
// stereo rig's rectified left camera), the result must be the calibrated camera's pose, as modslam_run's
// final trajectory has it.
TEST(SlamMessages, PoseRelativeToItsKeyframeComposesWithTheKeyframesPublishedPose) {
  const SE3 T_tracked_calibrated(Eigen::Quaterniond(Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitX())),
                                 Eigen::Vector3d(0.01, 0, 0));
  const CameraPoseConversion to_calibrated = [&](const SE3& T) { return T * T_tracked_calibrated; };
  const SE3 T_world_reference(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY())),
                              Eigen::Vector3d(1, 0, 2));
  const SE3 T_reference_camera(Eigen::Quaterniond(Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitZ())),
                               Eigen::Vector3d(0.3, 0.1, -0.2));
  TrackingResult result;
  result.sequence = 5;
  result.state = TrackingState::kOk;
  result.pose_valid = true;
  result.T_world_camera = to_calibrated(T_world_reference * T_reference_camera);
  result.reference_keyframe = SampleId(3);
  result.T_reference_camera = T_reference_camera;
  const TrackingResult decoded = decodePose(encodePose(result, InputStamps{}, 0, to_calibrated));
  ASSERT_TRUE(decoded.reference_keyframe.valid());
  EXPECT_EQ(decoded.reference_keyframe.value, 3u);

  // A later optimisation moved the keyframe: the frame follows it.
  const SE3 T_world_reference_moved =
      SE3(Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ())), Eigen::Vector3d(0, 0.5, 0)) *
      T_world_reference;
  const SE3 published_keyframe = to_calibrated(T_world_reference_moved);
  const SE3 expected = to_calibrated(T_world_reference_moved * T_reference_camera);
  const SE3 composed = published_keyframe * decoded.T_reference_camera;
  EXPECT_LT((composed.translation() - expected.translation()).norm(), 1e-12);
  EXPECT_LT(composed.rotation().angularDistance(expected.rotation()), 1e-12);
}

// The odometry topic carries the calibrated camera's pose in the odom frame, and a covariance that gives
// the same Mahalanobis distance to a perturbation as the tracked camera's did: it describes the same motion.
TEST(SlamMessages, OdometryIsTheCalibratedCameraWithItsCovarianceCarriedOver) {
  const SE3 T_tracked_calibrated(Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitX())),
                                 Eigen::Vector3d(0.05, -0.02, 0.01));
  const CameraPoseConversion to_calibrated = [&](const SE3& T) { return T * T_tracked_calibrated; };
  TrackingResult result;
  result.stamp = 12.5;
  result.pose_valid = true;
  EXPECT_FALSE(encodeOdometry(result, to_calibrated)) << "a result without odometry publishes none";

  PoseWithCovariance odometry;
  odometry.pose =
      SE3(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ())), Eigen::Vector3d(1, 2, 0.5));
  Vector6d variances;
  variances << 1e-4, 2e-4, 3e-4, 1e-5, 2e-5, 4e-5;
  odometry.covariance = variances.asDiagonal();
  odometry.covariance_known = true;
  result.T_odom_camera = odometry;
  const auto message = encodeOdometry(result, to_calibrated);
  ASSERT_TRUE(message);
  EXPECT_EQ(message->frame_id(), "odom");
  EXPECT_DOUBLE_EQ(toSeconds(message->stamp()), 12.5);
  const SE3 calibrated = fromMessage(message->pose().pose());
  const SE3 expected = to_calibrated(odometry.pose);
  EXPECT_LT((calibrated.translation() - expected.translation()).norm(), 1e-12);
  EXPECT_LT(calibrated.rotation().angularDistance(expected.rotation()), 1e-12);
  ASSERT_TRUE(message->pose().covariance_known());
  Matrix6d covariance;
  for (int row = 0; row < 6; ++row)
    for (int column = 0; column < 6; ++column)
      covariance(row, column) = message->pose().covariance()[6 * row + column];

  Vector6d delta;
  delta << 1e-6, -2e-6, 0.5e-6, 1e-6, 2e-6, -1e-6;  // small: exp and log are linear here
  const Vector6d moved = (expected.inverse() * to_calibrated(odometry.pose * SE3::exp(delta))).log();
  const double tracked = delta.transpose() * odometry.covariance.inverse() * delta;
  const double carried = moved.transpose() * covariance.inverse() * moved;
  EXPECT_NEAR(carried / tracked, 1.0, 1e-6);
}

TEST(SlamMessages, DecodedPoseKeepsTheResultAndItsStageTimes) {
  TrackingResult result;
  result.sequence = 12;
  result.stamp = 3.25;
  result.state = TrackingState::kRelocalised;
  result.pose_valid = true;
  result.T_world_camera = SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1, 2, 3));
  result.features = 800;
  result.depth_features = 500;
  result.inliers = 210;
  result.matching_ms = 1.5;
  result.pose_optimisation_ms = 2.25;
  const SteadyClock::time_point received = SteadyClock::now();
  result.trace.stamp(Stage::kReceived, received);
  result.trace.stamp(Stage::kDequeued, received + 2ms);
  result.trace.stamp(Stage::kFeaturesDone, received + 7ms);
  result.trace.stamp(Stage::kMotionTracked, received + 9ms);
  result.trace.stamp(Stage::kKeyframeDecided, received + 14ms);  // no local map: LOST before it, say

  const TrackingResult decoded =
      decodePose(encodePose(result, InputStamps{0, 1'000'000'000}, 1'000'000'000 + 16'000'000, asTracked));
  EXPECT_EQ(decoded.sequence, 12u);
  EXPECT_DOUBLE_EQ(decoded.stamp, 3.25);
  EXPECT_EQ(decoded.state, TrackingState::kRelocalised);
  EXPECT_EQ(decoded.features, 800);
  EXPECT_EQ(decoded.depth_features, 500);
  EXPECT_EQ(decoded.inliers, 210);
  EXPECT_DOUBLE_EQ(decoded.matching_ms, 1.5);
  EXPECT_DOUBLE_EQ(decoded.pose_optimisation_ms, 2.25);
  EXPECT_FALSE(decoded.reference_keyframe.valid());
  EXPECT_NEAR(*decoded.trace.stageMilliseconds(Stage::kFeaturesDone), 5.0, 1e-6);
  EXPECT_NEAR(*decoded.trace.stageMilliseconds(Stage::kKeyframeDecided), 5.0, 1e-6);
  EXPECT_FALSE(decoded.trace.has(Stage::kLocalMapTracked));
  // The published stage is the pose's write on the wire.
  EXPECT_NEAR(*decoded.trace.millisecondsBetween(Stage::kReceived, Stage::kPosePublished), 16.0, 1e-6);
}

TEST(SlamMessages, TrackingStatesMapOneToOne) {
  EXPECT_EQ(toMessage(TrackingState::kNotInitialised), msg::TRACKING_NOT_INITIALISED);
  EXPECT_EQ(toMessage(TrackingState::kOk), msg::TRACKING_OK);
  EXPECT_EQ(toMessage(TrackingState::kLost), msg::TRACKING_LOST);
  EXPECT_EQ(toMessage(TrackingState::kRelocalised), msg::TRACKING_RELOCALISED);
}

TEST(SlamMessages, KeyframeCountsLandmarksAndConvertsThePose) {
  const auto keyframe = makeKeyframe(3, 1.5, 12);
  const CameraPoseConversion shifted = [](const SE3& pose) {
    return pose * SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, 1));
  };
  const msg::Keyframe m = encodeKeyframe(*keyframe, 21, shifted);
  EXPECT_EQ(m.id(), 3u);
  EXPECT_DOUBLE_EQ(toSeconds(m.stamp()), 103.0);
  EXPECT_DOUBLE_EQ(m.pose().translation().x(), 1.5);
  EXPECT_DOUBLE_EQ(m.pose().translation().z(), 1.0);
  EXPECT_EQ(m.landmarks(), 12u);
  EXPECT_EQ(m.parent(), 2u);
  EXPECT_EQ(m.map_version(), 21u);
  EXPECT_EQ(encodeKeyframe(*makeKeyframe(0, 0, 1), 1, kIdentity).parent(), 0u);
}

TEST(SlamMessages, ChunkHoldsThePointsOfItsIdRange) {
  const Versioned<KeyframeMap> map = initialMap();
  EXPECT_EQ(chunkOf(LandmarkId(1023), kPerChunk), 0u);
  EXPECT_EQ(chunkOf(LandmarkId(1024), kPerChunk), 1u);
  const msg::MapPointChunk last = encodeMapPointChunk(map.value, 2, kPerChunk, map.version);
  EXPECT_EQ(last.chunk(), 2u);
  EXPECT_EQ(last.points_per_chunk(), kPerChunk);
  ASSERT_EQ(last.points().size(), 2500u - 2048u);
  EXPECT_EQ(last.points().front().id(), 2048u);
  EXPECT_EQ(last.points().back().id(), 2499u);
  EXPECT_DOUBLE_EQ(last.points().back().position().y(), 0.5 * 2499);
  EXPECT_EQ(last.points().back().observations(), 2u);
  EXPECT_TRUE(encodeMapPointChunk(map.value, 3, kPerChunk, map.version).points().empty());
}

TEST(SlamMessages, FirstUpdateHoldsTheWholeMap) {
  const Versioned<KeyframeMap> map = initialMap();
  const MapUpdate update = mapUpdate(KeyframeMap{}, map, kPerChunk, kIdentity);
  EXPECT_EQ(update.keyframes.size(), 3u);
  EXPECT_EQ(chunksOf(update), (std::vector<std::uint32_t>{0, 1, 2}));
  std::size_t points = 0;
  for (const auto& chunk : update.chunks) {
    EXPECT_EQ(chunk.map_version(), map.version);
    points += chunk.points().size();
  }
  EXPECT_EQ(points, 2500u);
  EXPECT_TRUE(update.removed_keyframes.empty());
  EXPECT_TRUE(update.emptied_chunks.empty());
  EXPECT_FALSE(update.trajectory) << "inserting keyframes is not an optimisation";
  EXPECT_TRUE(mapUpdate(map.value, map, kPerChunk, kIdentity).empty());
}

TEST(SlamMessages, OnlyChangedChunksArePublished) {
  const Versioned<KeyframeMap> v1 = initialMap();
  // A new observation of point 1500 (chunk 1) and a new point 2600 (chunk 2).
  const Versioned<KeyframeMap> v2 = edited(v1, [](KeyframeEditor&, PointEditor& points) {
    points.set(LandmarkId(1500), makePoint(1500, 3));
    points.set(LandmarkId(2600), makePoint(2600, 1));
  });
  const MapUpdate update = mapUpdate(v1.value, v2, kPerChunk, kIdentity);
  EXPECT_TRUE(update.keyframes.empty());
  ASSERT_EQ(chunksOf(update), (std::vector<std::uint32_t>{1, 2}));
  EXPECT_EQ(update.chunks[0].points().size(), 1024u);
  EXPECT_EQ(update.chunks[0].points()[1500 - 1024].observations(), 3u);
  EXPECT_EQ(update.chunks[1].points().size(), 2500u - 2048u + 1u);
  EXPECT_EQ(update.chunks[1].map_version(), v2.version);
}

TEST(SlamMessages, ACopiedButIdenticalPointOrKeyframePublishesNothing) {
  const Versioned<KeyframeMap> v1 = initialMap();
  // New value objects with the same content (the store copies on edits the message does not show).
  const Versioned<KeyframeMap> v2 = edited(v1, [](KeyframeEditor& keyframes, PointEditor& points) {
    points.set(LandmarkId(10), makePoint(10, 2));
    Keyframe copy = *keyframes.get(SampleId(1));
    copy.covisible.push_back({SampleId(2), 40});
    keyframes.set(SampleId(1), std::make_shared<const Keyframe>(std::move(copy)));
  });
  EXPECT_TRUE(mapUpdate(v1.value, v2, kPerChunk, kIdentity).empty());
}

TEST(SlamMessages, RemovedPointsVanishFromTheirChunkAndEmptiedChunksAreDisposed) {
  const Versioned<KeyframeMap> v1 = initialMap();
  const Versioned<KeyframeMap> v2 = edited(v1, [](KeyframeEditor&, PointEditor& points) {
    points.erase(LandmarkId(5));                    // chunk 0 keeps 1023 points
    for (std::uint64_t id = 2048; id < 2500; ++id)  // chunk 2 loses every point
      points.erase(LandmarkId(id));
  });
  const MapUpdate update = mapUpdate(v1.value, v2, kPerChunk, kIdentity);
  ASSERT_EQ(chunksOf(update), (std::vector<std::uint32_t>{0}));
  EXPECT_EQ(update.chunks[0].points().size(), 1023u);
  for (const auto& point : update.chunks[0].points())
    EXPECT_NE(point.id(), 5u);
  EXPECT_EQ(update.emptied_chunks, (std::vector<std::uint32_t>{2}));
}

TEST(SlamMessages, RemovedKeyframesAreListedAndMovedOnesBringTheTrajectory) {
  const Versioned<KeyframeMap> v1 = initialMap();
  const Versioned<KeyframeMap> v2 = edited(v1, [](KeyframeEditor& keyframes, PointEditor&) {
    keyframes.erase(SampleId(2));
    keyframes.set(SampleId(1), makeKeyframe(1, 1.25, 10));  // moved by an optimisation
    keyframes.set(SampleId(3), makeKeyframe(3, 3.0, 10));   // inserted
  });
  const MapUpdate update = mapUpdate(v1.value, v2, kPerChunk, kIdentity);
  ASSERT_EQ(update.keyframes.size(), 2u);
  EXPECT_EQ(update.keyframes[0].id(), 1u);
  EXPECT_DOUBLE_EQ(update.keyframes[0].pose().translation().x(), 1.25);
  EXPECT_EQ(update.keyframes[1].id(), 3u);
  EXPECT_EQ(update.removed_keyframes, (std::vector<std::uint64_t>{2}));
  ASSERT_TRUE(update.trajectory);
  EXPECT_EQ(update.trajectory->map_version(), v2.version);
  ASSERT_EQ(update.trajectory->keyframes().size(), 3u);
  EXPECT_EQ(update.trajectory->keyframes()[1].id(), 1u);
  EXPECT_DOUBLE_EQ(update.trajectory->keyframes()[1].pose().translation().x(), 1.25);
  EXPECT_TRUE(chunksOf(update).empty());
}

TEST(SlamMessages, StatusMergesRejectionsAndReportsQueues) {
  DaemonHealth health;
  health.uptime_s = 12;
  health.state = TrackingState::kOk;
  health.last_reason = "size_mismatch: frame 3";
  health.input_fps = 29.5;
  health.frames_received = 100;
  health.receive_queue = QueueCounters{100, 100, 0, 0, 1, 4};
  health.rejected = {{"size_mismatch", 2}, {"invalid_stamp", 1}};
  health.calibrated = true;
  health.map_version = 8;
  health.map_keyframes = 5;
  health.map_points = 4000;
  PipelineCounters pipeline;
  pipeline.input = QueueCounters{90, 89, 3, 1, 4, 4};
  pipeline.rejected = {{"invalid_stamp", 2}, {"out_of_order_stamp", 4}};
  pipeline.tracked = 85;
  pipeline.lost = 4;
  pipeline.keyframes_inserted = 5;
  pipeline.loops_closed = 2;
  pipeline.loops_refused = 1;
  pipeline.mapping_failures = 1;
  pipeline.loop_closing_failures = 3;

  const msg::Status m = encodeStatus(health, pipeline, 1700000000.25);
  EXPECT_DOUBLE_EQ(toSeconds(m.stamp()), 1700000000.25);
  EXPECT_EQ(m.state(), msg::TRACKING_OK);
  EXPECT_EQ(m.last_reason(), "size_mismatch: frame 3");
  EXPECT_EQ(m.frames_received(), 100u);
  EXPECT_EQ(m.frames_tracked(), 85u);
  EXPECT_EQ(m.frames_lost(), 4u);
  EXPECT_EQ(m.keyframes_inserted(), 5u);
  std::map<std::string, std::uint64_t> rejected;
  for (const auto& entry : m.rejected())
    rejected[entry.name()] = entry.count();
  EXPECT_EQ(rejected, (std::map<std::string, std::uint64_t>{
                          {"size_mismatch", 2}, {"invalid_stamp", 3}, {"out_of_order_stamp", 4}}));
  EXPECT_EQ(m.loops_closed(), 2u);
  EXPECT_EQ(m.loops_refused(), 1u);
  EXPECT_EQ(m.mapping_failures(), 1u);
  EXPECT_EQ(m.loop_closing_failures(), 3u);
  ASSERT_EQ(m.queues().size(), 5u);
  EXPECT_EQ(m.queues()[0].name(), "receive");
  EXPECT_EQ(m.queues()[0].pushed(), 100u);
  EXPECT_EQ(m.queues()[1].name(), "input");
  EXPECT_EQ(m.queues()[1].pushed(), 90u);
  EXPECT_EQ(m.queues()[1].dropped(), 3u);
  EXPECT_EQ(m.queues()[1].high_water(), 4u);
  EXPECT_EQ(m.queues()[1].capacity(), 4u);
  EXPECT_EQ(m.queues()[3].name(), "keyframes");
  EXPECT_EQ(m.queues()[4].name(), "loop_keyframes");
  EXPECT_TRUE(m.calibrated());
  EXPECT_EQ(m.map_points(), 4000u);
  EXPECT_FALSE(m.memory_valid());  // an ORB-SLAM2-style composition has no memory group

  // The RTAB-Map-style composition's memory, there and back.
  MemoryTotals memory;
  memory.iterations = 40;
  memory.working_memory = 24;
  memory.long_term_memory = 16;
  memory.vocabulary_words = 9000;
  memory.transferred = 20;
  memory.retrieved = 4;
  memory.merged = 3;
  memory.loops_closed = 2;
  memory.loops_closed_with_retrieved = 1;
  memory.last_iteration_ms = 12.5;
  pipeline.memory = memory;
  const msg::Status with_memory = encodeStatus(health, pipeline, 0);
  ASSERT_TRUE(with_memory.memory_valid());
  EXPECT_EQ(with_memory.memory().working_memory(), 24u);
  EXPECT_EQ(with_memory.memory().vocabulary_words(), 9000u);
  const PipelineCounters decoded = decodeCounters(with_memory);
  ASSERT_TRUE(decoded.memory);
  EXPECT_EQ(decoded.memory->iterations, 40u);
  EXPECT_EQ(decoded.memory->long_term_memory, 16u);
  EXPECT_EQ(decoded.memory->transferred, 20u);
  EXPECT_EQ(decoded.memory->retrieved, 4u);
  EXPECT_EQ(decoded.memory->merged, 3u);
  EXPECT_EQ(decoded.memory->loops_closed, 2u);
  EXPECT_EQ(decoded.memory->loops_closed_with_retrieved, 1u);
  EXPECT_DOUBLE_EQ(decoded.memory->last_iteration_ms, 12.5);
  EXPECT_FALSE(decodeCounters(m).memory);

  const msg::Status uncalibrated = encodeStatus(DaemonHealth{}, std::nullopt, 0);
  ASSERT_EQ(uncalibrated.queues().size(), 1u);
  EXPECT_EQ(uncalibrated.queues()[0].name(), "receive");
  EXPECT_FALSE(uncalibrated.calibrated());
  EXPECT_EQ(uncalibrated.frames_tracked(), 0u);
}

TEST(SlamMessages, StageTimingsSummariseTheLatestFrames) {
  StageTimingWindow window(10);
  for (int frame = 0; frame < 15; ++frame) {
    TrackingResult result;
    const SteadyClock::time_point received = SteadyClock::now();
    result.trace.stamp(Stage::kReceived, received);
    result.trace.stamp(Stage::kDequeued, received + 1ms);
    // Features take `frame` ms: the window keeps frames 5..14.
    result.trace.stamp(Stage::kFeaturesDone, received + 1ms + std::chrono::milliseconds(frame));
    result.trace.stamp(Stage::kPosePublished, received + 30ms);
    msg::LatencyTrace trace;
    trace.published_by_sensor_ns(1'000'000);
    trace.received_ns(3'000'000);  // 2 ms in transport
    trace.pose_published_ns(frame % 2 ? 0 : 40'000'000);
    window.add(result, trace);
  }
  const msg::StageTimings m = window.summary(toTimeMessage(5.0));
  EXPECT_EQ(m.window_frames(), 10u);
  std::map<std::string, msg::StageStatistics> stages;
  for (const auto& stage : m.stages())
    stages[stage.stage()] = stage;
  ASSERT_TRUE(stages.count("features"));
  EXPECT_EQ(stages["features"].count(), 10u);
  EXPECT_NEAR(stages["features"].p50_ms(), 9.5, 1e-6);
  EXPECT_NEAR(stages["features"].max_ms(), 14.0, 1e-6);
  EXPECT_NEAR(stages["dequeued"].mean_ms(), 1.0, 1e-6);
  EXPECT_NEAR(stages["tracking"].p99_ms(), 29.0, 1e-6);
  EXPECT_NEAR(stages["end_to_end"].p50_ms(), 30.0, 1e-6);
  EXPECT_NEAR(stages["transport"].p50_ms(), 2.0, 1e-9);
  EXPECT_EQ(stages["sensor_to_pose"].count(), 5u);
  EXPECT_NEAR(stages["sensor_to_pose"].p50_ms(), 39.0, 1e-9);
  EXPECT_FALSE(stages.count("local_map")) << "a stage no frame reached is left out";
}

}  // namespace
}  // namespace modslam::dds
