// Keyframe decisions must not depend on how far mapping lags behind tracking. A robot's CPU is shared, so
// the mapping thread (idle priority) may hold several keyframes in its queue; the tracker reads the
// keyframes it has sent but mapping has not stored yet (its in-flight record) beside the map snapshot.
// Here the same frames are tracked twice with insertion-only mapping: once with every keyframe stored
// before the next frame, once with mapping stalled until three keyframes wait. Both runs must make the same
// keyframe decisions and track the same frames; their poses may differ by a fraction of a millimetre, since a
// waiting keyframe has no covisibility links yet and the local map around it is chosen from fewer keyframes.
//
// One dependence is intended and is switched off here: ORB-SLAM2's policy also inserts a keyframe early when
// mapping is idle (`min_frames` frames after the last one), which lets an idle mapper take more keyframes.
// With min_frames = max_frames that permission never decides, so whatever differs would come from the
// tracker not seeing its own waiting keyframes: their landmarks, their found counts, the reference keyframe.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "components/features/orb_descriptor.hpp"
#include "core/composition/composition.hpp"
#include "services/datasets/dataset.hpp"
#include "services/mapping/local_mapper.hpp"
#include "services/tracking/tracker.hpp"
#include "tests/support/synthetic_sequences.hpp"

namespace modslam {
namespace {

struct TrackedRun {
  std::vector<bool> keyframe;
  std::vector<SE3> poses;
  std::vector<bool> pose_valid;
  std::size_t most_keyframes_waiting = 0;
};

// Tracks `frames` frames; mapping stores the waiting keyframes whenever `lag` of them wait (1: at once).
TrackedRun track(const Dataset& dataset, std::size_t frames, std::size_t lag) {
  const auto config = std::filesystem::path(::testing::TempDir()) / "tracker_mapping_lag.yaml";
  std::ofstream(config) << "extends: " << MODSLAM_SOURCE_DIR << "/bringup/config/synthetic_rgbd.yaml\n"
                        << "tracking: {keyframes: {params: {min_frames: 30, max_frames: 30}}}\n";
  Composition composition = Composition::load(config);
  composition.raw("camera");
  const ComponentRegistry& registry = builtinComponents();
  Parameters tracking_parameters = composition.settings("tracking");
  const TrackingSettings tracking_settings = TrackingSettings::fromParameters(tracking_parameters);
  Parameters mapping_parameters = composition.settings("mapping");
  const MappingSettings mapping_settings = MappingSettings::fromParameters(mapping_parameters);

  MappingSlots mapping_slots =
      MappingSlots::fromComposition(composition, registry, kOrbDescriptorKind, /*insertion_only=*/true);
  const auto store = mapping_slots.store;
  BoundedQueue<MapChange> keyframes(64, OverflowPolicy::kBlock);
  IdAllocator<SampleId> sample_ids;
  IdAllocator<LandmarkId> landmark_ids;
  const std::atomic<bool> mapping_busy{false};
  Tracker tracker(TrackingSlots::fromComposition(composition, registry, dataset.calibration()),
                  tracking_settings, dataset.calibration(), *store, keyframes, sample_ids, landmark_ids,
                  mapping_busy);
  LocalMapper mapper(std::move(mapping_slots), mapping_settings,
                     MappingCamera{tracker.camera(), tracker.bf(), tracker.baseline()}, landmark_ids);

  TrackedRun run;
  std::size_t waiting = 0;  // keyframes sent since mapping last ran
  for (std::size_t i = 0; i < frames; ++i) {
    TrackingResult result = tracker.track(TracedFrame{dataset.load(i), {}});
    run.keyframe.push_back(result.keyframe);
    run.poses.push_back(result.T_world_camera);
    run.pose_valid.push_back(result.pose_valid);
    waiting += result.keyframe;
    run.most_keyframes_waiting = std::max(run.most_keyframes_waiting, waiting);
    if (waiting < lag) continue;
    while (auto change = keyframes.tryPop())
      mapper.process(*change, [] { return false; });
    waiting = 0;
  }
  return run;
}

TEST(TrackerMappingLag, KeyframeDecisionsDoNotDependOnHowFarMappingLags) {
  const auto dataset = openDataset(testing::cachedSyntheticSequence("loop", 600, false));
  constexpr std::size_t kFrames = 240;
  const TrackedRun prompt = track(*dataset, kFrames, 1);
  const TrackedRun lagging = track(*dataset, kFrames, 3);
  ASSERT_EQ(prompt.most_keyframes_waiting, 1u);
  ASSERT_EQ(lagging.most_keyframes_waiting, 3u) << "mapping never lagged: the test would prove nothing";

  std::size_t keyframes = 0;
  for (std::size_t i = 0; i < kFrames; ++i) {
    EXPECT_TRUE(prompt.pose_valid[i]) << "frame " << i;
    EXPECT_EQ(prompt.pose_valid[i], lagging.pose_valid[i]) << "frame " << i;
    EXPECT_EQ(prompt.keyframe[i], lagging.keyframe[i]) << "frame " << i;
    EXPECT_LT((prompt.poses[i].translation() - lagging.poses[i].translation()).norm(), 1e-3) << "frame " << i;
    keyframes += prompt.keyframe[i];
  }
  EXPECT_GE(keyframes, 6u);
}

}  // namespace
}  // namespace modslam
