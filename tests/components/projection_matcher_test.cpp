#include "components/tracking/projection_matcher.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "components/features/orb_descriptor.hpp"
#include "tests/support/wide_descriptors.hpp"

namespace modslam {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kFocal = 525.0;
constexpr float kRotationDeg = 18.0f;  // in-plane rotation between the previous frame and this one
using Descriptor = std::array<std::uint8_t, 32>;

// A landmark with the descriptor it carries and, when the frame observes it, its feature.
struct TrueLandmark {
  Eigen::Vector3d position_world;
  Descriptor descriptor{};
  int feature = -1;  // index in the frame's FeatureSet, -1 when no feature was made for it
  int flipped_bits = 0;
};

// The synthetic frame: landmarks seen from a known pose, each with its feature (projection + noise, its
// descriptor with 0-5 bits flipped), distractor features with random descriptors, and one candidate per
// landmark. Not copyable: the grid points at the features.
class Scene {
 public:
  explicit Scene(unsigned seed, int visible = 300, int distractors = 150) : rng_(seed) {
    T_world_camera = SE3(so3Exp(Eigen::Vector3d(0.05, -0.1, 0.02)), Eigen::Vector3d(0.3, -0.2, 0.1));
    features.descriptor_kind = kOrbDescriptorKind;
    features.pyramid = ScalePyramid::make(8, 1.2f);
    std::uniform_int_distribution<int> octave(0, 7), flips(0, 5);
    for (int i = 0; i < visible; ++i) {
      const Eigen::Vector2d pixel(uniform(20, 620), uniform(20, 460));
      const double depth = uniform(1.5, 6.0);
      const int index = addLandmark(T_world_camera * camera.unproject(pixel, depth));
      const int o = octave(rng_);
      addFeatureFor(index, pixel + Eigen::Vector2d(uniform(-1, 1), uniform(-1, 1)), o, flips(rng_));
      ProjectionCandidate& c = candidates.back();
      switch (i % 3) {
        case 0:
          c.previous_octave = o;
          break;
        case 1: {  // scale prediction from the distance range, as for landmarks of the local map
          const double distance = (c.position_world - T_world_camera.translation()).norm();
          c.max_distance = distance * features.pyramid.scale[o] * 0.99;
          c.min_distance = c.max_distance / features.pyramid.scale[7];
          break;
        }
        default:
          c.previous_octave = o;
          c.viewing_direction = (c.position_world - T_world_camera.translation()).normalized();
      }
      visible_.push_back(index);
    }
    for (int i = 0; i < distractors; ++i)
      addFeature(Eigen::Vector2d(uniform(0, 639), uniform(0, 479)), octave(rng_), randomDescriptor(),
                 static_cast<float>(uniform(0, 360)));
  }
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }
  std::mt19937& rng() { return rng_; }

  Descriptor randomDescriptor() {
    Descriptor d;
    for (auto& byte : d)
      byte = static_cast<std::uint8_t>(std::uniform_int_distribution<int>(0, 255)(rng_));
    return d;
  }

  // A landmark and its candidate (no previous octave, no distance range); returns its index.
  int addLandmark(const Eigen::Vector3d& position_world) {
    TrueLandmark l{position_world, randomDescriptor()};
    landmarks.push_back(l);
    candidates.push_back(ProjectionCandidate{});
    candidates.back().landmark = LandmarkId(1000 + landmarks.size() - 1);
    candidates.back().position_world = position_world;
    return static_cast<int>(landmarks.size()) - 1;
  }

  // The landmark's feature at `pixel`, its descriptor with `flip` bits of the first 16 bytes flipped.
  int addFeatureFor(int landmark, const Eigen::Vector2d& pixel, int octave, int flip) {
    Descriptor d = landmarks[landmark].descriptor;
    std::vector<int> bits(128);
    for (int b = 0; b < 128; ++b)
      bits[b] = b;
    std::shuffle(bits.begin(), bits.end(), rng_);
    for (int k = 0; k < flip; ++k)
      d[bits[k] / 8] ^= static_cast<std::uint8_t>(1u << (bits[k] % 8));
    const float previous_angle = static_cast<float>(uniform(0, 360));
    const float angle =
        std::fmod(previous_angle + kRotationDeg + static_cast<float>(uniform(-4, 4)) + 360.0f, 360.0f);
    landmarks[landmark].feature = addFeature(pixel, octave, d, angle);
    landmarks[landmark].flipped_bits = flip;
    previous_angle_[landmark] = previous_angle;
    return landmarks[landmark].feature;
  }

  int addFeature(const Eigen::Vector2d& pixel, int octave, const Descriptor& d, float angle) {
    Keypoint kp;
    kp.raw = kp.undistorted = pixel.cast<float>();
    kp.octave = octave;
    kp.angle_deg = angle;
    features.keypoints.push_back(kp);
    features.right_u.push_back(-1.0f);
    cv::Mat row(1, 32, CV_8UC1);
    std::copy(d.begin(), d.end(), row.ptr<std::uint8_t>(0));
    features.descriptors.push_back(row);
    return static_cast<int>(features.size()) - 1;
  }

  // Candidates carry the angle the landmark's feature had in the previous frame.
  void givePreviousAngles() {
    for (std::size_t i = 0; i < candidates.size(); ++i)
      if (previous_angle_.count(static_cast<int>(i))) candidates[i].previous_angle_deg = previous_angle_[i];
  }

  // Must be called once every feature has been added; points each candidate at its landmark's descriptor.
  void finish() {
    for (auto& c : candidates)
      c.descriptor = landmarks[landmarkOf(c.landmark)].descriptor.data();
    grid = std::make_unique<FeatureGrid>(features, camera.width(), camera.height());
  }

  ProjectionMatchInput input(const SE3& pose, float radius = 7.0f) const {
    ProjectionMatchInput in;
    in.features = &features;
    in.grid = grid.get();
    in.camera = &camera;
    in.T_world_camera = pose;
    in.candidates = &candidates;
    in.radius = radius;
    return in;
  }

  int landmarkOf(LandmarkId id) const { return static_cast<int>(id.value - 1000); }
  const std::vector<int>& visible() const { return visible_; }

  PinholeCamera camera{640, 480, kFocal, kFocal, 319.5, 239.5};
  SE3 T_world_camera;
  FeatureSet features;
  std::vector<TrueLandmark> landmarks;
  std::vector<ProjectionCandidate> candidates;
  std::unique_ptr<FeatureGrid> grid;

 private:
  std::mt19937 rng_;
  std::vector<int> visible_;
  std::map<int, float> previous_angle_;
};

struct Tally {
  int correct = 0;
  int wrong = 0;
  std::set<int> matched_landmarks;
};

Tally tally(const Scene& scene, const CorrespondenceSet<C2FeatureLandmark>& matches) {
  Tally t;
  for (const auto& m : matches) {
    const int l = scene.landmarkOf(m.landmark);
    EXPECT_TRUE(l >= 0 && l < static_cast<int>(scene.landmarks.size())) << m.landmark.value;
    if (l < 0 || l >= static_cast<int>(scene.landmarks.size())) continue;
    if (scene.landmarks[l].feature == static_cast<int>(m.feature))
      ++t.correct;
    else
      ++t.wrong;
    EXPECT_TRUE(t.matched_landmarks.insert(l).second) << "landmark " << l << " matched twice";
  }
  return t;
}

// `pose` moved by `metres` and rotated by `degrees` in its camera frame, about fixed oblique directions.
SE3 perturbed(const SE3& pose, double metres, double degrees) {
  const Eigen::Vector3d axis = Eigen::Vector3d(0.3, -1.0, 0.4).normalized();
  const Eigen::Vector3d direction = Eigen::Vector3d(-1.0, 0.6, -0.5).normalized();
  return pose * SE3(so3Exp(axis * degrees * kPi / 180.0), direction * metres);
}

int rotationBin(float from_deg, float to_deg) {
  float d = to_deg - from_deg;
  if (d < 0) d += 360.0f;
  return std::min(29, static_cast<int>(d * 30 / 360.0f));
}

TEST(ProjectionMatcher, ExactPoseMatchesNearlyEveryVisibleLandmarkToItsFeature) {
  Scene scene(1);
  scene.finish();
  ProjectionMatcher matcher(ProjectionMatcher::Options{});
  const auto matches = matcher.match(scene.input(scene.T_world_camera));
  const Tally t = tally(scene, matches);
  EXPECT_GE(t.correct, static_cast<int>(0.95 * scene.visible().size()));
  EXPECT_EQ(t.wrong, 0);
  for (const auto& m : matches) {
    const auto& l = scene.landmarks[scene.landmarkOf(m.landmark)];
    EXPECT_FLOAT_EQ(m.descriptor_distance, static_cast<float>(l.flipped_bits));
    EXPECT_EQ(
        m.descriptor_distance,
        hammingDistance(l.descriptor.data(), scene.features.descriptors.ptr<std::uint8_t>(int(m.feature)),
                        kOrbDescriptorBytes));
  }
}

TEST(ProjectionMatcher, DefaultThresholdIsAHundredBitsOfOrb) {
  EXPECT_EQ(distanceInBits(ProjectionMatcher::Options{}.max_descriptor_distance, kOrbDescriptorKind), 100);
}

// The flips of a landmark's feature sit in the first 16 bytes, which both widened kinds repeat once: every
// true distance doubles, and the threshold, a fraction of the bits, follows. 512-bit rows double every
// distance, so the result is ORB's exactly.
TEST(ProjectionMatcher, MatchesAnyBinaryDescriptorLength) {
  Scene orb_scene(1);
  orb_scene.finish();
  ProjectionMatcher matcher(ProjectionMatcher::Options{});
  const auto orb = matcher.match(orb_scene.input(orb_scene.T_world_camera));
  for (const DescriptorKind& kind : {testing::kBinary512, testing::kBinary486}) {
    Scene scene(1);
    scene.finish();
    cv::Mat rows(static_cast<int>(scene.landmarks.size()), kOrbDescriptorBytes, CV_8UC1);
    for (std::size_t l = 0; l < scene.landmarks.size(); ++l)
      std::copy(scene.landmarks[l].descriptor.begin(), scene.landmarks[l].descriptor.end(),
                rows.ptr<std::uint8_t>(int(l)));
    const cv::Mat wide = testing::widenedRows(rows, kind);
    for (ProjectionCandidate& c : scene.candidates)
      c.descriptor = wide.ptr<std::uint8_t>(scene.landmarkOf(c.landmark));
    testing::widenDescriptors(scene.features, kind);

    const auto matches = matcher.match(scene.input(scene.T_world_camera));
    const Tally t = tally(scene, matches);
    EXPECT_GE(t.correct, static_cast<int>(0.95 * scene.visible().size())) << kind.name;
    EXPECT_EQ(t.wrong, 0) << kind.name;
    for (const auto& m : matches)
      EXPECT_FLOAT_EQ(m.descriptor_distance,
                      2.0f * static_cast<float>(scene.landmarks[scene.landmarkOf(m.landmark)].flipped_bits));
    if (kind == testing::kBinary512) {
      ASSERT_EQ(matches.size(), orb.size());
      for (std::size_t k = 0; k < matches.size(); ++k) {
        EXPECT_EQ(matches.items[k].feature, orb.items[k].feature);
        EXPECT_EQ(matches.items[k].landmark, orb.items[k].landmark);
      }
    }
  }
  ProjectionMatcher any(ProjectionMatcher::Options{});
  EXPECT_EQ(any.descriptorRefusal(testing::kBinary486), "");
  EXPECT_NE(any.descriptorRefusal(DescriptorKind{"none", 0, DescriptorMetric::kHamming}), "");
}

TEST(ProjectionMatcher, RefusesFramesWithMalformedDescriptors) {
  Scene scene(3, 10, 0);
  scene.finish();
  scene.features.descriptor_kind = testing::kBinary512;  // rows of 32 bytes
  ProjectionMatcher matcher(ProjectionMatcher::Options{});
  EXPECT_THROW(matcher.match(scene.input(scene.T_world_camera)), std::invalid_argument);
}

TEST(ProjectionMatcher, PerturbedPoseStillMatchesNearlyAll) {
  for (const auto& [metres, degrees] : {std::pair{0.01, 0.3}, std::pair{0.02, 0.3}, std::pair{0.015, -0.3}}) {
    Scene scene(2);
    scene.finish();
    ProjectionMatcher matcher(ProjectionMatcher::Options{});
    const SE3 guess = perturbed(scene.T_world_camera, metres, degrees);
    // The perturbation really moves the projections by several pixels.
    double mean_shift = 0, max_shift = 0;
    for (const int l : scene.visible()) {
      const Eigen::Vector3d p = guess.inverse() * scene.landmarks[l].position_world;
      const Eigen::Vector3d q = scene.T_world_camera.inverse() * scene.landmarks[l].position_world;
      const double shift = (*scene.camera.project(p) - *scene.camera.project(q)).norm();
      mean_shift += shift / scene.visible().size();
      max_shift = std::max(max_shift, shift);
    }
    ASSERT_GT(mean_shift, 2.0) << metres << " m " << degrees << " max " << max_shift;
    ASSERT_GT(max_shift, 3.5) << metres << " m " << degrees;

    const Tally t = tally(scene, matcher.match(scene.input(guess, 15.0f)));
    EXPECT_GE(t.correct, static_cast<int>(0.95 * scene.visible().size())) << metres << " m " << degrees;
    EXPECT_EQ(t.wrong, 0) << metres << " m " << degrees;
  }
}

TEST(ProjectionMatcher, TakenFeaturesAreNeverMatched) {
  Scene scene(3);
  scene.finish();
  std::vector<bool> taken(scene.features.size(), false);
  std::set<int> landmarks_with_taken_feature;
  for (std::size_t i = 0; i < scene.visible().size(); i += 3) {
    const int l = scene.visible()[i];
    taken[scene.landmarks[l].feature] = true;
    landmarks_with_taken_feature.insert(l);
  }
  ProjectionMatcher matcher(ProjectionMatcher::Options{});
  auto in = scene.input(scene.T_world_camera);
  in.feature_taken = &taken;
  const auto matches = matcher.match(in);
  for (const auto& m : matches) {
    EXPECT_FALSE(taken[m.feature]) << "taken feature " << m.feature << " matched";
    EXPECT_EQ(landmarks_with_taken_feature.count(scene.landmarkOf(m.landmark)), 0u);
  }
  const Tally t = tally(scene, matches);
  const int free_landmarks = static_cast<int>(scene.visible().size() - landmarks_with_taken_feature.size());
  EXPECT_GE(t.correct, static_cast<int>(0.95 * free_landmarks));
  EXPECT_EQ(t.wrong, 0);
}

TEST(ProjectionMatcher, EachFeatureIsMatchedAtMostOnceToTheClosestDescriptor) {
  Scene scene(4);
  // For 60 landmarks a second candidate at the same place whose descriptor differs from the feature's by 10
  // more bits (in the bytes the feature's flips never touch); half are listed before the original.
  std::vector<std::pair<int, int>> duplicate_of;  // (duplicate landmark, original landmark)
  for (int k = 0; k < 60; ++k) {
    const int original = scene.visible()[k];
    const int duplicate = scene.addLandmark(scene.landmarks[original].position_world);
    Descriptor d = scene.landmarks[original].descriptor;
    for (int b = 0; b < 10; ++b)
      d[16 + b] ^= 0x10;
    scene.landmarks[duplicate].descriptor = d;
    scene.candidates.back() = scene.candidates[original];
    scene.candidates.back().landmark = LandmarkId(1000 + duplicate);
    if (k % 2 == 0) std::swap(scene.candidates[original], scene.candidates.back());
    duplicate_of.emplace_back(duplicate, original);
  }
  scene.finish();

  ProjectionMatcher matcher(ProjectionMatcher::Options{});
  const auto matches = matcher.match(scene.input(scene.T_world_camera));
  std::set<FeatureIndex> features;
  std::set<int> matched;
  for (const auto& m : matches) {
    EXPECT_TRUE(features.insert(m.feature).second) << "feature " << m.feature << " matched twice";
    matched.insert(scene.landmarkOf(m.landmark));
  }
  int originals_matched = 0;
  for (const auto& [duplicate, original] : duplicate_of) {
    EXPECT_EQ(matched.count(duplicate), 0u) << "the worse duplicate " << duplicate << " won";
    originals_matched += static_cast<int>(matched.count(original));
  }
  EXPECT_GE(originals_matched, 57);
}

TEST(ProjectionMatcher, InvisibleLandmarksAreNotMatched) {
  Scene scene(5);
  const SE3& T = scene.T_world_camera;
  std::set<int> must_not_match, must_match;
  const Eigen::Vector3d centre = T.translation();
  auto add = [&](const Eigen::Vector3d& position_world, const Eigen::Vector2d& pixel, bool visible) {
    const int l = scene.addLandmark(position_world);
    scene.addFeatureFor(l, pixel, 0, 0);
    scene.candidates.back().previous_octave = 0;
    (visible ? must_match : must_not_match).insert(l);
    return l;
  };
  for (int i = 0; i < 10; ++i) {
    const Eigen::Vector2d pixel(scene.uniform(40, 600), scene.uniform(40, 440));
    const double depth = scene.uniform(2.0, 5.0);
    const Eigen::Vector3d in_front = scene.camera.unproject(pixel, depth);

    // Behind the camera: -p has the same x/z and y/z, so it would land on `pixel` without the depth check.
    add(T * (-in_front), pixel, false);

    // Just outside the image on each side (within the grid's border cells), and just inside as control.
    const Eigen::Vector2d outside[] = {{scene.uniform(-4, -1), pixel.y()},
                                       {scene.uniform(640, 643), pixel.y()},
                                       {pixel.x(), scene.uniform(-4, -1)},
                                       {pixel.x(), scene.uniform(480, 483)}};
    for (const auto& o : outside)
      add(T * scene.camera.unproject(o, depth), o, false);
    const Eigen::Vector2d inside(scene.uniform(0.5, 3), scene.uniform(0.5, 3));
    add(T * scene.camera.unproject(inside, depth), inside, true);

    // Scale range: beyond 1.2 x max_distance / nearer than 0.8 x min_distance, and controls just within.
    const Eigen::Vector2d spots[] = {{scene.uniform(40, 600), scene.uniform(40, 440)},
                                     {scene.uniform(40, 600), scene.uniform(40, 440)},
                                     {scene.uniform(40, 600), scene.uniform(40, 440)},
                                     {scene.uniform(40, 600), scene.uniform(40, 440)}};
    for (int s = 0; s < 4; ++s) {
      const Eigen::Vector3d p = T * scene.camera.unproject(spots[s], depth);
      const double distance = (p - centre).norm();
      const int l = add(p, spots[s], s % 2 == 1);
      ProjectionCandidate& c = scene.candidates[l];
      if (s < 2) {
        c.max_distance = distance / (s == 0 ? 1.25 : 1.15);
        c.min_distance = c.max_distance / 3.0;
      } else {
        c.min_distance = distance / (s == 2 ? 0.75 : 0.85);
        c.max_distance = c.min_distance * 3.0;
      }
    }

    // Viewing direction 70 degrees from the mean one (cos 0.34 < 0.5) is rejected, 50 degrees is fine.
    for (const double degrees : {70.0, 50.0}) {
      const Eigen::Vector2d spot(scene.uniform(40, 600), scene.uniform(40, 440));
      const Eigen::Vector3d p = T * scene.camera.unproject(spot, depth);
      const Eigen::Vector3d direction = (p - centre).normalized();
      const Eigen::Vector3d axis = direction.cross(Eigen::Vector3d(0.2, 1.0, 0.3)).normalized();
      const int l = add(p, spot, degrees < 60);
      scene.candidates[l].viewing_direction = Eigen::AngleAxisd(degrees * kPi / 180.0, axis) * direction;
    }
  }
  scene.finish();
  ProjectionMatcher matcher(ProjectionMatcher::Options{});
  const auto matches = matcher.match(scene.input(T));
  const Tally t = tally(scene, matches);
  EXPECT_EQ(t.wrong, 0);
  for (const int l : must_not_match)
    EXPECT_EQ(t.matched_landmarks.count(l), 0u) << "landmark " << l << " should not be visible";
  int controls = 0;
  for (const int l : must_match)
    controls += static_cast<int>(t.matched_landmarks.count(l));
  EXPECT_GE(controls, static_cast<int>(must_match.size()) - 1);
  EXPECT_GE(t.correct, static_cast<int>(0.95 * (scene.visible().size() + must_match.size())));
}

TEST(ProjectionMatcher, RotationConsistencyDropsMatchesAgainstTheDominantRotation) {
  Scene scene(6);
  scene.givePreviousAngles();
  // 10% of the landmarks' features get a random orientation instead of the common rotation.
  std::set<int> random_angle;
  std::uniform_real_distribution<float> angle(0.0f, 360.0f);
  for (std::size_t i = 0; i < scene.visible().size(); i += 10) {
    const int l = scene.visible()[i];
    scene.features.keypoints[scene.landmarks[l].feature].angle_deg = angle(scene.rng());
    random_angle.insert(l);
  }
  scene.finish();
  const int dominant = rotationBin(0.0f, kRotationDeg);
  int off_dominant = 0;
  for (const int l : random_angle)
    off_dominant += rotationBin(scene.candidates[l].previous_angle_deg,
                                scene.features.keypoints[scene.landmarks[l].feature].angle_deg) != dominant;
  ASSERT_GE(off_dominant, 20);

  ProjectionMatcher matcher(ProjectionMatcher::Options{});
  const Tally checked = tally(scene, matcher.match(scene.input(scene.T_world_camera)));
  EXPECT_EQ(checked.wrong, 0);
  int consistent_matched = 0;
  for (const int l : scene.visible()) {
    const float previous = scene.candidates[l].previous_angle_deg;
    const float now = scene.features.keypoints[scene.landmarks[l].feature].angle_deg;
    const bool matched = checked.matched_landmarks.count(l) > 0;
    if (random_angle.count(l)) {
      if (rotationBin(previous, now) != dominant) {
        EXPECT_FALSE(matched) << "landmark " << l << " turned " << now - previous << " degrees";
      }
    } else {
      consistent_matched += matched;
    }
  }
  EXPECT_GE(consistent_matched, static_cast<int>(0.95 * (scene.visible().size() - random_angle.size())));

  // Without the check the random-angle features are matched like the rest.
  ProjectionMatcher unchecked(ProjectionMatcher::Options{.check_orientation = false});
  const Tally all = tally(scene, unchecked.match(scene.input(scene.T_world_camera)));
  int random_matched = 0;
  for (const int l : random_angle)
    random_matched += static_cast<int>(all.matched_landmarks.count(l));
  EXPECT_GE(random_matched, static_cast<int>(random_angle.size()) - 1);
  EXPECT_GE(all.correct, checked.correct + off_dominant - 1);
}

TEST(ProjectionMatcher, ReplacedClaimDoesNotKeepTheLosersRotation) {
  // A worse candidate with a contradicting previous angle claims a feature first; the better candidate
  // that takes the feature over has no previous angle, so the rotation check must not judge it by the
  // loser's angle.
  Scene scene(7);
  scene.givePreviousAngles();
  std::vector<int> originals;
  for (int k = 0; k < 10; ++k) {
    const int original = scene.visible()[k];
    const int duplicate = scene.addLandmark(scene.landmarks[original].position_world);
    Descriptor d = scene.landmarks[original].descriptor;
    for (int b = 0; b < 8; ++b)
      d[20 + b] ^= 0x01;
    scene.landmarks[duplicate].descriptor = d;
    ProjectionCandidate worse = scene.candidates[original];
    worse.landmark = LandmarkId(1000 + duplicate);
    worse.previous_angle_deg =
        std::fmod(scene.features.keypoints[scene.landmarks[original].feature].angle_deg + 180.0f, 360.0f);
    scene.candidates.back() = scene.candidates[original];  // the better one, listed after the worse one
    scene.candidates.back().previous_angle_deg = -1;
    scene.candidates[original] = worse;
    originals.push_back(original);
  }
  scene.finish();
  ProjectionMatcher matcher(ProjectionMatcher::Options{});
  const Tally t = tally(scene, matcher.match(scene.input(scene.T_world_camera)));
  EXPECT_EQ(t.wrong, 0);
  for (const int original : originals)
    EXPECT_EQ(t.matched_landmarks.count(original), 1u) << "landmark " << original;
}

TEST(ProjectionMatcher, StereoCheckRejectsFeaturesWithTheWrongRightCoordinate) {
  Scene scene(8);
  const double bf = 0.08 * kFocal;
  std::set<int> wrong_right;
  for (std::size_t i = 0; i < scene.visible().size(); ++i) {
    const int l = scene.visible()[i];
    const Eigen::Vector3d p = scene.T_world_camera.inverse() * scene.landmarks[l].position_world;
    const float u = scene.features.keypoints[scene.landmarks[l].feature].undistorted.x();
    float right_u = static_cast<float>(u - bf / p.z());
    if (i % 5 == 0) {
      right_u += 40.0f;  // more than the largest search radius (7 x 1.2^7 = 25 px)
      wrong_right.insert(l);
    } else if (i % 5 == 1) {
      right_u = -1.0f;  // no right coordinate: not checked
    }
    scene.features.right_u[scene.landmarks[l].feature] = right_u;
  }
  scene.finish();
  ProjectionMatcher matcher(ProjectionMatcher::Options{});
  auto in = scene.input(scene.T_world_camera);
  in.bf = bf;
  const Tally t = tally(scene, matcher.match(in));
  EXPECT_EQ(t.wrong, 0);
  for (const int l : wrong_right)
    EXPECT_EQ(t.matched_landmarks.count(l), 0u) << "landmark " << l;
  EXPECT_GE(t.correct, static_cast<int>(0.95 * (scene.visible().size() - wrong_right.size())));
}

TEST(ProjectionMatcher, ParametersAreReadAndBadValuesRejectedNamingTheKey) {
  for (const char* yaml : {"{max_descriptor_distance: 0}", "{max_descriptor_distance: 100}", "{ratio: 0}",
                           "{ratio: 1.5}", "{min_viewing_cos: 1.5}", "{min_viewing_cos: -2}"}) {
    Parameters parameters(YAML::Load(yaml), "features.matcher");
    const std::string key = YAML::Load(yaml).begin()->first.as<std::string>();
    try {
      ProjectionMatcher matcher(parameters);
      ADD_FAILURE() << yaml << " was accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("features.matcher." + key), std::string::npos) << e.what();
    }
  }

  // A value that is read changes the result: with at most 2 bits apart (2 / 256 of ORB's bits), only
  // features with <= 2 flips match.
  Scene scene(9);
  scene.finish();
  Parameters strict(YAML::Load("{max_descriptor_distance: 0.0078125, check_orientation: false}"),
                    "features.matcher");
  ProjectionMatcher matcher(strict);
  strict.finish();
  const Tally t = tally(scene, matcher.match(scene.input(scene.T_world_camera)));
  EXPECT_EQ(t.wrong, 0);
  int expected = 0;
  for (const int l : scene.visible()) {
    const bool close = scene.landmarks[l].flipped_bits <= 2;
    expected += close;
    if (!close) {
      EXPECT_EQ(t.matched_landmarks.count(l), 0u) << "landmark " << l;
    }
  }
  ASSERT_GT(expected, 50);
  EXPECT_GE(t.correct, static_cast<int>(0.95 * expected));
}

}  // namespace
}  // namespace modslam
