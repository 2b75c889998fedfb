#include "components/mapping/landmark_culler.hpp"

#include <algorithm>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "core/composition/component_registry.hpp"

namespace modslam {
namespace {

struct PointSpec {
  std::uint64_t id;
  int observations = 3;  // keyframes observing it
  std::uint32_t visible = 10;
  std::uint32_t found = 10;
};

// A map holding only the given landmarks; their observations name keyframes 0, 1, ... (the culler reads only
// how many there are).
KeyframeMap mapOf(const std::vector<PointSpec>& specs) {
  KeyframeMap map;
  PersistentTable<LandmarkId, MapPoint>::Editor points(map.points);
  for (const PointSpec& spec : specs) {
    MapPoint point;
    point.landmark.id = LandmarkId(spec.id);
    point.landmark.visible_count = spec.visible;
    point.landmark.found_count = spec.found;
    for (int k = 0; k < spec.observations; ++k)
      point.observations.push_back(C5LandmarkSample{point.landmark.id, SampleId(k), 0});
    points.set(point.landmark.id, std::make_shared<const MapPoint>(std::move(point)));
  }
  map.points = std::move(points).commit();
  return map;
}

LandmarkCullingInput inputFor(const KeyframeMap& map, std::uint64_t current,
                              std::vector<std::pair<LandmarkId, SampleId>> created = {}) {
  LandmarkCullingInput in;
  in.map = &map;
  in.current_keyframe = SampleId(current);
  in.created = std::move(created);
  return in;
}

std::vector<std::uint64_t> removed(const DataSetChange& change) {
  std::vector<std::uint64_t> ids;
  for (const LandmarkId l : change.remove_landmarks)
    ids.push_back(l.value);
  return ids;
}

TEST(LandmarkCuller, RemovesLandmarksTrackingRarelyFindsAtAnyAge) {
  const KeyframeMap map = mapOf({{1, 3, 100, 24}, {2, 3, 100, 26}, {3, 3, 4, 1}});
  LandmarkCuller culler(LandmarkCuller::Options{});
  const DataSetChange change = culler.decide(inputFor(
      map, 5, {{LandmarkId(1), SampleId(5)}, {LandmarkId(2), SampleId(5)}, {LandmarkId(3), SampleId(5)}}));
  // 0.24 is below 0.25, 0.26 is not, and exactly 0.25 is kept.
  EXPECT_EQ(removed(change), (std::vector<std::uint64_t>{1}));
  EXPECT_EQ(culler.watched(), 2u);
  EXPECT_FALSE(change.insert_current_sample);
  EXPECT_TRUE(change.remove_samples.empty());
}

TEST(LandmarkCuller, RemovesLandmarksFewKeyframesObserveFromTwoKeyframesOn) {
  LandmarkCuller culler(LandmarkCuller::Options{});
  const KeyframeMap map = mapOf({{1, 2}, {2, 3}});
  EXPECT_TRUE(culler.decide(inputFor(map, 5, {{LandmarkId(1), SampleId(5)}, {LandmarkId(2), SampleId(5)}}))
                  .remove_landmarks.empty());
  EXPECT_TRUE(culler.decide(inputFor(map, 6)).remove_landmarks.empty()) << "age 1: still gathering";
  EXPECT_EQ(removed(culler.decide(inputFor(map, 7))), (std::vector<std::uint64_t>{1})) << "age 2";
  EXPECT_EQ(culler.watched(), 1u);

  // With min_observations 2, two keyframes are enough.
  LandmarkCuller lenient(LandmarkCuller::Options{.min_observations = 2});
  lenient.decide(inputFor(map, 5, {{LandmarkId(1), SampleId(5)}}));
  EXPECT_TRUE(lenient.decide(inputFor(map, 7)).remove_landmarks.empty());
}

TEST(LandmarkCuller, ReleasesLandmarksOnceWatchedForLongEnough) {
  LandmarkCuller culler(LandmarkCuller::Options{});
  const KeyframeMap good = mapOf({{1, 3}});
  culler.decide(inputFor(good, 5, {{LandmarkId(1), SampleId(5)}}));
  culler.decide(inputFor(good, 7));
  EXPECT_EQ(culler.watched(), 1u) << "age 2: still on probation";
  EXPECT_TRUE(culler.decide(inputFor(good, 8)).remove_landmarks.empty());
  EXPECT_EQ(culler.watched(), 0u) << "age 3: released";
  // Released landmarks are not judged again, however they fare later.
  const KeyframeMap bad = mapOf({{1, 1, 100, 1}});
  EXPECT_TRUE(culler.decide(inputFor(bad, 9)).remove_landmarks.empty());

  // The judgement comes first: a landmark failing a rule at the release age is removed, not released.
  LandmarkCuller other(LandmarkCuller::Options{});
  other.decide(inputFor(good, 5, {{LandmarkId(1), SampleId(5)}}));
  EXPECT_EQ(removed(other.decide(inputFor(bad, 8))), (std::vector<std::uint64_t>{1}));

  // A longer probation keeps judging.
  LandmarkCuller patient(LandmarkCuller::Options{.watch_keyframes = 5});
  patient.decide(inputFor(good, 5, {{LandmarkId(1), SampleId(5)}}));
  patient.decide(inputFor(good, 8));
  EXPECT_EQ(patient.watched(), 1u);
  EXPECT_EQ(removed(patient.decide(inputFor(bad, 9))), (std::vector<std::uint64_t>{1}));
}

TEST(LandmarkCuller, StopsWatchingLandmarksGoneFromTheMap) {
  LandmarkCuller culler(LandmarkCuller::Options{});
  const KeyframeMap map = mapOf({{1, 3}});
  const DataSetChange change =
      culler.decide(inputFor(map, 5, {{LandmarkId(1), SampleId(5)}, {LandmarkId(2), SampleId(5)}}));
  EXPECT_TRUE(change.remove_landmarks.empty());
  EXPECT_EQ(culler.watched(), 1u);
  EXPECT_NE(change.reason.find("gone 1"), std::string::npos) << change.reason;
}

TEST(LandmarkCuller, AgesFromTheCreatingKeyframe) {
  // Created by keyframe 3 (e.g. triangulated there) but reported at keyframe 5: already two keyframes old.
  LandmarkCuller culler(LandmarkCuller::Options{});
  const KeyframeMap map = mapOf({{1, 2}});
  EXPECT_EQ(removed(culler.decide(inputFor(map, 5, {{LandmarkId(1), SampleId(3)}}))),
            (std::vector<std::uint64_t>{1}));
}

TEST(LandmarkCuller, ReportsRemovalsSortedWithCountsPerRule) {
  LandmarkCuller culler(LandmarkCuller::Options{});
  const KeyframeMap map = mapOf({{9, 1}, {4, 3, 10, 1}, {6, 3}, {2, 1}});
  const DataSetChange change = culler.decide(inputFor(map, 7,
                                                      {{LandmarkId(9), SampleId(5)},
                                                       {LandmarkId(4), SampleId(7)},
                                                       {LandmarkId(6), SampleId(4)},
                                                       {LandmarkId(2), SampleId(7)}}));
  EXPECT_EQ(removed(change), (std::vector<std::uint64_t>{4, 9}));
  EXPECT_NE(change.reason.find("removed 2"), std::string::npos) << change.reason;
  EXPECT_NE(change.reason.find("1 found ratio"), std::string::npos) << change.reason;
  EXPECT_NE(change.reason.find("1 observations"), std::string::npos) << change.reason;
  EXPECT_NE(change.reason.find("released 1"), std::string::npos) << change.reason;
  EXPECT_EQ(culler.watched(), 1u);  // landmark 2, created by the current keyframe
}

TEST(LandmarkCuller, RefusesMissingInputs) {
  LandmarkCuller culler(LandmarkCuller::Options{});
  const KeyframeMap map = mapOf({});
  LandmarkCullingInput no_map = inputFor(map, 1);
  no_map.map = nullptr;
  EXPECT_THROW(culler.decide(no_map), std::invalid_argument);
  EXPECT_THROW(culler.decide(inputFor(map, SampleId::kInvalid)), std::invalid_argument);
  EXPECT_THROW(culler.decide(inputFor(map, 1, {{LandmarkId(), SampleId(1)}})), std::invalid_argument);
  EXPECT_THROW(culler.decide(inputFor(map, 1, {{LandmarkId(1), SampleId()}})), std::invalid_argument);
}

TEST(LandmarkCuller, ParametersAreReadAndBadValuesRejectedNamingTheKey) {
  for (const char* yaml : {"{min_found_ratio: -0.1}", "{min_found_ratio: 1.5}", "{min_observations: 0}",
                           "{watch_keyframes: 0}"}) {
    Parameters parameters(YAML::Load(yaml), "mapping.landmark_culling");
    const std::string key = YAML::Load(yaml).begin()->first.as<std::string>();
    try {
      LandmarkCuller culler(parameters);
      ADD_FAILURE() << yaml << " was accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("mapping.landmark_culling." + key), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(LandmarkCuller(LandmarkCuller::Options{.min_observations = 0}), ConfigError);
}

TEST(LandmarkCuller, IsBuiltFromACompositionByName) {
  using Interface = DMComponent<LandmarkCullingInput>;
  const auto names = builtinComponents().names<Interface>();
  EXPECT_NE(std::find(names.begin(), names.end(), "recent_landmark_culler"), names.end());

  auto composition = Composition::parse(R"(
mapping:
  landmark_culling:
    component: recent_landmark_culler
    params: {min_found_ratio: 0.3, min_observations: 2, watch_keyframes: 4}
)");
  auto component = builtinComponents().create<Interface>(composition.slot("mapping", "landmark_culling"));
  auto* culler = dynamic_cast<LandmarkCuller*>(component.get());
  ASSERT_NE(culler, nullptr);
  EXPECT_EQ(culler->options().min_found_ratio, 0.3);
  EXPECT_EQ(culler->options().min_observations, 2);
  EXPECT_EQ(culler->options().watch_keyframes, 4);
  EXPECT_EQ(culler->watched(), 0u);

  auto misspelt = Composition::parse(
      "mapping:\n  landmark_culling: {component: recent_landmark_culler, params: {min_ratio: 0.3}}\n");
  EXPECT_THROW(builtinComponents().create<Interface>(misspelt.slot("mapping", "landmark_culling")),
               ConfigError);
}

}  // namespace
}  // namespace modslam
