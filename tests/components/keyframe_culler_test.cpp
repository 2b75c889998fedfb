#include "components/mapping/keyframe_culler.hpp"

#include <algorithm>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "core/composition/component_registry.hpp"

namespace modslam {
namespace {

// Builds a KeyframeMap by hand: keyframes with their spanning-tree parent and covisible list, and landmarks
// observed by features of given octave and depth, registered both ways.
class MapBuilder {
 public:
  static constexpr int kRoot = -1;

  MapBuilder& keyframe(int id, int parent, std::vector<int> covisible = {}) {
    Data& data = keyframes_[id];
    data.parent = parent == kRoot ? SampleId() : SampleId(parent);
    data.covisible = std::move(covisible);
    return *this;
  }

  // A new feature of `keyframe` observing `landmark`.
  void observe(int keyframe, int landmark, int octave = 0, float depth = -1) {
    Data& data = keyframes_.at(keyframe);
    data.features.keypoints.push_back(keypoint(octave));
    data.features.depth.push_back(depth);
    const auto feature = static_cast<FeatureIndex>(data.features.size() - 1);
    data.landmarks.push_back(LandmarkId(landmark));
    observations_[landmark].push_back(C5LandmarkSample{LandmarkId(landmark), SampleId(keyframe), feature});
  }
  // `landmark` observed by every keyframe of `keyframes`, all at `octave`.
  void observeBy(const std::vector<int>& keyframes, int landmark, int octave = 0, float depth = -1) {
    for (const int k : keyframes)
      observe(k, landmark, octave, depth);
  }
  // A feature without landmark.
  void bare(int keyframe) {
    Data& data = keyframes_.at(keyframe);
    data.features.keypoints.push_back(keypoint(0));
    data.features.depth.push_back(-1);
    data.landmarks.emplace_back();
  }

  // The culler reads only octaves; pixels are zero rather than left uninitialised.
  static Keypoint keypoint(int octave) {
    Keypoint kp;
    kp.raw = kp.undistorted = Eigen::Vector2f::Zero();
    kp.octave = octave;
    return kp;
  }

  KeyframeMap build() const {
    KeyframeMap map;
    PersistentTable<SampleId, Keyframe>::Editor keyframes(map.keyframes);
    PersistentTable<LandmarkId, MapPoint>::Editor points(map.points);
    for (const auto& [id, data] : keyframes_) {
      Keyframe keyframe;
      keyframe.sample.id = SampleId(id);
      keyframe.sample.features = std::make_shared<const FeatureSet>(data.features);
      keyframe.landmarks = std::make_shared<const std::vector<LandmarkId>>(data.landmarks);
      for (const int other : data.covisible)
        keyframe.covisible.push_back(CovisibleKeyframe{SampleId(other), 20});
      keyframe.parent = data.parent;
      keyframes.set(keyframe.sample.id, std::make_shared<const Keyframe>(std::move(keyframe)));
    }
    for (const auto& [id, observations] : observations_) {
      MapPoint point;
      point.landmark.id = LandmarkId(id);
      point.observations = observations;
      points.set(point.landmark.id, std::make_shared<const MapPoint>(std::move(point)));
    }
    map.keyframes = std::move(keyframes).commit();
    map.points = std::move(points).commit();
    return map;
  }

 private:
  struct Data {
    SampleId parent;
    std::vector<int> covisible;
    FeatureSet features;
    std::vector<LandmarkId> landmarks;
  };
  std::map<int, Data> keyframes_;
  std::map<int, std::vector<C5LandmarkSample>> observations_;
};

// Keyframe 9 is the current one; `candidates` are its covisible keyframes. Keyframes 0 (the root) to 8 exist.
MapBuilder scene(std::vector<int> candidates) {
  MapBuilder b;
  b.keyframe(0, MapBuilder::kRoot);
  for (int k = 1; k < 9; ++k)
    b.keyframe(k, 0);
  b.keyframe(9, 8, std::move(candidates));
  return b;
}

std::vector<std::uint64_t> culled(const KeyframeMap& map, double close_depth = 0,
                                  const KeyframeCuller::Options& options = {}) {
  KeyframeCuller culler(options);
  KeyframeCullingInput in;
  in.map = &map;
  in.current_keyframe = SampleId(9);
  in.close_depth = close_depth;
  const DataSetChange change = culler.decide(in);
  EXPECT_TRUE(change.remove_landmarks.empty());
  EXPECT_FALSE(change.insert_current_sample);
  std::vector<std::uint64_t> ids;
  for (const SampleId s : change.remove_samples)
    ids.push_back(s.value);
  return ids;
}

const std::vector<std::uint64_t> kNone;
const std::vector<std::uint64_t> kFirst{1};

TEST(KeyframeCuller, CullsOnlyWhenStrictlyMoreThanTheRedundantFraction) {
  for (const int redundant : {18, 19}) {
    MapBuilder b = scene({1});
    for (int l = 0; l < 20; ++l)
      b.observeBy(l < redundant ? std::vector<int>{1, 2, 3, 4} : std::vector<int>{1, 2, 3}, l);
    b.bare(1);  // features without landmark do not count
    // 18 of 20 is exactly 0.9: kept; 19 of 20 culled.
    EXPECT_EQ(culled(b.build()), redundant == 19 ? kFirst : kNone) << redundant;
  }
  // The fraction is a parameter.
  MapBuilder b = scene({1});
  for (int l = 0; l < 20; ++l)
    b.observeBy(l < 15 ? std::vector<int>{1, 2, 3, 4} : std::vector<int>{1}, l);
  EXPECT_EQ(culled(b.build(), 0, {.redundancy = 0.7}), kFirst);
  EXPECT_EQ(culled(b.build(), 0, {.redundancy = 0.75}), kNone);
}

TEST(KeyframeCuller, NeedsMinObserversOtherKeyframes) {
  MapBuilder b = scene({1});
  for (int l = 0; l < 10; ++l)
    b.observeBy({1, 2, 3}, l);  // two others
  const KeyframeMap map = b.build();
  EXPECT_EQ(culled(map), kNone);
  EXPECT_EQ(culled(map, 0, {.min_observers = 2}), kFirst);
}

TEST(KeyframeCuller, CountsOnlyObserversAtTheSameOrAFinerScale) {
  // Keyframe 1 sees the landmarks at octave 2; the others at `octave`. One octave coarser still counts.
  for (const int octave : {0, 3, 4}) {
    MapBuilder b = scene({1});
    for (int l = 0; l < 10; ++l) {
      b.observe(1, l, 2);
      b.observeBy({2, 3, 4}, l, octave);
    }
    EXPECT_EQ(culled(b.build()), octave <= 3 ? kFirst : kNone) << octave;
  }
  // Mixed: two coarse observers and three fine ones are enough.
  MapBuilder b = scene({1});
  for (int l = 0; l < 10; ++l) {
    b.observe(1, l, 2);
    b.observeBy({2, 3}, l, 5);
    b.observeBy({4, 5, 6}, l, 1);
  }
  EXPECT_EQ(culled(b.build()), kFirst);
}

TEST(KeyframeCuller, NeverCullsTheRootOrTheCurrentKeyframe) {
  MapBuilder b = scene({0, 9});
  for (int l = 0; l < 10; ++l)
    b.observeBy({0, 9, 2, 3, 4}, l);
  EXPECT_EQ(culled(b.build()), kNone);
  // The same keyframe with a parent is culled.
  b.keyframe(0, 5, {});
  EXPECT_EQ(culled(b.build()), (std::vector<std::uint64_t>{0}));
}

TEST(KeyframeCuller, CountsOnlyCloseLandmarksWhenAskedTo) {
  MapBuilder b = scene({1});
  for (int l = 0; l < 10; ++l) {
    b.observe(1, l, 0, l == 0 ? 3.0f : 2.0f);  // close, one exactly at the bound
    b.observeBy({2, 3, 4}, l);
  }
  for (int l = 10; l < 20; ++l)
    b.observe(1, l, 0, 5.0f);  // far, seen by nobody else
  for (int l = 20; l < 25; ++l)
    b.observe(1, l, 0, -1.0f);  // no depth, seen by nobody else
  b.observe(1, 25, 0, 0.0f);
  const KeyframeMap map = b.build();
  EXPECT_EQ(culled(map, 3.0), kFirst);
  EXPECT_EQ(culled(map, 0.0), kNone) << "10 of 26";
  EXPECT_EQ(culled(map, 1.5), kNone) << "no close landmark at all";
}

TEST(KeyframeCuller, ACulledKeyframeNoLongerVouchesForAnother) {
  // 1 and 2 see the same landmarks, each with 3 other observers only while the other one counts.
  MapBuilder b = scene({2, 1});
  for (int l = 0; l < 10; ++l)
    b.observeBy({1, 2, 3, 4}, l);
  EXPECT_EQ(culled(b.build()), kFirst) << "judged in id order: 1 goes, then 2 has only 3 and 4";
}

TEST(KeyframeCuller, JudgesCandidatesIndependentlyOtherwiseAndReportsThemSorted) {
  MapBuilder b = scene({6, 3, 1, 6, 2});
  for (int l = 0; l < 10; ++l) {
    b.observeBy({1, 5, 7, 8}, l);
    b.observeBy({3, 5, 7, 8}, 100 + l);
    b.observeBy({6, 5, 7, 8}, 200 + l);
  }
  b.observe(2, 300);  // keyframe 2 is seen alone
  KeyframeCuller culler(KeyframeCuller::Options{});
  const KeyframeMap map = b.build();
  KeyframeCullingInput in;
  in.map = &map;
  in.current_keyframe = SampleId(9);
  const DataSetChange change = culler.decide(in);
  std::vector<std::uint64_t> ids;
  for (const SampleId s : change.remove_samples)
    ids.push_back(s.value);
  EXPECT_EQ(ids, (std::vector<std::uint64_t>{1, 3, 6}));
  EXPECT_NE(change.reason.find("culled 3 of 4"), std::string::npos) << change.reason;
}

TEST(KeyframeCuller, SkipsKeyframesWithoutLandmarksAndUnknownIds) {
  MapBuilder b = scene({1, 42});
  b.bare(1);
  EXPECT_EQ(culled(b.build()), kNone);

  KeyframeCuller culler(KeyframeCuller::Options{});
  const KeyframeMap map = b.build();
  KeyframeCullingInput in;
  in.map = &map;
  in.current_keyframe = SampleId(77);
  const DataSetChange change = culler.decide(in);
  EXPECT_TRUE(change.empty());
  in.map = nullptr;
  EXPECT_THROW(culler.decide(in), std::invalid_argument);
}

TEST(KeyframeCuller, ParametersAreReadAndBadValuesRejectedNamingTheKey) {
  for (const char* yaml : {"{redundancy: 0}", "{redundancy: 1.1}", "{min_observers: 0}"}) {
    Parameters parameters(YAML::Load(yaml), "mapping.keyframe_culling");
    const std::string key = YAML::Load(yaml).begin()->first.as<std::string>();
    try {
      KeyframeCuller culler(parameters);
      ADD_FAILURE() << yaml << " was accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("mapping.keyframe_culling." + key), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(KeyframeCuller(KeyframeCuller::Options{.redundancy = 2}), ConfigError);
}

TEST(KeyframeCuller, IsBuiltFromACompositionByName) {
  using Interface = DMComponent<KeyframeCullingInput>;
  const auto names = builtinComponents().names<Interface>();
  EXPECT_NE(std::find(names.begin(), names.end(), "redundant_keyframe_culler"), names.end());

  auto composition = Composition::parse(R"(
mapping:
  keyframe_culling: {component: redundant_keyframe_culler, params: {redundancy: 0.8, min_observers: 2}}
)");
  auto component = builtinComponents().create<Interface>(composition.slot("mapping", "keyframe_culling"));
  auto* culler = dynamic_cast<KeyframeCuller*>(component.get());
  ASSERT_NE(culler, nullptr);
  EXPECT_EQ(culler->options().redundancy, 0.8);
  EXPECT_EQ(culler->options().min_observers, 2);

  auto misspelt = Composition::parse(
      "mapping:\n  keyframe_culling: {component: redundant_keyframe_culler, params: {observers: 2}}\n");
  EXPECT_THROW(builtinComponents().create<Interface>(misspelt.slot("mapping", "keyframe_culling")),
               ConfigError);
}

}  // namespace
}  // namespace modslam
