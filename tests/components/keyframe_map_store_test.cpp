#include "components/storage/keyframe_map_store.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "components/features/orb_descriptor.hpp"
#include "tests/support/wide_descriptors.hpp"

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

// ---- Full MapChange batches ----------------------------------------------------------------------------

// The covisibility rule, recounted over the whole map from the landmarks' observations: a pair sharing
// w > 0 landmarks is linked iff w >= min_weight or one is the other's strongest partner (more shared
// landmarks, then the lower id); lists are symmetric by construction and ordered the same way.
void expectCovisibilityMatchesRecount(const KeyframeMap& map, int min_weight) {
  std::map<SampleId, std::map<SampleId, int>> weights;
  map.points.forEach([&](const std::shared_ptr<const MapPoint>& point) {
    for (const auto& a : point->observations)
      for (const auto& b : point->observations)
        if (a.sample != b.sample) ++weights[a.sample][b.sample];
  });
  const auto strongest = [&](SampleId id) {
    SampleId best;
    int best_weight = 0;
    for (const auto& [other, w] : weights[id])
      if (w > best_weight) {  // the map iterates in id order, so ties keep the lower id
        best = other;
        best_weight = w;
      }
    return best;
  };
  map.keyframes.forEach([&](const std::shared_ptr<const Keyframe>& keyframe) {
    const SampleId id = keyframe->sample.id;
    Edges expected;
    for (const auto& [other, w] : weights[id])
      if (w >= min_weight || strongest(id) == other || strongest(other) == id)
        expected.emplace_back(other.value, w);
    std::stable_sort(expected.begin(), expected.end(),
                     [](const auto& a, const auto& b) { return a.second > b.second; });
    EXPECT_EQ(edgesOf(map, static_cast<int>(id.value)), expected) << "keyframe " << id.value;
  });
}

// Parents exist and list the keyframe among their (sorted) children; following parents ends at a root.
void expectSpanningTree(const KeyframeMap& map) {
  map.keyframes.forEach([&](const std::shared_ptr<const Keyframe>& keyframe) {
    const SampleId id = keyframe->sample.id;
    EXPECT_TRUE(std::is_sorted(keyframe->children.begin(), keyframe->children.end()));
    for (const SampleId child : keyframe->children) {
      const auto c = map.keyframe(child);
      ASSERT_NE(c, nullptr) << "keyframe " << id.value << " has a missing child " << child.value;
      EXPECT_EQ(c->parent, id);
    }
    if (!keyframe->parent.valid()) return;
    const auto parent = map.keyframe(keyframe->parent);
    ASSERT_NE(parent, nullptr) << "keyframe " << id.value << " has a missing parent";
    EXPECT_EQ(std::count(parent->children.begin(), parent->children.end(), id), 1);
    SampleId up = keyframe->parent;
    std::size_t steps = 0;
    while (up.valid() && steps++ <= map.keyframes.size())
      up = map.keyframe(up)->parent;
    EXPECT_FALSE(up.valid()) << "the spanning tree has a cycle through " << id.value;
  });
}

void expectConsistent(const KeyframeMap& map, int min_weight = 15) {
  expectObservationsBothWays(map);
  map.points.forEach([&](const std::shared_ptr<const MapPoint>& point) {
    EXPECT_FALSE(point->observations.empty()) << "landmark " << point->landmark.id.value << " is unobserved";
  });
  expectCovisibilityMatchesRecount(map, min_weight);
  expectSpanningTree(map);
}

std::string dumpKeyframe(const Keyframe& k) {
  std::ostringstream out;
  out.precision(17);
  out << k.sample.id.value << " t " << k.sample.T_world_camera.translation().transpose() << " q "
      << k.sample.T_world_camera.rotation().coeffs().transpose() << " parent " << k.parent.value
      << " children";
  for (const SampleId c : k.children)
    out << ' ' << c.value;
  out << " landmarks";
  for (const LandmarkId l : *k.landmarks)
    out << ' ' << l.value;
  out << " covisible";
  for (const auto& e : k.covisible)
    out << ' ' << e.id.value << ':' << e.shared_landmarks;
  return out.str();
}

std::string dumpPoint(const MapPoint& p) {
  std::ostringstream out;
  out.precision(17);
  const Landmark& l = p.landmark;
  out << l.id.value << " x " << l.position_world.transpose() << " n " << l.mean_viewing_direction.transpose()
      << " d " << l.min_distance << ' ' << l.max_distance << " ref " << l.reference_sample.value << " counts "
      << l.visible_count << ' ' << l.found_count << " descriptor";
  for (int c = 0; c < l.descriptor.cols; ++c)
    out << ' ' << int(l.descriptor.at<std::uint8_t>(0, c));
  out << " observations";
  for (const auto& o : p.observations)
    out << ' ' << o.landmark.value << '/' << o.sample.value << '/' << o.feature;
  return out.str();
}

std::string dump(const KeyframeMap& map) {
  std::string out = "newest " + std::to_string(map.newest_keyframe.value) + "\n";
  map.keyframes.forEach([&](const auto& k) { out += dumpKeyframe(*k) + "\n"; });
  map.points.forEach([&](const auto& p) { out += dumpPoint(*p) + "\n"; });
  return out;
}

std::vector<std::uint64_t> observersOf(const KeyframeMap& map, int landmark) {
  std::vector<std::uint64_t> out;
  for (const auto& o : map.point(LandmarkId(landmark))->observations)
    out.push_back(o.sample.value);
  std::sort(out.begin(), out.end());
  return out;
}

void applyScenario(KeyframeMapStore& store) {
  for (const MapChange& change : scenario())
    store.apply(change);
}

TEST(KeyframeMapStore, AddedLandmarksKeepOnlyValidObservations) {
  KeyframeMapStore store(KeyframeMapStore::Options{});
  applyScenario(store);
  MapChange change;
  ObservedLandmark added;
  added.landmark.id = LandmarkId(100);
  added.landmark.position_world = Eigen::Vector3d(0.3, 0.1, 5.0);
  added.observations = {{LandmarkId(100), SampleId(9), 50},   // no such keyframe
                        {LandmarkId(100), SampleId(2), 0},    // feature 0 of KF2 observes L25
                        {LandmarkId(100), SampleId(3), 200},  // no such feature
                        {LandmarkId(100), SampleId(0), 50},   // the first valid one
                        {LandmarkId(100), SampleId(1), 60},
                        {LandmarkId(100), SampleId(1), 61}};  // KF1 observes it already
  change.added_landmarks.push_back(added);
  ObservedLandmark unobserved;
  unobserved.landmark.id = LandmarkId(101);
  unobserved.observations = {{LandmarkId(101), SampleId(2), 1}};  // taken: not added at all
  change.added_landmarks.push_back(unobserved);
  ObservedLandmark referenced;
  referenced.landmark.id = LandmarkId(102);
  referenced.landmark.reference_sample = SampleId(3);
  referenced.observations = {{LandmarkId(102), SampleId(2), 60}, {LandmarkId(102), SampleId(3), 60}};
  change.added_landmarks.push_back(referenced);
  ObservedLandmark existing;  // an id already in the map is not overwritten
  existing.landmark.id = LandmarkId(7);
  existing.observations = {{LandmarkId(7), SampleId(3), 70}};
  change.added_landmarks.push_back(existing);
  store.apply(change);

  const KeyframeMap& map = store.snapshot()->value;
  expectConsistent(map);
  EXPECT_EQ(observersOf(map, 100), (std::vector<std::uint64_t>{0, 1}));
  EXPECT_EQ((*map.keyframe(SampleId(0))->landmarks)[50], LandmarkId(100));
  EXPECT_EQ((*map.keyframe(SampleId(1))->landmarks)[60], LandmarkId(100));
  EXPECT_FALSE((*map.keyframe(SampleId(1))->landmarks)[61].valid());
  EXPECT_EQ(map.point(LandmarkId(100))->landmark.reference_sample, SampleId(0));
  EXPECT_EQ(map.point(LandmarkId(101)), nullptr);
  EXPECT_EQ(map.point(LandmarkId(102))->landmark.reference_sample, SampleId(3));
  EXPECT_EQ(observersOf(map, 7), (std::vector<std::uint64_t>{0, 1}));
  EXPECT_EQ(edgesOf(map, 0), (Edges{{1, 31}, {2, 15}}));
  EXPECT_EQ(edgesOf(map, 3), (Edges{{2, 11}}));
}

TEST(KeyframeMapStore, AddedObservationsNeedAFreeFeatureAndANewKeyframe) {
  KeyframeMapStore store(KeyframeMapStore::Options{});
  applyScenario(store);
  const auto before = store.snapshot();
  MapChange change;
  change.added_observations = {{LandmarkId(45), SampleId(0), 60},   // valid
                               {LandmarkId(46), SampleId(3), 20},   // valid
                               {LandmarkId(47), SampleId(3), 20},   // the feature was just taken
                               {LandmarkId(45), SampleId(3), 21},   // valid
                               {LandmarkId(46), SampleId(3), 22},   // KF3 observes L46 already
                               {LandmarkId(48), SampleId(2), 70},   // KF2 observes L48 (feature 23)
                               {LandmarkId(900), SampleId(2), 71},  // no such landmark
                               {LandmarkId(49), SampleId(8), 1},    // no such keyframe
                               {LandmarkId(49), SampleId(3), 80}};  // no such feature
  store.apply(change);
  const KeyframeMap& map = store.snapshot()->value;
  expectConsistent(map);
  EXPECT_EQ(observersOf(map, 45), (std::vector<std::uint64_t>{0, 1, 2, 3}));
  EXPECT_EQ(observersOf(map, 46), (std::vector<std::uint64_t>{1, 2, 3}));
  EXPECT_EQ(observersOf(map, 47), (std::vector<std::uint64_t>{1, 2}));
  EXPECT_EQ(observersOf(map, 48), (std::vector<std::uint64_t>{1, 2}));
  EXPECT_EQ((*map.keyframe(SampleId(3))->landmarks)[20], LandmarkId(46));
  EXPECT_FALSE((*map.keyframe(SampleId(3))->landmarks)[22].valid());
  EXPECT_EQ(edgesOf(map, 3), (Edges{{2, 12}}));
  // Only the edited keyframes and points are new objects.
  EXPECT_EQ(before->value.point(LandmarkId(47)), map.point(LandmarkId(47)));
  EXPECT_NE(before->value.point(LandmarkId(46)), map.point(LandmarkId(46)));
}

TEST(KeyframeMapStore, FusionsMoveObservationsAndFollowChains) {
  KeyframeMapStore store(KeyframeMapStore::Options{});
  applyScenario(store);
  MapChange change;
  change.statistics = {{LandmarkId(5), 4, 2}};
  change.fusions = {{LandmarkId(45), LandmarkId(5)},    // L5: KF0 f5 moves, KF1 f15 is cleared (KF1 sees L45)
                    {LandmarkId(5), LandmarkId(62)},    // L5 is now L45: KF2 f32 cleared, KF3 f2 moves
                    {LandmarkId(62), LandmarkId(45)},   // resolves to L45 into itself: skipped
                    {LandmarkId(45), LandmarkId(999)},  // nothing to merge
                    {LandmarkId(998), LandmarkId(6)}};  // nothing to merge into
  store.apply(change);
  const KeyframeMap& map = store.snapshot()->value;
  expectConsistent(map);
  EXPECT_EQ(map.point(LandmarkId(5)), nullptr);
  EXPECT_EQ(map.point(LandmarkId(62)), nullptr);
  ASSERT_NE(map.point(LandmarkId(6)), nullptr);
  std::map<std::uint64_t, FeatureIndex> observers;
  for (const auto& o : map.point(LandmarkId(45))->observations)
    observers[o.sample.value] = o.feature;
  EXPECT_EQ(observers, (std::map<std::uint64_t, FeatureIndex>{{0, 5}, {1, 45}, {2, 20}, {3, 2}}));
  EXPECT_FALSE((*map.keyframe(SampleId(1))->landmarks)[15].valid());
  EXPECT_FALSE((*map.keyframe(SampleId(2))->landmarks)[32].valid());
  // L45 1/1 + L5 (1 + 4)/(1 + 2) + L62 1/1.
  EXPECT_EQ(map.point(LandmarkId(45))->landmark.visible_count, 7u);
  EXPECT_EQ(map.point(LandmarkId(45))->landmark.found_count, 5u);
  EXPECT_EQ(map.points.size(), 68u);
}

TEST(KeyframeMapStore, RemovedObservationsAndLandmarksClearBothSides) {
  KeyframeMapStore store(KeyframeMapStore::Options{});
  applyScenario(store);
  MapChange change;
  change.removed_observations = {{LandmarkId(27), SampleId(1), 0},   // feature ignored: KF1 f37
                                 {LandmarkId(27), SampleId(3), 0},   // KF3 does not observe L27
                                 {LandmarkId(50), SampleId(1), 0},   // L50's two observations:
                                 {LandmarkId(50), SampleId(2), 0}};  // left unobserved, it is removed
  change.removed_landmarks = {LandmarkId(60), LandmarkId(500)};
  store.apply(change);
  const KeyframeMap& map = store.snapshot()->value;
  expectConsistent(map);
  EXPECT_EQ(observersOf(map, 27), (std::vector<std::uint64_t>{0, 2}));
  EXPECT_FALSE((*map.keyframe(SampleId(1))->landmarks)[37].valid());
  EXPECT_EQ(map.point(LandmarkId(50)), nullptr);
  EXPECT_EQ(map.point(LandmarkId(60)), nullptr);
  EXPECT_FALSE((*map.keyframe(SampleId(2))->landmarks)[30].valid());
  EXPECT_FALSE((*map.keyframe(SampleId(3))->landmarks)[0].valid());
  EXPECT_EQ(map.points.size(), 68u);
  // KF1-KF2 lost L27 and L50; KF2-KF3 lost L60.
  EXPECT_EQ(edgesOf(map, 2), (Edges{{1, 18}, {0, 15}, {3, 9}}));
}

// KF0 creates L0..L39. KF1 observes L0..L24 and creates L100..L154. Children of KF1: KF2 (L100..L119 and
// L0..L4), KF3 (L120..L139 and L115..L119, shared with KF2) and KF4 (L140..L149, only KF1's). L150..L154 are
// KF1's alone.
void applyFamily(KeyframeMapStore& store) {
  KeyframeInsertion kf0 = insertion(0);
  for (int l = 0; l < 40; ++l)
    create(kf0, l, l);
  store.apply(single(kf0));
  KeyframeInsertion kf1 = insertion(1);
  for (int l = 0; l < 25; ++l)
    observe(kf1, l, l);
  for (int l = 100; l < 155; ++l)
    create(kf1, l - 75, l);
  store.apply(single(kf1));
  KeyframeInsertion kf2 = insertion(2);
  for (int l = 100; l < 120; ++l)
    observe(kf2, l - 100, l);
  for (int l = 0; l < 5; ++l)
    observe(kf2, 20 + l, l);
  KeyframeInsertion kf3 = insertion(3);
  for (int l = 115; l < 140; ++l)
    observe(kf3, l - 115, l);
  KeyframeInsertion kf4 = insertion(4);
  for (int l = 140; l < 150; ++l)
    observe(kf4, l - 140, l);
  MapChange children;
  children.insertions = {kf2, kf3, kf4};
  store.apply(children);
}

TEST(KeyframeMapStore, RemovingAKeyframeReparentsItsChildren) {
  KeyframeMapStore store(KeyframeMapStore::Options{});
  applyFamily(store);
  const auto before = store.snapshot();
  const KeyframeMap& family = before->value;
  expectConsistent(family);
  EXPECT_EQ(family.keyframe(SampleId(1))->children,
            (std::vector<SampleId>{SampleId(2), SampleId(3), SampleId(4)}));
  EXPECT_EQ(family.keyframe(SampleId(0))->children, (std::vector<SampleId>{SampleId(1)}));

  MapChange change;
  change.removed_keyframes = {SampleId(1)};
  store.apply(change);
  const KeyframeMap& map = store.snapshot()->value;
  expectConsistent(map);
  EXPECT_EQ(map.keyframe(SampleId(1)), nullptr);
  // KF2 shares 5 with KF0 (the only candidate), then KF3 shares 5 with KF2; KF4 shares nothing with
  // anyone left and goes to KF1's parent.
  EXPECT_EQ(map.keyframe(SampleId(2))->parent, SampleId(0));
  EXPECT_EQ(map.keyframe(SampleId(3))->parent, SampleId(2));
  EXPECT_EQ(map.keyframe(SampleId(4))->parent, SampleId(0));
  EXPECT_EQ(map.keyframe(SampleId(0))->children, (std::vector<SampleId>{SampleId(2), SampleId(4)}));
  EXPECT_EQ(map.keyframe(SampleId(2))->children, (std::vector<SampleId>{SampleId(3)}));
  for (int l = 150; l < 155; ++l)
    EXPECT_EQ(map.point(LandmarkId(l)), nullptr) << l;
  EXPECT_EQ(observersOf(map, 100), (std::vector<std::uint64_t>{2}));
  EXPECT_EQ(observersOf(map, 3), (std::vector<std::uint64_t>{0, 2}));
  // Below the weight 15 the strongest partners stay linked: KF2-KF0, KF2-KF3; KF4 has no partner.
  EXPECT_EQ(edgesOf(map, 0), (Edges{{2, 5}}));
  EXPECT_EQ(edgesOf(map, 2), (Edges{{0, 5}, {3, 5}}));
  EXPECT_TRUE(map.keyframe(SampleId(4))->covisible.empty());
  EXPECT_EQ(map.newest_keyframe, SampleId(4));

  // The old version still has KF1 and its family.
  EXPECT_EQ(before->value.keyframe(SampleId(3))->parent, SampleId(1));
  expectConsistent(before->value);
}

TEST(KeyframeMapStore, KeyframesRemovedInOneBatchAreHandledInOrder) {
  KeyframeMapStore store(KeyframeMapStore::Options{});
  applyFamily(store);
  MapChange change;
  change.removed_keyframes = {SampleId(1), SampleId(2), SampleId(0), SampleId(42)};
  store.apply(change);
  const KeyframeMap& map = store.snapshot()->value;
  expectConsistent(map);
  // After KF1: KF2 and KF4 under KF0, KF3 under KF2. After KF2: KF3 shares nothing with KF0 and goes to
  // KF2's parent. KF0 is the root and stays; KF42 does not exist.
  EXPECT_EQ(map.keyframes.size(), 3u);
  EXPECT_EQ(map.keyframe(SampleId(3))->parent, SampleId(0));
  EXPECT_EQ(map.keyframe(SampleId(4))->parent, SampleId(0));
  EXPECT_EQ(map.keyframe(SampleId(0))->children, (std::vector<SampleId>{SampleId(3), SampleId(4)}));
  EXPECT_EQ(map.point(LandmarkId(100)), nullptr);
  EXPECT_EQ(observersOf(map, 3), (std::vector<std::uint64_t>{0}));
}

TEST(KeyframeMapStore, TheRootKeyframeIsNotRemovable) {
  KeyframeMapStore store(KeyframeMapStore::Options{});
  applyScenario(store);
  const auto before = store.snapshot();
  MapChange change;
  change.removed_keyframes = {SampleId(0)};
  store.apply(change);
  const auto after = store.snapshot();
  EXPECT_EQ(after->version, before->version + 1);
  EXPECT_EQ(after->value.keyframe(SampleId(0)), before->value.keyframe(SampleId(0)));
  EXPECT_EQ(dump(after->value), dump(before->value));
  const MapDifference nothing = difference(before->value, after->value);
  EXPECT_TRUE(nothing.keyframes_changed.empty() && nothing.keyframes_removed.empty() &&
              nothing.points_changed.empty() && nothing.points_removed.empty());
}

// Five keyframes; feature 0 of keyframe i has descriptor kDescriptorFlips[i] (bits flipped from one base),
// and every keypoint is detected at octave i of an 8-level 1.2 pyramid. KF0 creates L0 (feature 0) and
// L1..L20, which KF1..KF4 observe. Descriptors longer than ORB's have the flips at the end of their bits,
// so that they count only if the whole row is compared.
constexpr int kDescriptorFlips[5][2] = {{14, 126}, {0, 0}, {0, 2}, {2, 6}, {6, 14}};  // [first, last) bits

std::shared_ptr<FeatureSet> describedFeatures(int keyframe, const DescriptorKind& kind) {
  auto features = std::make_shared<FeatureSet>();
  features->descriptor_kind = kind;
  features->pyramid = ScalePyramid::make(8, 1.2f);
  features->keypoints.resize(kFeatures);
  for (auto& k : features->keypoints)
    k.octave = keyframe;
  features->descriptors = testing::widenedRows(cv::Mat(kFeatures, 32, CV_8UC1, cv::Scalar(0x5a)), kind);
  const int offset = kind.bits - 8 * kOrbDescriptorBytes;
  for (int bit = offset + kDescriptorFlips[keyframe][0]; bit < offset + kDescriptorFlips[keyframe][1]; ++bit)
    features->descriptors.at<std::uint8_t>(0, bit / 8) ^= std::uint8_t(1u << (bit % 8));
  return features;
}

void applyDescribed(KeyframeMapStore& store, const DescriptorKind& kind = kOrbDescriptorKind) {
  for (int k = 0; k < 5; ++k) {
    KeyframeInsertion in = insertion(k);
    in.sample.features = describedFeatures(k, kind);
    if (k == 0) {
      for (int l = 0; l <= 20; ++l)
        create(in, l, l);
      in.created[0].landmark.descriptor = in.sample.features->descriptors.row(0);
    } else {
      for (int l = 1; l <= 20; ++l)
        observe(in, l, l);
    }
    store.apply(single(in));
  }
}

// ORB-SLAM2's convention, counted independently: the least ((n-1)/2)-th smallest distance, self included.
int expectedDistinctive(const std::vector<cv::Mat>& rows) {
  int best = 0, best_median = 1 << 30;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    std::vector<int> distances;
    for (const auto& other : rows)
      distances.push_back(static_cast<int>(cv::norm(rows[i], other, cv::NORM_HAMMING)));
    std::sort(distances.begin(), distances.end());
    if (distances[(rows.size() - 1) / 2] < best_median) {
      best_median = distances[(rows.size() - 1) / 2];
      best = static_cast<int>(i);
    }
  }
  return best;
}

TEST(KeyframeMapStore, TheRepresentativeDescriptorIsTheMedianOne) {
  KeyframeMapStore store(KeyframeMapStore::Options{});
  applyDescribed(store);
  const KeyframeMap& initial = store.snapshot()->value;
  const auto rowOf = [&](const KeyframeMap& map, int keyframe) {
    return map.keyframe(SampleId(keyframe))->sample.features->descriptors.row(0);
  };
  EXPECT_EQ(initial.point(LandmarkId(0))->landmark.descriptor.data, rowOf(initial, 0).data);  // one observer

  MapChange observe_all;
  for (int k = 1; k < 5; ++k)
    observe_all.added_observations.push_back({LandmarkId(0), SampleId(k), 0});
  store.apply(observe_all);
  const auto all_version = store.snapshot();  // held: `all` is read after later batches
  const KeyframeMap& all = all_version->value;
  expectConsistent(all);
  // Distances from KF1's descriptor: 2, 4, 8 and 112; its median (4) is the least.
  std::vector<cv::Mat> rows;
  for (int k = 0; k < 5; ++k)
    rows.push_back(rowOf(all, k));
  ASSERT_EQ(expectedDistinctive(rows), 1);
  const cv::Mat& chosen = all.point(LandmarkId(0))->landmark.descriptor;
  EXPECT_EQ(chosen.data, rowOf(all, 1).data);  // a row of the keyframe's immutable FeatureSet
  EXPECT_EQ(chosen.rows, 1);
  EXPECT_EQ(cv::norm(chosen, rowOf(all, 1), cv::NORM_HAMMING), 0.0);

  // A position update alone keeps the descriptor.
  MapChange moved;
  moved.landmark_positions = {{LandmarkId(0), Eigen::Vector3d(0.1, 0.2, 3.0)}};
  store.apply(moved);
  EXPECT_EQ(store.snapshot()->value.point(LandmarkId(0))->landmark.descriptor.data, rowOf(all, 1).data);

  // Without KF1 the choice is among KF0, KF2, KF3, KF4 (KF2 and KF3 tie at 6: the first observer wins).
  MapChange removed;
  removed.removed_observations = {{LandmarkId(0), SampleId(1), 0}};
  store.apply(removed);
  const KeyframeMap& without = store.snapshot()->value;
  expectConsistent(without);
  ASSERT_EQ(expectedDistinctive({rows[0], rows[2], rows[3], rows[4]}), 1);
  EXPECT_EQ(without.point(LandmarkId(0))->landmark.descriptor.data, rowOf(without, 2).data);
}

TEST(KeyframeMapStore, TheRepresentativeDescriptorOfAnyBinaryKindIsTheMedianOne) {
  for (const DescriptorKind& kind : {testing::kBinary512, testing::kBinary486}) {
    SCOPED_TRACE(kind.name);
    KeyframeMapStore store(KeyframeMapStore::Options{});
    applyDescribed(store, kind);
    MapChange observe_all;
    for (int k = 1; k < 5; ++k)
      observe_all.added_observations.push_back({LandmarkId(0), SampleId(k), 0});
    store.apply(observe_all);
    const auto version = store.snapshot();
    const KeyframeMap& all = version->value;
    std::vector<cv::Mat> rows;
    for (int k = 0; k < 5; ++k)
      rows.push_back(all.keyframe(SampleId(k))->sample.features->descriptors.row(0));
    ASSERT_EQ(expectedDistinctive(rows), 1);
    const cv::Mat& chosen = all.point(LandmarkId(0))->landmark.descriptor;
    EXPECT_EQ(chosen.data, rows[1].data);  // refreshed: KF0's descriptor was the landmark's before
    EXPECT_EQ(chosen.cols, kind.bytes());
  }
}

TEST(KeyframeMapStore, DistancesAndViewingDirectionFollowEdits) {
  KeyframeMapStore store(KeyframeMapStore::Options{});
  applyDescribed(store);
  MapChange change;
  const Eigen::Vector3d position(0.4, -0.3, 6.0);
  change.added_observations = {{LandmarkId(0), SampleId(3), 0}, {LandmarkId(0), SampleId(2), 0}};
  change.keyframe_poses = {{SampleId(2), poseOf(7)}};
  change.landmark_positions = {{LandmarkId(0), position}};
  store.apply(change);
  const auto version = store.snapshot();  // held: `map` is read after the next batch
  const KeyframeMap& map = version->value;
  expectConsistent(map);
  EXPECT_EQ(map.keyframe(SampleId(2))->sample.T_world_camera.translation(), poseOf(7).translation());
  const Landmark& l0 = map.point(LandmarkId(0))->landmark;
  EXPECT_EQ(l0.position_world, position);
  const auto ray = [&](int keyframe) {
    return (position - map.keyframe(SampleId(keyframe))->sample.T_world_camera.translation()).eval();
  };
  const Eigen::Vector3d mean = (ray(0).normalized() + ray(3).normalized() + ray(2).normalized()).normalized();
  EXPECT_LT((l0.mean_viewing_direction - mean).norm(), 1e-12);
  // From the reference keyframe KF0, whose keypoints are at octave 0.
  EXPECT_EQ(l0.reference_sample, SampleId(0));
  EXPECT_NEAR(l0.max_distance, ray(0).norm(), 1e-12);
  EXPECT_NEAR(l0.min_distance, ray(0).norm() / std::pow(1.2, 7), 1e-6);

  // Without KF0's observation the first remaining observer (KF3, octave 3) becomes the reference.
  MapChange removed;
  removed.removed_observations = {{LandmarkId(0), SampleId(0), 0}};
  store.apply(removed);
  const Landmark& moved = store.snapshot()->value.point(LandmarkId(0))->landmark;
  EXPECT_EQ(moved.reference_sample, SampleId(3));
  EXPECT_NEAR(moved.max_distance, ray(3).norm() * std::pow(1.2, 3), 1e-5);
  EXPECT_NEAR(moved.min_distance, ray(3).norm() * std::pow(1.2, 3) / std::pow(1.2, 7), 1e-6);
  EXPECT_LT((moved.mean_viewing_direction - (ray(3).normalized() + ray(2).normalized()).normalized()).norm(),
            1e-12);
}

TEST(KeyframeMapStore, ABatchLeavesEarlierSnapshotsUntouched) {
  KeyframeMapStore store(KeyframeMapStore::Options{});
  applyFamily(store);
  const auto before = store.snapshot();
  const std::string content = dump(before->value);
  MapChange change;
  change.insertions.push_back(insertion(5));
  observe(change.insertions[0], 0, 120);
  create(change.insertions[0], 1, 300);
  change.statistics = {{LandmarkId(3), 2, 1}};
  ObservedLandmark added;
  added.landmark.id = LandmarkId(301);
  added.observations = {{LandmarkId(301), SampleId(0), 70}, {LandmarkId(301), SampleId(3), 70}};
  change.added_landmarks = {added};
  change.added_observations = {{LandmarkId(141), SampleId(2), 70}};
  change.fusions = {{LandmarkId(101), LandmarkId(3)}};
  change.removed_observations = {{LandmarkId(4), SampleId(0), 0}};
  change.removed_landmarks = {LandmarkId(20)};
  change.removed_keyframes = {SampleId(3)};
  change.keyframe_poses = {{SampleId(2), poseOf(9)}};
  change.landmark_positions = {{LandmarkId(110), Eigen::Vector3d(1, 2, 3)}};
  store.apply(change);
  expectConsistent(store.snapshot()->value);
  EXPECT_NE(dump(store.snapshot()->value), content);
  EXPECT_EQ(dump(before->value), content);
  expectConsistent(before->value);
}

TEST(KeyframeMapStore, DifferenceListsWhatAnInsertionTouched) {
  KeyframeMapStore store(KeyframeMapStore::Options{});
  const auto changes = scenario();
  for (int i = 0; i < 3; ++i)
    store.apply(changes[i]);
  const auto v3 = store.snapshot();
  store.apply(changes[3]);
  const MapDifference d = difference(v3->value, store.snapshot()->value);
  // KF3 is new, KF2 got an edge; L60..L69 and L0..L4 got an observation.
  EXPECT_EQ(d.keyframes_changed, (std::vector<SampleId>{SampleId(2), SampleId(3)}));
  EXPECT_TRUE(d.keyframes_removed.empty());
  std::vector<LandmarkId> observed;
  for (int l : {0, 1, 2, 3, 4, 60, 61, 62, 63, 64, 65, 66, 67, 68, 69})
    observed.push_back(LandmarkId(l));
  EXPECT_EQ(d.points_changed, observed);
  EXPECT_TRUE(d.points_removed.empty());

  MapChange removal;
  removal.removed_keyframes = {SampleId(3)};
  removal.removed_landmarks = {LandmarkId(1)};
  store.apply(removal);
  const MapDifference back = difference(v3->value, store.snapshot()->value);
  EXPECT_EQ(back.keyframes_removed, std::vector<SampleId>{});
  EXPECT_EQ(back.points_removed, (std::vector<LandmarkId>{LandmarkId(1)}));
  // KF3's observations of L0..L4 and L60..L69 are gone again, yet each is a new object; so are KF0 and KF1,
  // whose features observed L1, and KF2, which lost KF3 as a child.
  std::vector<LandmarkId> observed_but_l1 = observed;
  observed_but_l1.erase(observed_but_l1.begin() + 1);
  EXPECT_EQ(back.points_changed, observed_but_l1);
  EXPECT_EQ(back.keyframes_changed, (std::vector<SampleId>{SampleId(0), SampleId(1), SampleId(2)}));
  // Either direction: seen from the newer version, L1 is added.
  const MapDifference forward = difference(store.snapshot()->value, v3->value);
  EXPECT_EQ(forward.points_changed, observed);
  EXPECT_TRUE(forward.points_removed.empty());
  EXPECT_EQ(forward.keyframes_changed, back.keyframes_changed);
}

// Random batches over every MapChange field; after each, the map is checked against brute-force recounts,
// the previous snapshot against its content before the batch, and difference() against a full comparison.
TEST(KeyframeMapStore, RandomBatchesMatchBruteForce) {
  for (const int min_weight : {3, 15}) {
    std::mt19937 rng(20240611 + min_weight);
    const auto uniform = [&](int n) { return static_cast<int>(rng() % static_cast<unsigned>(n)); };
    KeyframeMapStore store(KeyframeMapStore::Options{.min_covisibility_weight = min_weight});
    int next_keyframe = 0, next_landmark = 0;
    const auto randomPosition = [&] {
      return Eigen::Vector3d(0.1 * uniform(40) - 2, 0.1 * uniform(40) - 2, 2 + 0.1 * uniform(40));
    };
    const auto newKeyframe = [&](const std::vector<LandmarkId>& points) {
      KeyframeInsertion in = insertion(next_keyframe);
      auto features = describedFeatures(next_keyframe % 5, kOrbDescriptorKind);
      cv::randu(features->descriptors, 0, 256);
      for (auto& k : features->keypoints)
        k.octave = uniform(8);
      in.sample.features = features;
      in.sample.T_world_camera = SE3(so3Exp(Eigen::Vector3d(0, 0.01 * uniform(20), 0)), randomPosition());
      ++next_keyframe;
      for (int i = 0, n = points.empty() ? 0 : uniform(40); i < n; ++i)
        observe(in, uniform(kFeatures + 4), static_cast<int>(points[uniform(int(points.size()))].value));
      for (int i = 0, n = 5 + uniform(20); i < n; ++i) {
        create(in, uniform(kFeatures), next_landmark);
        in.created.back().landmark.position_world = randomPosition();
        ++next_landmark;
      }
      return in;
    };

    std::vector<std::shared_ptr<const Versioned<KeyframeMap>>> history{store.snapshot()};
    for (int batch = 0; batch < 120; ++batch) {
      const auto before = store.snapshot();
      const KeyframeMap& map = before->value;
      std::vector<SampleId> keyframes;
      std::vector<LandmarkId> points;
      map.keyframes.forEach([&](const auto& k) { keyframes.push_back(k->sample.id); });
      map.points.forEach([&](const auto& p) { points.push_back(p->landmark.id); });
      const auto someKeyframe = [&] {
        return uniform(10) == 0 || keyframes.empty() ? SampleId(uniform(next_keyframe + 2))
                                                     : keyframes[uniform(int(keyframes.size()))];
      };
      const auto somePoint = [&] {
        return uniform(10) == 0 || points.empty() ? LandmarkId(uniform(next_landmark + 2))
                                                  : points[uniform(int(points.size()))];
      };

      MapChange change;
      for (int i = 0, n = keyframes.size() < 3 ? 1 : uniform(3); i < n; ++i)
        change.insertions.push_back(newKeyframe(points));
      if (!points.empty()) {
        for (int i = 0, n = uniform(4); i < n; ++i)
          change.statistics.push_back({somePoint(), std::uint32_t(uniform(5)), std::uint32_t(uniform(3))});
        for (int i = 0, n = uniform(3); i < n; ++i) {
          ObservedLandmark added;
          added.landmark.id = LandmarkId(next_landmark++);
          added.landmark.position_world = randomPosition();
          for (int o = 0, m = 1 + uniform(4); o < m; ++o)
            added.observations.push_back(
                {added.landmark.id, someKeyframe(), FeatureIndex(uniform(kFeatures + 2))});
          change.added_landmarks.push_back(added);
        }
        for (int i = 0, n = uniform(12); i < n; ++i)
          change.added_observations.push_back(
              {somePoint(), someKeyframe(), FeatureIndex(uniform(kFeatures + 2))});
        for (int i = 0, n = uniform(5); i < n; ++i) {
          // Sometimes into a landmark replaced earlier in the batch, to make chains.
          const LandmarkId kept = !change.fusions.empty() && uniform(2)
                                      ? change.fusions[uniform(int(change.fusions.size()))].replaced
                                      : somePoint();
          change.fusions.push_back({kept, somePoint()});
        }
        for (int i = 0, n = uniform(8); i < n; ++i) {
          const LandmarkId l = somePoint();
          const auto p = map.point(l);
          const SampleId s =
              p && uniform(4) ? p->observations[uniform(int(p->observations.size()))].sample : someKeyframe();
          change.removed_observations.push_back({l, s, 0});
        }
        for (int i = 0, n = uniform(3); i < n; ++i)
          change.removed_landmarks.push_back(somePoint());
        for (int i = 0, n = uniform(4) == 0 ? 1 + uniform(2) : 0; i < n; ++i)
          change.removed_keyframes.push_back(uniform(5) == 0 ? SampleId(0) : someKeyframe());
        for (int i = 0, n = uniform(4); i < n; ++i)
          change.keyframe_poses.push_back(
              {someKeyframe(), SE3(Eigen::Quaterniond::Identity(), randomPosition())});
        for (int i = 0, n = uniform(6); i < n; ++i)
          change.landmark_positions.push_back({somePoint(), randomPosition()});
      }

      const std::string content_before = dump(map);
      store.apply(change);
      const auto after = store.snapshot();
      SCOPED_TRACE("min_weight " + std::to_string(min_weight) + " batch " + std::to_string(batch));
      expectConsistent(after->value, min_weight);
      EXPECT_EQ(dump(map), content_before);
      EXPECT_EQ(after->value.newest_keyframe, SampleId(next_keyframe - 1));  // even if removed since

      // difference() against every id of both versions, between this batch and some earlier version.
      for (const auto& older : {before, history[uniform(int(history.size()))]}) {
        const KeyframeMap& a = older->value;
        const KeyframeMap& b = after->value;
        MapDifference expected;
        std::set<SampleId> keyframe_ids;
        std::set<LandmarkId> point_ids;
        a.keyframes.forEach([&](const auto& k) { keyframe_ids.insert(k->sample.id); });
        b.keyframes.forEach([&](const auto& k) { keyframe_ids.insert(k->sample.id); });
        a.points.forEach([&](const auto& p) { point_ids.insert(p->landmark.id); });
        b.points.forEach([&](const auto& p) { point_ids.insert(p->landmark.id); });
        for (const SampleId id : keyframe_ids) {
          const auto was = a.keyframe(id), is = b.keyframe(id);
          if (was != is) (is ? expected.keyframes_changed : expected.keyframes_removed).push_back(id);
        }
        for (const LandmarkId id : point_ids) {
          const auto was = a.point(id), is = b.point(id);
          if (was != is) (is ? expected.points_changed : expected.points_removed).push_back(id);
        }
        const MapDifference d = difference(a, b);
        EXPECT_EQ(d.keyframes_changed, expected.keyframes_changed);
        EXPECT_EQ(d.keyframes_removed, expected.keyframes_removed);
        EXPECT_EQ(d.points_changed, expected.points_changed);
        EXPECT_EQ(d.points_removed, expected.points_removed);
      }
      history.push_back(after);
      if (::testing::Test::HasFailure()) return;
    }
    EXPECT_GT(store.snapshot()->value.keyframes.size(), 20u);
    EXPECT_GT(store.snapshot()->value.points.size(), 256u);  // more than one chunk
  }
}

// A loop correction names the keyframes and landmarks of the version it was computed on; KF3 landed after
// that version, so it moves with its parent KF2, and unnamed landmarks move with their reference keyframe.
TEST(KeyframeMapStore, LoopCorrectionMovesWhatItDoesNotNameWithItsAnchor) {
  KeyframeMapStore store(KeyframeMapStore::Options{});
  const auto changes = scenario();
  for (int k = 0; k < 3; ++k)
    store.apply(changes[k]);
  const auto computed_on = store.snapshot();
  store.apply(changes[3]);

  const SE3 delta(so3Exp(Eigen::Vector3d(0.0, 0.0, 0.1)), Eigen::Vector3d(0.3, -0.2, 0.1));
  MapChange correction;
  correction.loop_correction = true;
  correction.keyframe_poses.push_back({SampleId(0), poseOf(0)});
  for (int k = 1; k < 3; ++k)
    correction.keyframe_poses.push_back({SampleId(k), delta * poseOf(k)});
  const Eigen::Vector3d named(1.0, 2.0, 3.0);
  correction.landmark_positions.push_back({LandmarkId(40), named});
  ASSERT_EQ(computed_on->value.correction_epoch, 0u);
  store.apply(correction);

  const KeyframeMap& map = store.snapshot()->value;
  EXPECT_EQ(map.correction_epoch, 1u);
  ASSERT_EQ(map.corrections.size(), 1u);
  const auto near = [](const SE3& a, const SE3& b) {
    return (a.translation() - b.translation()).norm() < 1e-9 && (a.inverse() * b).rotationAngle() < 1e-9;
  };
  EXPECT_TRUE(near(map.keyframe(SampleId(0))->sample.T_world_camera, poseOf(0)));
  EXPECT_TRUE(near(map.keyframe(SampleId(2))->sample.T_world_camera, delta * poseOf(2)));
  EXPECT_TRUE(near(map.keyframe(SampleId(3))->sample.T_world_camera, delta * poseOf(3)))
      << "KF3 is not in the corrected version: it follows its parent KF2";
  EXPECT_TRUE(near(map.corrections.front()->deltaOf(SampleId(3), map), delta));
  EXPECT_LT((map.point(LandmarkId(40))->landmark.position_world - named).norm(), 1e-12);
  EXPECT_LT((map.point(LandmarkId(5))->landmark.position_world - positionOf(5)).norm(), 1e-12);
  EXPECT_LT((map.point(LandmarkId(45))->landmark.position_world - delta * positionOf(45)).norm(), 1e-9);
  EXPECT_LT((map.point(LandmarkId(65))->landmark.position_world - delta * positionOf(65)).norm(), 1e-9);
}

// A keyframe the tracker built before it saw the correction lands in the corrected map moved by the
// correction of the keyframe it shares most with, together with the landmarks it creates.
TEST(KeyframeMapStore, AKeyframeBuiltBeforeACorrectionCatchesUp) {
  KeyframeMapStore store(KeyframeMapStore::Options{});
  for (const auto& change : scenario())
    store.apply(change);
  const SE3 delta(so3Exp(Eigen::Vector3d(0.05, 0.0, 0.0)), Eigen::Vector3d(0.0, 0.5, 0.0));
  MapChange correction;
  correction.loop_correction = true;
  for (int k = 1; k < 4; ++k)
    correction.keyframe_poses.push_back({SampleId(k), delta * poseOf(k)});
  store.apply(correction);

  const auto late = [&](int id, std::uint64_t epoch) {
    KeyframeInsertion in = insertion(id);
    in.correction_epoch = epoch;
    for (int l = 60; l < 70; ++l)
      observe(in, l - 60, l);
    create(in, 20, 70 + id);
    store.apply(single(in));
    return store.snapshot();
  };
  const auto before = late(4, 0);
  const KeyframeMap& map = before->value;
  const SE3 pose = map.keyframe(SampleId(4))->sample.T_world_camera;
  EXPECT_LT((pose.translation() - (delta * poseOf(4)).translation()).norm(), 1e-9);
  EXPECT_LT((map.point(LandmarkId(74))->landmark.position_world - delta * positionOf(74)).norm(), 1e-9);
  EXPECT_EQ(map.corrections.back()->deltas.count(SampleId(4)), 1u) << "its children can follow it";

  const auto after = late(5, 1);
  EXPECT_LT(
      (after->value.keyframe(SampleId(5))->sample.T_world_camera.translation() - poseOf(5).translation())
          .norm(),
      1e-12)
      << "built on the corrected map: nothing to catch up";
}

}  // namespace
}  // namespace modslam
