#include "components/storage/keyframe_map_store.hpp"

#include <map>
#include <memory>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

namespace modslam {
namespace {

constexpr int kFeatures = 80;

SE3 poseOf(int keyframe) {
  return SE3(so3Exp(Eigen::Vector3d(0.0, 0.05 * keyframe, 0.0)), Eigen::Vector3d(0.2 * keyframe, 0.0, 0.0));
}

Eigen::Vector3d positionOf(int landmark) {
  return Eigen::Vector3d(0.1 * (landmark % 10) - 0.5, 0.1 * (landmark / 10) - 0.4, 4.0);
}

KeyframeInsertion insertion(int keyframe) {
  KeyframeInsertion in;
  in.sample.id = SampleId(keyframe);
  in.sample.stamp = keyframe;
  in.sample.T_world_camera = poseOf(keyframe);
  auto features = std::make_shared<FeatureSet>();
  features->keypoints.resize(kFeatures);
  in.sample.features = features;
  return in;
}

void observe(KeyframeInsertion& in, FeatureIndex feature, int landmark) {
  in.observed.push_back(C2FeatureLandmark{feature, LandmarkId(landmark), 10.0f});
}

void create(KeyframeInsertion& in, FeatureIndex feature, int landmark) {
  NewLandmark created;
  created.landmark.id = LandmarkId(landmark);
  created.landmark.position_world = positionOf(landmark);
  created.feature = feature;
  in.created.push_back(created);
}

MapChange single(KeyframeInsertion in) {
  MapChange change;
  change.insertions.push_back(std::move(in));
  return change;
}

// The reference map of this file's scenario (minimum covisibility weight 15):
//   KF0 creates L0..L39 with features 0..39.
//   KF1 observes L0..L29 with features 10..39 and creates L40..L59 with features 40..59.
//   KF2 observes L25..L54 with features 0..29 and creates L60..L69 with features 30..39.
//   KF3 observes L60..L69 with features 0..9 and L0..L4 with features 10..14.
// Shared landmarks: KF0-KF1 30, KF0-KF2 15 (L25..39), KF1-KF2 20 (L25..29, L40..54), KF2-KF3 10,
// KF0-KF3 5, KF1-KF3 5. KF3's edges are all below 15: only its strongest (KF2) is linked.
std::vector<MapChange> scenario() {
  std::vector<MapChange> changes;
  KeyframeInsertion kf0 = insertion(0);
  for (int l = 0; l < 40; ++l)
    create(kf0, l, l);
  changes.push_back(single(kf0));

  KeyframeInsertion kf1 = insertion(1);
  for (int l = 0; l < 30; ++l)
    observe(kf1, 10 + l, l);
  for (int l = 40; l < 60; ++l)
    create(kf1, l, l);
  changes.push_back(single(kf1));

  KeyframeInsertion kf2 = insertion(2);
  for (int l = 25; l < 55; ++l)
    observe(kf2, l - 25, l);
  for (int l = 60; l < 70; ++l)
    create(kf2, l - 30, l);
  changes.push_back(single(kf2));

  KeyframeInsertion kf3 = insertion(3);
  for (int l = 60; l < 70; ++l)
    observe(kf3, l - 60, l);
  for (int l = 0; l < 5; ++l)
    observe(kf3, 10 + l, l);
  changes.push_back(single(kf3));
  return changes;
}

using Edges = std::vector<std::pair<std::uint64_t, int>>;

Edges edgesOf(const KeyframeMap& map, int keyframe) {
  Edges out;
  for (const auto& e : map.keyframe(SampleId(keyframe))->covisible)
    out.emplace_back(e.id.value, e.shared_landmarks);
  return out;
}

// Landmarks two keyframes both observe, counted from their C5 tables.
int sharedLandmarks(const KeyframeMap& map, int a, int b) {
  std::set<LandmarkId> first;
  for (const LandmarkId l : *map.keyframe(SampleId(a))->landmarks)
    if (l.valid()) first.insert(l);
  std::set<LandmarkId> both;
  for (const LandmarkId l : *map.keyframe(SampleId(b))->landmarks)
    if (l.valid() && first.count(l)) both.insert(l);
  return static_cast<int>(both.size());
}

// Every C5 observation is registered on both sides, exactly once.
void expectObservationsBothWays(const KeyframeMap& map) {
  std::size_t from_keyframes = 0, from_points = 0;
  map.keyframes.forEach([&](const std::shared_ptr<const Keyframe>& keyframe) {
    const auto& landmarks = *keyframe->landmarks;
    ASSERT_EQ(landmarks.size(), keyframe->sample.features->size());
    for (FeatureIndex f = 0; f < landmarks.size(); ++f) {
      if (!landmarks[f].valid()) continue;
      ++from_keyframes;
      const auto point = map.point(landmarks[f]);
      ASSERT_NE(point, nullptr) << "keyframe " << keyframe->sample.id.value << " feature " << f;
      int found = 0;
      for (const auto& o : point->observations)
        found += o.sample == keyframe->sample.id && o.feature == f && o.landmark == landmarks[f];
      EXPECT_EQ(found, 1) << "landmark " << landmarks[f].value << " from keyframe "
                          << keyframe->sample.id.value << " feature " << f;
    }
  });
  map.points.forEach([&](const std::shared_ptr<const MapPoint>& point) {
    std::set<SampleId> samples;
    for (const auto& o : point->observations) {
      ++from_points;
      EXPECT_EQ(o.landmark, point->landmark.id);
      EXPECT_TRUE(samples.insert(o.sample).second)
          << "landmark " << point->landmark.id.value << " observed twice by keyframe " << o.sample.value;
      const auto keyframe = map.keyframe(o.sample);
      ASSERT_NE(keyframe, nullptr);
      ASSERT_LT(o.feature, keyframe->landmarks->size());
      EXPECT_EQ((*keyframe->landmarks)[o.feature], point->landmark.id);
    }
  });
  EXPECT_EQ(from_keyframes, from_points);
}

TEST(KeyframeMapStore, EachApplyPublishesExactlyOneVersion) {
  KeyframeMapStore store(KeyframeMapStore::Options{});
  EXPECT_EQ(store.snapshot()->version, 0u);
  EXPECT_TRUE(store.snapshot()->value.keyframes.empty());
  std::uint64_t expected = 0;
  for (const MapChange& change : scenario()) {
    store.apply(change);
    EXPECT_EQ(store.snapshot()->version, ++expected);
    EXPECT_EQ(store.snapshot()->value.keyframes.size(), expected);
  }
  store.apply(MapChange{});  // an empty batch is still one version, with the same content
  EXPECT_EQ(store.snapshot()->version, 5u);
  EXPECT_EQ(store.snapshot()->value.keyframes.size(), 4u);
  EXPECT_EQ(store.snapshot()->value.points.size(), 70u);

  // Two insertions in one batch: one version; the second sees the first's observations.
  KeyframeMapStore batch(KeyframeMapStore::Options{});
  auto changes = scenario();
  MapChange both = changes[0];
  both.insertions.push_back(changes[1].insertions[0]);
  batch.apply(both);
  EXPECT_EQ(batch.snapshot()->version, 1u);
  EXPECT_EQ(edgesOf(batch.snapshot()->value, 1), (Edges{{0, 30}}));
  EXPECT_EQ(batch.snapshot()->value.newest_keyframe, SampleId(1));
}

TEST(KeyframeMapStore, ObservationsAreRegisteredBothWays) {
  KeyframeMapStore store(KeyframeMapStore::Options{});
  for (const MapChange& change : scenario())
    store.apply(change);
  const KeyframeMap& map = store.snapshot()->value;
  expectObservationsBothWays(map);

  // Spot checks against the scenario.
  const auto& kf1 = *map.keyframe(SampleId(1))->landmarks;
  EXPECT_EQ(kf1[10], LandmarkId(0));
  EXPECT_EQ(kf1[39], LandmarkId(29));
  EXPECT_EQ(kf1[45], LandmarkId(45));
  EXPECT_FALSE(kf1[0].valid());
  EXPECT_FALSE(kf1[79].valid());
  const auto observers = [&](int landmark) {
    std::map<std::uint64_t, FeatureIndex> out;
    for (const auto& o : map.point(LandmarkId(landmark))->observations)
      out[o.sample.value] = o.feature;
    return out;
  };
  EXPECT_EQ(observers(0), (std::map<std::uint64_t, FeatureIndex>{{0, 0}, {1, 10}, {3, 10}}));
  EXPECT_EQ(observers(27), (std::map<std::uint64_t, FeatureIndex>{{0, 27}, {1, 37}, {2, 2}}));
  EXPECT_EQ(observers(50), (std::map<std::uint64_t, FeatureIndex>{{1, 50}, {2, 25}}));
  EXPECT_EQ(observers(65), (std::map<std::uint64_t, FeatureIndex>{{2, 35}, {3, 5}}));

  // A created landmark keeps its position, is referenced to its keyframe and looks from it.
  const auto created = map.point(LandmarkId(62));
  EXPECT_EQ(created->landmark.reference_sample, SampleId(2));
  EXPECT_EQ(created->landmark.position_world, positionOf(62));
  EXPECT_EQ(map.point(LandmarkId(3))->landmark.reference_sample, SampleId(0));
  const Eigen::Vector3d only_view = (positionOf(45) - poseOf(1).translation()).normalized();
  // L45 is seen from KF1 and KF2: the mean of both directions.
  const Eigen::Vector3d both_views =
      (only_view + (positionOf(45) - poseOf(2).translation()).normalized()).normalized();
  EXPECT_LT((map.point(LandmarkId(45))->landmark.mean_viewing_direction - both_views).norm(), 1e-9);
  EXPECT_EQ(map.newest_keyframe, SampleId(3));
}

TEST(KeyframeMapStore, CovisibilityWeightsAndSpanningTree) {
  KeyframeMapStore store(KeyframeMapStore::Options{.min_covisibility_weight = 15});
  for (const MapChange& change : scenario())
    store.apply(change);
  const KeyframeMap& map = store.snapshot()->value;

  // Weights equal the shared landmarks, strongest first; below 15 only the newer keyframe's strongest.
  EXPECT_EQ(edgesOf(map, 0), (Edges{{1, 30}, {2, 15}}));
  EXPECT_EQ(edgesOf(map, 1), (Edges{{0, 30}, {2, 20}}));
  EXPECT_EQ(edgesOf(map, 2), (Edges{{1, 20}, {0, 15}, {3, 10}}));
  EXPECT_EQ(edgesOf(map, 3), (Edges{{2, 10}}));

  // Generic properties: symmetric, equal to the counted shared landmarks, sorted strongest first.
  for (int a = 0; a < 4; ++a) {
    const auto edges = map.keyframe(SampleId(a))->covisible;
    for (std::size_t k = 0; k < edges.size(); ++k) {
      const int b = static_cast<int>(edges[k].id.value);
      EXPECT_EQ(edges[k].shared_landmarks, sharedLandmarks(map, a, b)) << a << "-" << b;
      if (k > 0) {
        EXPECT_GE(edges[k - 1].shared_landmarks, edges[k].shared_landmarks);
      }
      const auto back = edgesOf(map, b);
      EXPECT_NE(
          std::find(back.begin(), back.end(), std::pair<std::uint64_t, int>(a, edges[k].shared_landmarks)),
          back.end())
          << b << " does not link back to " << a;
    }
  }

  // Spanning tree: the neighbour sharing most landmarks at insertion.
  EXPECT_FALSE(map.keyframe(SampleId(0))->parent.valid());
  EXPECT_EQ(map.keyframe(SampleId(1))->parent, SampleId(0));
  EXPECT_EQ(map.keyframe(SampleId(2))->parent, SampleId(1));
  EXPECT_EQ(map.keyframe(SampleId(3))->parent, SampleId(2));

  // A lower threshold keeps the weak edges too.
  KeyframeMapStore dense(KeyframeMapStore::Options{.min_covisibility_weight = 5});
  for (const MapChange& change : scenario())
    dense.apply(change);
  const auto weak = edgesOf(dense.snapshot()->value, 3);
  ASSERT_EQ(weak.size(), 3u);
  EXPECT_EQ(weak[0], (std::pair<std::uint64_t, int>(2, 10)));
  using EdgeSet = std::set<std::pair<std::uint64_t, int>>;
  EXPECT_EQ(EdgeSet(weak.begin() + 1, weak.end()), (EdgeSet{{0, 5}, {1, 5}}));
  EXPECT_EQ(edgesOf(dense.snapshot()->value, 0).back(), (std::pair<std::uint64_t, int>(3, 5)));
}

TEST(KeyframeMapStore, OldSnapshotsAreUnchangedAndShareUntouchedParts) {
  KeyframeMapStore store(KeyframeMapStore::Options{});
  const auto changes = scenario();
  store.apply(changes[0]);
  store.apply(changes[1]);
  const auto v2 = store.snapshot();  // a reader holds version 2
  const Edges kf0_edges_v2 = edgesOf(v2->value, 0);
  const std::size_t l27_observations_v2 = v2->value.point(LandmarkId(27))->observations.size();
  const auto kf0_v2 = v2->value.keyframe(SampleId(0));
  store.apply(changes[2]);
  const auto v3 = store.snapshot();
  store.apply(changes[3]);
  const auto v4 = store.snapshot();

  // Version 2 is exactly as it was.
  EXPECT_EQ(v2->version, 2u);
  EXPECT_EQ(v2->value.keyframes.size(), 2u);
  EXPECT_EQ(v2->value.points.size(), 60u);
  EXPECT_EQ(v2->value.keyframe(SampleId(2)), nullptr);
  EXPECT_EQ(v2->value.point(LandmarkId(65)), nullptr);
  EXPECT_EQ(edgesOf(v2->value, 0), kf0_edges_v2);
  EXPECT_EQ(kf0_edges_v2, (Edges{{1, 30}}));
  EXPECT_EQ(v2->value.point(LandmarkId(27))->observations.size(), l27_observations_v2);
  EXPECT_EQ(l27_observations_v2, 2u);
  EXPECT_EQ(v2->value.newest_keyframe, SampleId(1));
  expectObservationsBothWays(v2->value);
  // ... while version 3 has the new edge and observation.
  EXPECT_EQ(edgesOf(v3->value, 0), (Edges{{1, 30}, {2, 15}}));
  EXPECT_EQ(v3->value.point(LandmarkId(27))->observations.size(), 3u);

  // Structural sharing from version 3 to 4: KF3 linked only to KF2, so KF0 and KF1 are the same objects;
  // KF2 got an edge and is a new object.
  EXPECT_EQ(v3->value.keyframe(SampleId(0)), v4->value.keyframe(SampleId(0)));
  EXPECT_EQ(v3->value.keyframe(SampleId(1)), v4->value.keyframe(SampleId(1)));
  EXPECT_NE(v3->value.keyframe(SampleId(2)), v4->value.keyframe(SampleId(2)));
  // KF2's C5 table did not change, so it is shared even though KF2's header was copied.
  EXPECT_EQ(v3->value.keyframe(SampleId(2))->landmarks, v4->value.keyframe(SampleId(2))->landmarks);
  EXPECT_EQ(v3->value.keyframe(SampleId(2))->sample.features,
            v4->value.keyframe(SampleId(2))->sample.features);
  // Points: untouched ones shared, observed ones copied.
  EXPECT_EQ(v3->value.point(LandmarkId(20)), v4->value.point(LandmarkId(20)));
  EXPECT_EQ(v3->value.point(LandmarkId(45)), v4->value.point(LandmarkId(45)));
  EXPECT_NE(v3->value.point(LandmarkId(2)), v4->value.point(LandmarkId(2)));
  EXPECT_NE(v3->value.point(LandmarkId(61)), v4->value.point(LandmarkId(61)));
  // KF0 was touched from 2 to 3 (new edge) but not since.
  EXPECT_NE(kf0_v2, v3->value.keyframe(SampleId(0)));
  EXPECT_EQ(kf0_v2->landmarks, v3->value.keyframe(SampleId(0))->landmarks);
}

TEST(KeyframeMapStore, StatisticsAccumulate) {
  KeyframeMapStore store(KeyframeMapStore::Options{});
  store.apply(scenario()[0]);
  const auto before = store.snapshot();
  MapChange stats;
  stats.statistics = {
      {LandmarkId(3), 5, 2}, {LandmarkId(7), 1, 1}, {LandmarkId(3), 2, 2}, {LandmarkId(500), 9, 9}};
  store.apply(stats);
  store.apply(stats);
  const KeyframeMap& map = store.snapshot()->value;
  EXPECT_EQ(store.snapshot()->version, 3u);
  // Landmarks start at visible 1 / found 1; two batches of (5+2, 2+2) for L3, (1, 1) for L7.
  EXPECT_EQ(map.point(LandmarkId(3))->landmark.visible_count, 1u + 2 * 7);
  EXPECT_EQ(map.point(LandmarkId(3))->landmark.found_count, 1u + 2 * 4);
  EXPECT_EQ(map.point(LandmarkId(7))->landmark.visible_count, 3u);
  EXPECT_EQ(map.point(LandmarkId(7))->landmark.found_count, 3u);
  EXPECT_EQ(map.point(LandmarkId(8))->landmark.visible_count, 1u);
  EXPECT_EQ(map.point(LandmarkId(500)), nullptr);  // statistics of an unknown landmark create nothing
  EXPECT_EQ(map.points.size(), 40u);
  // The older snapshot still has the initial counts; the keyframes were not copied.
  EXPECT_EQ(before->value.point(LandmarkId(3))->landmark.visible_count, 1u);
  EXPECT_EQ(before->value.keyframe(SampleId(0)), map.keyframe(SampleId(0)));
}

TEST(KeyframeMapStore, ObservingAMissingLandmarkIsIgnored) {
  KeyframeMapStore store(KeyframeMapStore::Options{});
  const auto changes = scenario();
  store.apply(changes[0]);
  KeyframeInsertion kf1 = insertion(1);
  for (int l = 0; l < 20; ++l)
    observe(kf1, l, l);
  observe(kf1, 30, 900);  // culled since tracking matched it (never existed here)
  observe(kf1, 31, 41);
  observe(kf1, 200, 5);  // a feature index the keyframe does not have
  store.apply(single(kf1));
  const KeyframeMap& map = store.snapshot()->value;
  const auto& landmarks = *map.keyframe(SampleId(1))->landmarks;
  EXPECT_FALSE(landmarks[30].valid());
  EXPECT_FALSE(landmarks[31].valid());
  EXPECT_EQ(map.point(LandmarkId(900)), nullptr);
  EXPECT_EQ(map.point(LandmarkId(41)), nullptr);
  EXPECT_EQ(map.points.size(), 40u);
  EXPECT_EQ(map.point(LandmarkId(5))->observations.size(), 2u);  // KF0 and KF1 feature 5, not feature 200
  EXPECT_EQ(edgesOf(map, 1), (Edges{{0, 20}}));
  expectObservationsBothWays(map);
}

TEST(KeyframeMapStore, OneLandmarkIsRegisteredOncePerKeyframe) {
  KeyframeMapStore store(KeyframeMapStore::Options{});
  store.apply(scenario()[0]);
  KeyframeInsertion kf1 = insertion(1);
  for (int l = 0; l < 20; ++l)
    observe(kf1, l, l);
  observe(kf1, 50, 3);  // a second feature matched to L3
  observe(kf1, 4, 30);  // feature 4 already observes L4
  create(kf1, 5, 70);   // feature 5 already observes L5: no landmark is created from it
  create(kf1, 60, 40);  // a valid creation
  store.apply(single(kf1));
  const KeyframeMap& map = store.snapshot()->value;
  const auto& landmarks = *map.keyframe(SampleId(1))->landmarks;
  EXPECT_EQ(landmarks[3], LandmarkId(3));
  EXPECT_EQ(landmarks[4], LandmarkId(4));
  EXPECT_EQ(landmarks[5], LandmarkId(5));
  EXPECT_EQ(landmarks[60], LandmarkId(40));
  EXPECT_EQ(map.point(LandmarkId(70)), nullptr);
  EXPECT_EQ(map.point(LandmarkId(30))->observations.size(), 1u);  // only KF0
  EXPECT_FALSE(landmarks[50].valid());                            // the first feature keeps L3

  // L3 is observed once by KF1, and the covisibility weight counts it once.
  int kf1_observations = 0;
  for (const auto& o : map.point(LandmarkId(3))->observations)
    kf1_observations += o.sample == SampleId(1);
  EXPECT_EQ(kf1_observations, 1);
  EXPECT_EQ(edgesOf(map, 1), (Edges{{0, 20}}));
  EXPECT_EQ(edgesOf(map, 0), (Edges{{1, 20}}));
  expectObservationsBothWays(map);
}

TEST(KeyframeMapStore, ParametersRejectABadWeightNamingTheKey) {
  Parameters bad(YAML::Load("{min_covisibility_weight: 0}"), "mapping.map_store");
  try {
    KeyframeMapStore store(bad);
    ADD_FAILURE() << "min_covisibility_weight 0 was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("mapping.map_store.min_covisibility_weight"), std::string::npos)
        << e.what();
  }
  Parameters good(YAML::Load("{min_covisibility_weight: 5}"), "mapping.map_store");
  KeyframeMapStore store(good);
  good.finish();
  for (const MapChange& change : scenario())
    store.apply(change);
  EXPECT_EQ(edgesOf(store.snapshot()->value, 3).size(), 3u);
}

}  // namespace
}  // namespace modslam
