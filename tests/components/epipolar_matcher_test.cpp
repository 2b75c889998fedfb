#include "components/mapping/epipolar_matcher.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "components/features/orb_descriptor.hpp"
#include "core/composition/component_registry.hpp"
#include "tests/support/wide_descriptors.hpp"

namespace modslam {
namespace {

constexpr float kRotationDeg = 10.0f;  // in-plane rotation of the true matches between the keyframes
using Descriptor = std::array<std::uint8_t, 32>;

// Two keyframes of one synthetic scene: 3-D points (2-6 m in front of keyframe 1) seen by both, each with
// a feature per view (projection + up to 0.5 px noise, octaves at most one level apart, the in-plane
// rotation kRotationDeg, the point's descriptor with 0-8 bits flipped in keyframe 2), and distractors with
// random descriptors in both. Not copyable: the input points into it.
class Scene {
 public:
  explicit Scene(unsigned seed, const SE3& T_1_2 = defaultMotion(), int points = 300, int distractors = 150)
      : rng_(seed) {
    T_world_camera1 = SE3(so3Exp(Eigen::Vector3d(0.05, -0.1, 0.02)), Eigen::Vector3d(0.3, -0.2, 0.1));
    T_world_camera2 = T_world_camera1 * T_1_2;
    for (FeatureSet* f : {&features1, &features2}) {
      f->descriptor_kind = kOrbDescriptorKind;
      f->pyramid = ScalePyramid::make(8, 1.2f);
    }
    // Keyframe-2 distractors first, so true pairs do not share indices.
    for (int k = 0; k < distractors; ++k)
      addDistractor(features2);
    int made = 0;
    while (made < points) {
      const Eigen::Vector2d pixel1(uniform(20, 620), uniform(20, 460));
      const Eigen::Vector3d world = T_world_camera1 * camera.unproject(pixel1, uniform(2.0, 6.0));
      const auto pixel2 = camera.project(T_world_camera2.inverse() * world);
      if (!pixel2 || !camera.isInImage(*pixel2, 5)) continue;
      addPoint(pixel1, *pixel2);
      ++made;
    }
    for (int k = 0; k < distractors; ++k)
      addDistractor(features1);
  }
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  // 25 cm mostly sideways, with a little rotation: a typical pair of neighbouring keyframes.
  static SE3 defaultMotion() {
    return SE3(so3Exp(Eigen::Vector3d(0.02, -0.05, 0.01)), Eigen::Vector3d(0.24, 0.03, 0.05));
  }

  double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }
  int uniformInt(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng_); }

  Descriptor randomDescriptor() {
    Descriptor d;
    for (auto& byte : d)
      byte = static_cast<std::uint8_t>(uniformInt(0, 255));
    return d;
  }
  Descriptor flipped(Descriptor d, int bits) {
    std::vector<int> order(256);
    for (int b = 0; b < 256; ++b)
      order[b] = b;
    std::shuffle(order.begin(), order.end(), rng_);
    for (int k = 0; k < bits; ++k)
      d[order[k] / 8] ^= static_cast<std::uint8_t>(1u << (order[k] % 8));
    return d;
  }

  static int addFeature(FeatureSet& f, const Eigen::Vector2d& pixel, int octave, float angle,
                        const Descriptor& d) {
    Keypoint kp;
    kp.raw = kp.undistorted = pixel.cast<float>();
    kp.octave = octave;
    kp.angle_deg = angle;
    f.keypoints.push_back(kp);
    cv::Mat row(1, 32, CV_8UC1);
    std::copy(d.begin(), d.end(), row.ptr<std::uint8_t>(0));
    f.descriptors.push_back(row);
    return static_cast<int>(f.size()) - 1;
  }

  void addDistractor(FeatureSet& f) {
    addFeature(f, Eigen::Vector2d(uniform(0, 639), uniform(0, 479)), uniformInt(0, 7),
               static_cast<float>(uniform(0, 360)), randomDescriptor());
  }

  // A point's two features; returns the keyframe-1 index. Octaves stay below 6 so both fit the pyramid.
  int addPoint(const Eigen::Vector2d& pixel1, const Eigen::Vector2d& pixel2) {
    const Descriptor d = randomDescriptor();
    const int octave1 = uniformInt(0, 5);
    const int octave2 = std::clamp(octave1 + uniformInt(-1, 1), 0, 7);
    const float angle1 = static_cast<float>(uniform(0, 360));
    const float angle2 =
        std::fmod(angle1 + kRotationDeg + static_cast<float>(uniform(-3, 3)) + 360.0f, 360.0f);
    const Eigen::Vector2d noise1(uniform(-0.5, 0.5), uniform(-0.5, 0.5));
    const Eigen::Vector2d noise2(uniform(-0.5, 0.5), uniform(-0.5, 0.5));
    const int i1 = addFeature(features1, pixel1 + noise1, octave1, angle1, d);
    const int i2 = addFeature(features2, pixel2 + noise2, octave2, angle2, flipped(d, uniformInt(0, 8)));
    truth[i1] = i2;
    return i1;
  }

  EpipolarMatchInput input() const {
    EpipolarMatchInput in;
    in.features1 = &features1;
    in.features2 = &features2;
    in.camera = &camera;
    in.T_world_camera1 = T_world_camera1;
    in.T_world_camera2 = T_world_camera2;
    return in;
  }

  PinholeCamera camera{640, 480, 525.0, 525.0, 319.5, 239.5};
  SE3 T_world_camera1, T_world_camera2;
  FeatureSet features1, features2;
  std::map<int, int> truth;  // keyframe-1 feature -> its true keyframe-2 feature

 private:
  std::mt19937 rng_;
};

struct Tally {
  int correct = 0;
  int wrong = 0;
  std::set<FeatureIndex> queries, trains;
  bool one_to_one = true;
};

Tally tally(const Scene& scene, const CorrespondenceSet<C1FeatureFeature>& matches) {
  Tally t;
  for (const C1FeatureFeature& m : matches) {
    t.one_to_one = t.one_to_one && t.queries.insert(m.query).second && t.trains.insert(m.train).second;
    const auto it = scene.truth.find(static_cast<int>(m.query));
    if (it != scene.truth.end() && it->second == static_cast<int>(m.train))
      ++t.correct;
    else
      ++t.wrong;
  }
  return t;
}

TEST(EpipolarMatcher, FindsMostTruePairsWithFewWrongOnesOneToOne) {
  for (const unsigned seed : {1u, 2u, 3u}) {
    Scene scene(seed);
    EpipolarMatcher matcher(EpipolarMatcher::Options{});
    const auto matches = matcher.match(scene.input());
    const Tally t = tally(scene, matches);
    EXPECT_TRUE(t.one_to_one) << "seed " << seed;
    EXPECT_GT(t.correct, 0.8 * scene.truth.size()) << "seed " << seed;
    EXPECT_LT(t.wrong, 0.02 * matches.size()) << "seed " << seed;
    EXPECT_TRUE(std::is_sorted(matches.begin(), matches.end(),
                               [](const auto& a, const auto& b) { return a.query < b.query; }));
    for (const C1FeatureFeature& m : matches)
      EXPECT_EQ(
          m.descriptor_distance,
          hammingDistance(scene.features1.descriptors.ptr<std::uint8_t>(int(m.query)),
                          scene.features2.descriptors.ptr<std::uint8_t>(int(m.train)), kOrbDescriptorBytes));
  }
}

TEST(EpipolarMatcher, UsesAGivenGridLikeItsOwn) {
  Scene scene(4);
  const FeatureGrid grid(scene.features2, scene.camera.width(), scene.camera.height(), 16);
  EpipolarMatcher matcher(EpipolarMatcher::Options{});
  auto in = scene.input();
  const auto own = matcher.match(in);
  in.grid2 = &grid;
  const auto given = matcher.match(in);
  ASSERT_EQ(own.size(), given.size());
  for (std::size_t k = 0; k < own.size(); ++k) {
    EXPECT_EQ(own.items[k].query, given.items[k].query);
    EXPECT_EQ(own.items[k].train, given.items[k].train);
  }
}

TEST(EpipolarMatcher, RejectsLookAlikesOffTheEpipolarLine) {
  Scene scene(5);
  // 60 points whose keyframe-2 feature is a look-alike (2 bits apart) 12 px off the epipolar line, beyond
  // the 1.96 px band of octave 0; their true feature is absent.
  const SE3 T_21 = scene.T_world_camera2.inverse() * scene.T_world_camera1;
  const Eigen::Matrix3d K = scene.camera.intrinsicMatrix();
  const Eigen::Matrix3d F =
      K.inverse().transpose() * skew(T_21.translation()) * T_21.rotationMatrix() * K.inverse();
  std::set<int> decoyed;
  for (int k = 0; k < 60; ++k) {
    const Eigen::Vector2d pixel1(scene.uniform(20, 620), scene.uniform(20, 460));
    const Eigen::Vector3d world =
        scene.T_world_camera1 * scene.camera.unproject(pixel1, scene.uniform(2.0, 6.0));
    const auto pixel2 = scene.camera.project(scene.T_world_camera2.inverse() * world);
    if (!pixel2 || !scene.camera.isInImage(*pixel2, 20)) continue;
    const Descriptor d = scene.randomDescriptor();
    const int i1 = Scene::addFeature(scene.features1, pixel1, 0, 30.0f, d);
    const Eigen::Vector3d line = F * pixel1.homogeneous();
    const Eigen::Vector2d normal = line.head<2>().normalized();
    Scene::addFeature(scene.features2, *pixel2 + 12.0 * (k % 2 ? 1.0 : -1.0) * normal, 0,
                      30.0f + kRotationDeg, scene.flipped(d, 2));
    decoyed.insert(i1);
  }
  ASSERT_GT(decoyed.size(), 40u);
  EpipolarMatcher matcher(EpipolarMatcher::Options{});
  const auto matches = matcher.match(scene.input());
  for (const C1FeatureFeature& m : matches)
    EXPECT_EQ(decoyed.count(static_cast<int>(m.query)), 0u) << "feature " << m.query;
  const Tally t = tally(scene, matches);
  EXPECT_GT(t.correct, 0.8 * scene.truth.size());
  EXPECT_LT(t.wrong, 0.02 * matches.size());
}

TEST(EpipolarMatcher, RespectsTakenFeatures) {
  Scene scene(6);
  std::vector<bool> taken1(scene.features1.size()), taken2(scene.features2.size());
  for (std::size_t i = 0; i < taken1.size(); i += 3)
    taken1[i] = true;
  for (std::size_t j = 0; j < taken2.size(); j += 5)
    taken2[j] = true;
  auto in = scene.input();
  in.taken1 = &taken1;
  in.taken2 = &taken2;
  EpipolarMatcher matcher(EpipolarMatcher::Options{});
  const auto matches = matcher.match(in);
  for (const C1FeatureFeature& m : matches) {
    EXPECT_FALSE(taken1[m.query]) << m.query;
    EXPECT_FALSE(taken2[m.train]) << m.train;
  }
  int free_pairs = 0;
  for (const auto& [i1, i2] : scene.truth)
    free_pairs += !taken1[i1] && !taken2[i2];
  const Tally t = tally(scene, matches);
  EXPECT_GT(t.correct, 0.8 * free_pairs);
  // A feature whose true partner is taken finds nothing else: the distractors are far in descriptor space.
  EXPECT_LT(t.wrong, 0.02 * matches.size());
}

TEST(EpipolarMatcher, KeepsTheCloserOfTwoClaimsOnOneFeature) {
  Scene scene(7);
  // Duplicate 30 keyframe-1 features at the same pixel with a descriptor 12 bits further from the truth.
  std::map<int, int> duplicate_of;
  int k = 0;
  for (const auto& [i1, i2] : std::map<int, int>(scene.truth)) {
    if (k++ == 30) break;
    Descriptor d;
    std::copy_n(scene.features1.descriptors.ptr<std::uint8_t>(i1), 32, d.begin());
    const Keypoint kp = scene.features1.keypoints[i1];
    duplicate_of[Scene::addFeature(scene.features1, kp.undistorted.cast<double>(), kp.octave, kp.angle_deg,
                                   scene.flipped(d, 12))] = i1;
  }
  EpipolarMatcher matcher(EpipolarMatcher::Options{});
  const auto matches = matcher.match(scene.input());
  const Tally t = tally(scene, matches);
  EXPECT_TRUE(t.one_to_one);
  int originals_kept = 0;
  for (const auto& [duplicate, original] : duplicate_of) {
    EXPECT_EQ(t.queries.count(duplicate), 0u) << duplicate;
    originals_kept += t.queries.count(original);
  }
  EXPECT_GE(originals_kept, 25);
}

TEST(EpipolarMatcher, RotationHistogramDropsInconsistentPairs) {
  Scene scene(8);
  // Ten true pairs whose keyframe-2 angle is turned by a further 180 degrees.
  std::set<int> turned;
  for (const auto& [i1, i2] : scene.truth) {
    if (turned.size() == 10) break;
    float& angle = scene.features2.keypoints[i2].angle_deg;
    angle = std::fmod(angle + 180.0f, 360.0f);
    turned.insert(i1);
  }
  EpipolarMatcher checking(EpipolarMatcher::Options{});
  const Tally with = tally(scene, checking.match(scene.input()));
  for (const int i1 : turned)
    EXPECT_EQ(with.queries.count(i1), 0u) << i1;
  EpipolarMatcher unchecked(EpipolarMatcher::Options{.check_orientation = false});
  const Tally without = tally(scene, unchecked.match(scene.input()));
  int kept = 0;
  for (const int i1 : turned)
    kept += without.queries.count(i1);
  EXPECT_GE(kept, 8);
}

TEST(EpipolarMatcher, RatioTestRejectsTwinsOnTheSameLine) {
  Scene scene(12);
  // 30 points with a twin: a feature on the same epipolar line (the ray at 1.5x the depth), same octave,
  // its descriptor 5 bits from the point's while the true feature is 4 bits from it.
  std::set<int> twinned;
  while (twinned.size() < 30) {
    const Eigen::Vector2d pixel1(scene.uniform(20, 620), scene.uniform(20, 460));
    const double depth = scene.uniform(2.0, 4.0);
    const auto pixel2 = scene.camera.project(scene.T_world_camera2.inverse() * scene.T_world_camera1 *
                                             scene.camera.unproject(pixel1, depth));
    const auto twin2 = scene.camera.project(scene.T_world_camera2.inverse() * scene.T_world_camera1 *
                                            scene.camera.unproject(pixel1, 1.5 * depth));
    if (!pixel2 || !twin2 || !scene.camera.isInImage(*pixel2, 5) || !scene.camera.isInImage(*twin2, 5))
      continue;
    const Descriptor d = scene.randomDescriptor();
    const int i1 = Scene::addFeature(scene.features1, pixel1, 1, 50.0f, d);
    scene.truth[i1] =
        Scene::addFeature(scene.features2, *pixel2, 1, 50.0f + kRotationDeg, scene.flipped(d, 4));
    Scene::addFeature(scene.features2, *twin2, 1, 50.0f + kRotationDeg, scene.flipped(d, 5));
    twinned.insert(i1);
  }
  EpipolarMatcher strict(EpipolarMatcher::Options{});
  const Tally t = tally(scene, strict.match(scene.input()));
  for (const int i1 : twinned)
    EXPECT_EQ(t.queries.count(i1), 0u) << i1;
  // Without the ratio test the closer one, the true feature, wins.
  EpipolarMatcher lenient(EpipolarMatcher::Options{.ratio = 1.0f});
  const auto matches = lenient.match(scene.input());
  int correct_twinned = 0;
  for (const C1FeatureFeature& m : matches)
    correct_twinned +=
        twinned.count(static_cast<int>(m.query)) && scene.truth.at(int(m.query)) == int(m.train);
  EXPECT_GE(correct_twinned, 28);
}

TEST(EpipolarMatcher, SkipsFeaturesNearTheEpipole) {
  // Forward motion: the epipole is the principal point, where every epipolar line passes.
  Scene scene(9, SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, 0.3)));
  const Eigen::Vector2d centre(scene.camera.cx(), scene.camera.cy());
  std::set<int> central;
  for (const Eigen::Vector2d& offset :
       {Eigen::Vector2d(3, 2), Eigen::Vector2d(-4, 1), Eigen::Vector2d(2, -5)}) {
    const Eigen::Vector3d world = scene.T_world_camera1 * scene.camera.unproject(centre + offset, 4.0);
    const auto pixel2 = scene.camera.project(scene.T_world_camera2.inverse() * world);
    ASSERT_TRUE(pixel2.has_value());
    const Descriptor d = scene.randomDescriptor();
    central.insert(Scene::addFeature(scene.features1, centre + offset, 0, 40.0f, d));
    Scene::addFeature(scene.features2, *pixel2, 0, 40.0f + kRotationDeg, d);
  }
  EpipolarMatcher matcher(EpipolarMatcher::Options{});
  const auto matches = matcher.match(scene.input());
  const Tally t = tally(scene, matches);
  for (const int i1 : central)
    EXPECT_EQ(t.queries.count(i1), 0u) << i1;
  EXPECT_GT(t.correct, 0.7 * scene.truth.size());
  EXPECT_LT(t.wrong, 0.02 * matches.size());
}

TEST(EpipolarMatcher, NoBaselineNoMatches) {
  Scene scene(10);
  auto in = scene.input();
  in.T_world_camera2 = in.T_world_camera1;
  EpipolarMatcher matcher(EpipolarMatcher::Options{});
  EXPECT_TRUE(matcher.match(in).empty());
}

TEST(EpipolarMatcher, RefusesKeyframesOfDifferentKindsAndMalformedDescriptors) {
  EpipolarMatcher matcher(EpipolarMatcher::Options{});
  {
    Scene scene(11, Scene::defaultMotion(), 10, 0);
    testing::widenDescriptors(scene.features2, testing::kBinary512);
    EXPECT_THROW(matcher.match(scene.input()), std::invalid_argument);
  }
  {
    Scene scene(11, Scene::defaultMotion(), 10, 0);
    // Both say 64 bytes and hold 32.
    scene.features1.descriptor_kind.bits = scene.features2.descriptor_kind.bits = 512;
    EXPECT_THROW(matcher.match(scene.input()), std::invalid_argument);
  }
  {
    Scene scene(11, Scene::defaultMotion(), 10, 0);
    const DescriptorKind none{"none", 0, DescriptorMetric::kHamming};  // not a binary kind
    scene.features1.descriptor_kind = scene.features2.descriptor_kind = none;
    EXPECT_THROW(matcher.match(scene.input()), std::invalid_argument);
    EXPECT_FALSE(matcher.descriptorRefusal(none).empty());
  }
  EXPECT_EQ(matcher.descriptorRefusal(kOrbDescriptorKind), "");
  EXPECT_EQ(matcher.descriptorRefusal(testing::kBinary486), "");
}

TEST(EpipolarMatcher, DefaultThresholdIsOrbSlamsFiftyBitsOfOrb) {
  EXPECT_EQ(distanceInBits(EpipolarMatcher::Options{}.max_descriptor_distance, kOrbDescriptorKind), 50);
}

// 512-bit rows repeating the 256-bit ones double every distance: the same matches, at twice the distance.
// 486-bit rows change the distances unevenly, and the matcher must still find the pairs.
TEST(EpipolarMatcher, MatchesAnyBinaryDescriptorLength) {
  Scene scene(5);
  EpipolarMatcher matcher(EpipolarMatcher::Options{});
  const auto orb = matcher.match(scene.input());
  ASSERT_GT(orb.size(), 0.8 * scene.truth.size());
  {
    Scene wide(5);
    testing::widenDescriptors(wide.features1, testing::kBinary512);
    testing::widenDescriptors(wide.features2, testing::kBinary512);
    const auto matches = matcher.match(wide.input());
    ASSERT_EQ(matches.size(), orb.size());
    for (std::size_t k = 0; k < matches.size(); ++k) {
      EXPECT_EQ(matches.items[k].query, orb.items[k].query);
      EXPECT_EQ(matches.items[k].train, orb.items[k].train);
      EXPECT_EQ(matches.items[k].descriptor_distance, 2 * orb.items[k].descriptor_distance);
    }
  }
  {
    Scene wide(5);
    testing::widenDescriptors(wide.features1, testing::kBinary486);
    testing::widenDescriptors(wide.features2, testing::kBinary486);
    const auto matches = matcher.match(wide.input());
    const Tally t = tally(wide, matches);
    EXPECT_TRUE(t.one_to_one);
    EXPECT_GT(t.correct, 0.8 * wide.truth.size());
    EXPECT_LT(t.wrong, 0.02 * matches.size());
    for (const C1FeatureFeature& m : matches)
      EXPECT_EQ(m.descriptor_distance,
                hammingDistance(wide.features1.descriptors.ptr<std::uint8_t>(int(m.query)),
                                wide.features2.descriptors.ptr<std::uint8_t>(int(m.train)), 61));
  }
}

TEST(EpipolarMatcher, ParametersAreReadAndBadValuesRejectedNamingTheKey) {
  for (const char* yaml : {"{max_descriptor_distance: 0}", "{max_descriptor_distance: 1.01}", "{ratio: 0}",
                           "{ratio: 1.5}", "{chi2_epipolar: 0}", "{min_depth: 0}", "{max_depth: 0.05}"}) {
    Parameters parameters(YAML::Load(yaml), "mapping.epipolar");
    const std::string key = YAML::Load(yaml).begin()->first.as<std::string>();
    try {
      EpipolarMatcher matcher(parameters);
      ADD_FAILURE() << yaml << " was accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("mapping.epipolar." + key), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(EpipolarMatcher(EpipolarMatcher::Options{.ratio = 2}), ConfigError);
  // A bit count from before the thresholds became fractions fails loudly, saying so.
  Parameters old_bits(YAML::Load("{max_descriptor_distance: 50}"), "mapping.epipolar");
  try {
    EpipolarMatcher matcher(old_bits);
    ADD_FAILURE() << "50 bits were accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("fraction"), std::string::npos) << e.what();
  }
}

TEST(EpipolarMatcher, IsBuiltFromACompositionByName) {
  using Interface = CComponent<EpipolarMatchInput, C1FeatureFeature>;
  const auto names = builtinComponents().names<Interface>();
  EXPECT_NE(std::find(names.begin(), names.end(), "epipolar_matcher"), names.end());

  auto composition = Composition::parse(R"(
mapping:
  epipolar: {component: epipolar_matcher, params: {max_descriptor_distance: 0.15, check_orientation: false}}
)");
  auto component = builtinComponents().create<Interface>(composition.slot("mapping", "epipolar"));
  auto* matcher = dynamic_cast<EpipolarMatcher*>(component.get());
  ASSERT_NE(matcher, nullptr);
  EXPECT_EQ(matcher->options().max_descriptor_distance, 0.15);
  EXPECT_FALSE(matcher->options().check_orientation);

  auto misspelt =
      Composition::parse("mapping:\n  epipolar: {component: epipolar_matcher, params: {ratios: 0.7}}\n");
  EXPECT_THROW(builtinComponents().create<Interface>(misspelt.slot("mapping", "epipolar")), ConfigError);
}

}  // namespace
}  // namespace modslam
