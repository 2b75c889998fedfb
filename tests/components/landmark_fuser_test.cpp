#include "components/mapping/landmark_fuser.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "components/features/orb_descriptor.hpp"
#include "core/composition/component_registry.hpp"
#include "tests/support/wide_descriptors.hpp"

namespace modslam {
namespace {

constexpr double kPi = 3.14159265358979323846;
using Descriptor = std::array<std::uint8_t, 32>;

// The target keyframe of a fusion: its features (undistorted pixels, octaves, descriptors, right_u) and the
// candidate landmarks projected into it. Not copyable: the candidates point at descriptors stored here.
class Scene {
 public:
  explicit Scene(unsigned seed = 1) : rng_(seed) {
    features.descriptor_kind = kOrbDescriptorKind;
    features.pyramid = ScalePyramid::make(8, 1.2f);
  }
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }
  int uniformInt(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng_); }

  Descriptor randomDescriptor() {
    Descriptor d;
    for (auto& byte : d)
      byte = static_cast<std::uint8_t>(uniformInt(0, 255));
    return d;
  }
  // `d` with its first `bits` bits flipped: exactly `bits` from the original.
  static Descriptor flipped(Descriptor d, int bits) {
    for (int b = 0; b < bits; ++b)
      d[b / 8] ^= static_cast<std::uint8_t>(1u << (b % 8));
    return d;
  }

  // The world point seen at `pixel` and `depth` by the target keyframe.
  Eigen::Vector3d worldAt(const Eigen::Vector2d& pixel, double depth) const {
    return T_world_camera * camera.unproject(pixel, depth);
  }

  FeatureIndex addFeature(const Eigen::Vector2d& pixel, int octave, const Descriptor& d, float right_u = -1) {
    Keypoint kp;
    kp.raw = kp.undistorted = pixel.cast<float>();
    kp.octave = octave;
    features.keypoints.push_back(kp);
    features.right_u.push_back(right_u);
    features.depth.push_back(right_u >= 0 ? static_cast<float>(bf / (pixel.x() - right_u)) : -1.0f);
    cv::Mat row(1, 32, CV_8UC1);
    std::copy(d.begin(), d.end(), row.ptr<std::uint8_t>(0));
    features.descriptors.push_back(row);
    return static_cast<FeatureIndex>(features.size() - 1);
  }

  // A candidate whose scale range makes `octave` the predicted one at its current distance, seen before
  // straight along its current viewing ray.
  ProjectionCandidate& addCandidate(std::uint64_t landmark, const Eigen::Vector3d& world, const Descriptor& d,
                                    int octave = 0) {
    descriptors_.push_back(d);
    ProjectionCandidate c;
    c.landmark = LandmarkId(landmark);
    c.position_world = world;
    c.descriptor = descriptors_.back().data();
    const Eigen::Vector3d ray = world - T_world_camera.translation();
    // Slightly below distance * scale so the predicted level, ceil(log(ratio) / log(1.2)), is `octave`.
    c.max_distance = ray.norm() * features.pyramid.scale[octave] * 0.99;
    c.min_distance = c.max_distance / features.pyramid.scale.back();
    c.viewing_direction = ray.normalized();
    candidates.push_back(c);
    return candidates.back();
  }

  LandmarkFusionInput input() const {
    LandmarkFusionInput in;
    in.features = &features;
    in.camera = &camera;
    in.bf = bf;
    in.T_world_camera = T_world_camera;
    in.candidates = &candidates;
    return in;
  }

  // One landmark at `pixel` (depth 3 m) and its candidate; the caller adds the feature(s).
  ProjectionCandidate& single(const Descriptor& d, int octave = 0) {
    return addCandidate(7, worldAt(Eigen::Vector2d(300, 200), 3.0), d, octave);
  }

  PinholeCamera camera{640, 480, 525.0, 525.0, 319.5, 239.5};
  SE3 T_world_camera{so3Exp(Eigen::Vector3d(0.05, -0.1, 0.02)), Eigen::Vector3d(0.3, -0.2, 0.1)};
  double bf = 0;
  FeatureSet features;
  std::vector<ProjectionCandidate> candidates;

 private:
  std::mt19937 rng_;
  std::deque<Descriptor> descriptors_;  // a deque keeps the candidates' descriptor pointers valid
};

LandmarkFuser defaultFuser() {
  return LandmarkFuser(LandmarkFuser::Options{});
}

// Re-describes the scene's features and candidates as `kind` (testing::widenedRows); the candidates'
// descriptors then point into `storage`.
void widen(Scene& scene, const DescriptorKind& kind, cv::Mat& storage) {
  cv::Mat rows(static_cast<int>(scene.candidates.size()), kOrbDescriptorBytes, CV_8UC1);
  for (std::size_t i = 0; i < scene.candidates.size(); ++i)
    std::copy_n(scene.candidates[i].descriptor, kOrbDescriptorBytes, rows.ptr<std::uint8_t>(int(i)));
  storage = testing::widenedRows(rows, kind);
  for (std::size_t i = 0; i < scene.candidates.size(); ++i)
    scene.candidates[i].descriptor = storage.ptr<std::uint8_t>(int(i));
  testing::widenDescriptors(scene.features, kind);
}

// Whether the fuser matches landmark 7 to feature `feature` (and nothing else).
bool matchesSingle(LandmarkFuser& fuser, const Scene& scene, FeatureIndex feature = 0) {
  const auto out = fuser.match(scene.input());
  return out.size() == 1 && out.items[0].feature == feature && out.items[0].landmark == LandmarkId(7);
}

TEST(LandmarkFuser, MatchesEachLandmarkToTheFeatureAtItsProjection) {
  Scene scene(3);
  std::map<std::uint64_t, FeatureIndex> truth;
  for (int k = 0; k < 100; ++k)
    scene.addFeature(Eigen::Vector2d(scene.uniform(0, 639), scene.uniform(0, 479)), scene.uniformInt(0, 7),
                     scene.randomDescriptor());
  for (std::uint64_t l = 0; l < 200; ++l) {
    const Eigen::Vector2d pixel(scene.uniform(10, 630), scene.uniform(10, 470));
    const int octave = scene.uniformInt(0, 6);
    const Descriptor d = scene.randomDescriptor();
    scene.addCandidate(l, scene.worldAt(pixel, scene.uniform(1.0, 8.0)), d, octave);
    // Within half a pixel of the projection, at the predicted octave or one finer.
    const Eigen::Vector2d noise(scene.uniform(-0.5, 0.5), scene.uniform(-0.5, 0.5));
    truth[l] = scene.addFeature(pixel + noise, std::max(0, octave - scene.uniformInt(0, 1)),
                                Scene::flipped(d, scene.uniformInt(0, 40)));
  }

  LandmarkFuser fuser = defaultFuser();
  const auto out = fuser.match(scene.input());
  ASSERT_EQ(out.size(), truth.size());
  std::set<std::uint64_t> landmarks;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const C2FeatureLandmark& m = out.items[i];
    EXPECT_EQ(truth.at(m.landmark.value), m.feature);
    EXPECT_TRUE(landmarks.insert(m.landmark.value).second);
    EXPECT_LE(m.descriptor_distance, 40.0f);
    if (i > 0) {
      EXPECT_LT(out.items[i - 1].feature, m.feature) << "ordered by feature, one landmark each";
    }
  }

  // A grid handed in gives the same answer as the one the fuser builds.
  const FeatureGrid grid(scene.features, scene.camera.width(), scene.camera.height());
  LandmarkFusionInput with_grid = scene.input();
  with_grid.grid = &grid;
  const auto again = fuser.match(with_grid);
  ASSERT_EQ(again.size(), out.size());
  for (std::size_t i = 0; i < out.size(); ++i) {
    EXPECT_EQ(again.items[i].feature, out.items[i].feature);
    EXPECT_EQ(again.items[i].landmark, out.items[i].landmark);
  }
}

TEST(LandmarkFuser, AcceptsDescriptorsUpToTheThresholdOnly) {
  for (const int bits : {0, 50, 51}) {
    Scene scene;
    const Descriptor d = scene.randomDescriptor();
    scene.single(d);
    scene.addFeature(Eigen::Vector2d(300, 200), 0, Scene::flipped(d, bits));
    LandmarkFuser fuser = defaultFuser();
    const auto out = fuser.match(scene.input());
    if (bits <= 50) {
      ASSERT_EQ(out.size(), 1u) << bits;
      EXPECT_EQ(out.items[0].descriptor_distance, static_cast<float>(bits));
    } else {
      EXPECT_TRUE(out.empty()) << bits;
    }
  }
}

TEST(LandmarkFuser, DefaultThresholdIsOrbSlamsFiftyBitsOfOrb) {
  EXPECT_EQ(distanceInBits(LandmarkFuser::Options{}.max_descriptor_distance, kOrbDescriptorKind), 50);
}

// The threshold is a fraction of the bits: 0.195 of 512 is 100 bits, of 486 95. The first b bits flipped in
// the 256-bit rows are 2b bits in both widened kinds (the flips sit in bytes that repeat once).
TEST(LandmarkFuser, ScalesTheThresholdWithTheDescriptorLength) {
  for (const auto& [kind, accepted, refused] :
       {std::tuple{testing::kBinary512, 50, 51}, std::tuple{testing::kBinary486, 47, 48}}) {
    for (const int bits : {accepted, refused}) {
      Scene scene;
      const Descriptor d = scene.randomDescriptor();
      scene.single(d);
      scene.addFeature(Eigen::Vector2d(300, 200), 0, Scene::flipped(d, bits));
      cv::Mat storage;
      widen(scene, kind, storage);
      LandmarkFuser fuser = defaultFuser();
      const auto out = fuser.match(scene.input());
      if (bits == accepted) {
        ASSERT_EQ(out.size(), 1u) << kind.name << " " << bits;
        EXPECT_EQ(out.items[0].descriptor_distance, static_cast<float>(2 * bits));
      } else {
        EXPECT_TRUE(out.empty()) << kind.name << " " << bits;
      }
    }
  }
}

TEST(LandmarkFuser, MatchesLandmarksWithAnyBinaryDescriptorLength) {
  for (const DescriptorKind& kind : {testing::kBinary512, testing::kBinary486}) {
    Scene scene(3);
    std::map<std::uint64_t, FeatureIndex> truth;
    for (int k = 0; k < 100; ++k)
      scene.addFeature(Eigen::Vector2d(scene.uniform(0, 639), scene.uniform(0, 479)), scene.uniformInt(0, 7),
                       scene.randomDescriptor());
    for (std::uint64_t l = 0; l < 200; ++l) {
      const Eigen::Vector2d pixel(scene.uniform(10, 630), scene.uniform(10, 470));
      const int octave = scene.uniformInt(0, 6);
      const Descriptor d = scene.randomDescriptor();
      scene.addCandidate(l, scene.worldAt(pixel, scene.uniform(1.0, 8.0)), d, octave);
      const Eigen::Vector2d noise(scene.uniform(-0.5, 0.5), scene.uniform(-0.5, 0.5));
      truth[l] = scene.addFeature(pixel + noise, std::max(0, octave - scene.uniformInt(0, 1)),
                                  Scene::flipped(d, scene.uniformInt(0, 40)));
    }
    cv::Mat storage;
    widen(scene, kind, storage);
    LandmarkFuser fuser = defaultFuser();
    const auto out = fuser.match(scene.input());
    ASSERT_EQ(out.size(), truth.size()) << kind.name;
    for (const C2FeatureLandmark& m : out) {
      EXPECT_EQ(truth.at(m.landmark.value), m.feature) << kind.name;
      EXPECT_LE(m.descriptor_distance, 80.0f) << kind.name;
    }
  }
}

TEST(LandmarkFuser, KeepsTheClosestDescriptorAmongGeometricallyValidFeatures) {
  Scene scene;
  const Descriptor d = scene.randomDescriptor();
  scene.single(d);
  scene.addFeature(Eigen::Vector2d(300.5, 200), 0, Scene::flipped(d, 20));
  scene.addFeature(Eigen::Vector2d(299.5, 200.5), 0, Scene::flipped(d, 8));
  // Closer still in descriptor, but 2.8 px away at octave 0: chi2 7.84 fails the 2-dof gate.
  scene.addFeature(Eigen::Vector2d(302.8, 200), 0, Scene::flipped(d, 2));
  LandmarkFuser fuser = defaultFuser();
  const auto out = fuser.match(scene.input());
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out.items[0].feature, 1u);
  EXPECT_EQ(out.items[0].descriptor_distance, 8.0f);
}

TEST(LandmarkFuser, IgnoresLandmarksBehindTheCameraOrOutsideTheImage) {
  Scene scene;
  const Descriptor d = scene.randomDescriptor();
  scene.addFeature(Eigen::Vector2d(300, 200), 0, d);
  // Mirrored through the camera centre: projects (with z < 0) onto the same pixel.
  const Eigen::Vector3d behind =
      scene.T_world_camera * (-scene.camera.unproject(Eigen::Vector2d(300, 200), 3));
  scene.addCandidate(1, behind, d);
  // Just outside the image, each with a matching feature there (the grid keeps those in its border cells).
  for (const Eigen::Vector2d& pixel : {Eigen::Vector2d(-3, 200), Eigen::Vector2d(300, 482)}) {
    scene.addCandidate(2, scene.worldAt(pixel, 3.0), d);
    scene.addFeature(pixel, 0, d);
  }
  LandmarkFuser fuser = defaultFuser();
  EXPECT_TRUE(fuser.match(scene.input()).empty());
}

TEST(LandmarkFuser, RejectsLandmarksOutsideTheirScaleInvarianceRange) {
  struct Case {
    double max_factor, min_factor;  // max_distance and min_distance as multiples of the true distance
    bool accepted;
  };
  // Accepted in [0.8 min, 1.2 max]. With min near the distance the predicted octave clamps to 7.
  for (const Case& c : {Case{1 / 1.19, 1 / 1.19 / 3.6, true}, Case{1 / 1.21, 1 / 1.21 / 3.6, false},
                        Case{3.6 / 0.81, 1 / 0.81, true}, Case{3.6 / 0.79, 1 / 0.79, false}}) {
    Scene scene;
    const Descriptor d = scene.randomDescriptor();
    ProjectionCandidate& candidate = scene.single(d);
    const double distance = (candidate.position_world - scene.T_world_camera.translation()).norm();
    candidate.max_distance = c.max_factor * distance;
    candidate.min_distance = c.min_factor * distance;
    const int octave = c.min_factor < 1 ? 0 : 7;
    scene.addFeature(Eigen::Vector2d(300, 200), octave, d);
    LandmarkFuser fuser = defaultFuser();
    EXPECT_EQ(matchesSingle(fuser, scene), c.accepted) << c.max_factor << " " << c.min_factor;
  }
}

TEST(LandmarkFuser, RejectsLandmarksSeenFarFromTheirViewingDirection) {
  for (const double degrees : {0.0, 59.0, 61.0, 120.0}) {
    for (const bool zero_direction : {false, true}) {
      Scene scene;
      const Descriptor d = scene.randomDescriptor();
      ProjectionCandidate& candidate = scene.single(d);
      const Eigen::Vector3d ray = candidate.viewing_direction;
      const Eigen::Vector3d across = ray.cross(Eigen::Vector3d::UnitX()).normalized();
      const double a = degrees * kPi / 180.0;
      // Not unit length: the check must not depend on it.
      candidate.viewing_direction = 2.0 * (std::cos(a) * ray + std::sin(a) * across);
      if (zero_direction) candidate.viewing_direction.setZero();
      scene.addFeature(Eigen::Vector2d(300, 200), 0, d);
      LandmarkFuser fuser = defaultFuser();
      EXPECT_EQ(matchesSingle(fuser, scene), zero_direction || degrees < 60) << degrees;
    }
  }
  // The angle is a parameter.
  Scene scene;
  const Descriptor d = scene.randomDescriptor();
  ProjectionCandidate& candidate = scene.single(d);
  const Eigen::Vector3d across = candidate.viewing_direction.cross(Eigen::Vector3d::UnitX()).normalized();
  candidate.viewing_direction =
      std::cos(0.7) * candidate.viewing_direction + std::sin(0.7) * across;  // 40.1 deg
  scene.addFeature(Eigen::Vector2d(300, 200), 0, d);
  LandmarkFuser narrow(LandmarkFuser::Options{.max_view_angle_deg = 30});
  EXPECT_FALSE(matchesSingle(narrow, scene));
  LandmarkFuser wide(LandmarkFuser::Options{.max_view_angle_deg = 45});
  EXPECT_TRUE(matchesSingle(wide, scene));
}

TEST(LandmarkFuser, SearchesThePredictedOctaveAndOneFinerOnly) {
  for (const int feature_octave : {1, 2, 3, 4}) {
    Scene scene;
    const Descriptor d = scene.randomDescriptor();
    scene.single(d, 3);
    scene.addFeature(Eigen::Vector2d(300, 200), feature_octave, d);
    LandmarkFuser fuser = defaultFuser();
    EXPECT_EQ(matchesSingle(fuser, scene), feature_octave == 2 || feature_octave == 3) << feature_octave;
  }
}

TEST(LandmarkFuser, GatesTheReprojectionErrorInUnitsOfTheOctaveSigma) {
  struct Case {
    double offset_px;  // along u from the projection
    int octave;        // of both the prediction and the feature
    bool accepted;
  };
  // 2 dof: |e|^2 / sigma2 < 5.991; sigma2 is 1 at octave 0 and 1.44 at octave 1.
  for (const Case& c : {Case{2.4, 0, true}, Case{2.5, 0, false}, Case{2.9, 1, true}, Case{3.0, 1, false}}) {
    Scene scene;
    const Descriptor d = scene.randomDescriptor();
    scene.single(d, c.octave);
    scene.addFeature(Eigen::Vector2d(300 + c.offset_px, 200), c.octave, d);
    LandmarkFuser fuser = defaultFuser();
    EXPECT_EQ(matchesSingle(fuser, scene), c.accepted) << c.offset_px << " at octave " << c.octave;
  }
}

TEST(LandmarkFuser, ChecksTheRightImageCoordinateOfFeaturesWithDepth) {
  struct Case {
    double pixel_error, right_error;
    double bf;
    bool accepted;
  };
  // 3 dof: (e_u^2 + e_v^2 + e_r^2) / sigma2 < 7.815. Without bf the right image plays no part.
  for (const Case& c : {Case{0, 2.7, 42, true}, Case{0, 2.9, 42, false}, Case{2.4, 1.5, 42, false},
                        Case{2.4, 1.0, 42, true}, Case{0, 2.9, 0, true}}) {
    Scene scene;
    scene.bf = c.bf;
    const Descriptor d = scene.randomDescriptor();
    scene.single(d);  // 3 m deep
    const double predicted_right_u = 300 - 42.0 / 3.0;
    scene.addFeature(Eigen::Vector2d(300, 200 + c.pixel_error), 0, d,
                     static_cast<float>(predicted_right_u + c.right_error));
    LandmarkFuser fuser = defaultFuser();
    EXPECT_EQ(matchesSingle(fuser, scene), c.accepted) << c.pixel_error << " " << c.right_error;
  }
}

TEST(LandmarkFuser, GivesEachFeatureOnlyItsClosestLandmark) {
  Scene scene;
  const Descriptor d = scene.randomDescriptor();
  const Descriptor other = scene.randomDescriptor();
  const Eigen::Vector3d at = scene.worldAt(Eigen::Vector2d(300, 200), 3.0);
  // Added before feature 0's candidates, so the output order comes from the features, not the candidates.
  scene.addCandidate(30, scene.worldAt(Eigen::Vector2d(100, 100), 2.0), other);
  scene.addCandidate(10, at, Scene::flipped(d, 12));
  scene.addCandidate(11, at + Eigen::Vector3d(0.001, 0, 0), Scene::flipped(d, 5));
  scene.addCandidate(12, at - Eigen::Vector3d(0.001, 0, 0), Scene::flipped(d, 9));
  scene.addFeature(Eigen::Vector2d(300, 200), 0, d);
  scene.addFeature(Eigen::Vector2d(100, 100), 0, other);

  LandmarkFuser fuser = defaultFuser();
  const auto out = fuser.match(scene.input());
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out.items[0].feature, 0u);
  EXPECT_EQ(out.items[0].landmark, LandmarkId(11));
  EXPECT_EQ(out.items[0].descriptor_distance, 5.0f);
  EXPECT_EQ(out.items[1].feature, 1u);
  EXPECT_EQ(out.items[1].landmark, LandmarkId(30));
}

TEST(LandmarkFuser, RefusesMissingInputsAndForeignDescriptors) {
  Scene scene;
  const Descriptor d = scene.randomDescriptor();
  scene.single(d);
  scene.addFeature(Eigen::Vector2d(300, 200), 0, d);
  LandmarkFuser fuser = defaultFuser();
  for (int missing = 0; missing < 3; ++missing) {
    LandmarkFusionInput in = scene.input();
    if (missing == 0) in.features = nullptr;
    if (missing == 1) in.camera = nullptr;
    if (missing == 2) in.candidates = nullptr;
    EXPECT_THROW(fuser.match(in), std::invalid_argument) << missing;
  }
  scene.candidates[0].descriptor = nullptr;
  EXPECT_THROW(fuser.match(scene.input()), std::invalid_argument);
  scene.candidates[0].descriptor = scene.features.descriptors.ptr<std::uint8_t>(0);
  // A kind that is not binary, and rows shorter than the kind says.
  scene.features.descriptor_kind = DescriptorKind{"none", 0, DescriptorMetric::kHamming};
  EXPECT_THROW(fuser.match(scene.input()), std::invalid_argument);
  EXPECT_FALSE(fuser.descriptorRefusal(scene.features.descriptor_kind).empty());
  scene.features.descriptor_kind = testing::kBinary512;
  EXPECT_THROW(fuser.match(scene.input()), std::invalid_argument);
  EXPECT_EQ(fuser.descriptorRefusal(testing::kBinary512), "");
}

TEST(LandmarkFuser, ParametersAreReadAndBadValuesRejectedNamingTheKey) {
  for (const char* yaml : {"{radius_px: 0}", "{max_descriptor_distance: 0}", "{max_descriptor_distance: 50}",
                           "{max_view_angle_deg: 0}", "{max_view_angle_deg: 181}"}) {
    Parameters parameters(YAML::Load(yaml), "mapping.fuser");
    const std::string key = YAML::Load(yaml).begin()->first.as<std::string>();
    try {
      LandmarkFuser fuser(parameters);
      ADD_FAILURE() << yaml << " was accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("mapping.fuser." + key), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(LandmarkFuser(LandmarkFuser::Options{.radius_px = -1}), ConfigError);
}

TEST(LandmarkFuser, IsBuiltFromACompositionByName) {
  using Interface = CComponent<LandmarkFusionInput, C2FeatureLandmark>;
  const auto names = builtinComponents().names<Interface>();
  EXPECT_NE(std::find(names.begin(), names.end(), "projection_fuser"), names.end());

  auto composition = Composition::parse(R"(
mapping:
  fuser:
    component: projection_fuser
    params: {radius_px: 4, max_descriptor_distance: 0.15, max_view_angle_deg: 45}
)");
  auto component = builtinComponents().create<Interface>(composition.slot("mapping", "fuser"));
  auto* fuser = dynamic_cast<LandmarkFuser*>(component.get());
  ASSERT_NE(fuser, nullptr);
  EXPECT_EQ(fuser->options().radius_px, 4.0f);
  EXPECT_EQ(fuser->options().max_descriptor_distance, 0.15);
  EXPECT_EQ(fuser->options().max_view_angle_deg, 45.0);

  auto misspelt =
      Composition::parse("mapping:\n  fuser: {component: projection_fuser, params: {radius: 4}}\n");
  EXPECT_THROW(builtinComponents().create<Interface>(misspelt.slot("mapping", "fuser")), ConfigError);
}

}  // namespace
}  // namespace modslam
