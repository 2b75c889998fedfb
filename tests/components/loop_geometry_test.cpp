// Loop-closing geometry: the rigid loop verifier (C6 constraint from two keyframes' landmarks) and the
// essential-graph optimiser (pose graph over a drifted ring closed by one constraint).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <initializer_list>
#include <limits>
#include <memory>
#include <numeric>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "components/features/orb_descriptor.hpp"
#include "components/loop_closing/essential_graph_optimizer.hpp"
#include "components/loop_closing/rigid_loop_verifier.hpp"
#include "components/storage/keyframe_map_store.hpp"
#include "core/composition/component_registry.hpp"
#include "core/composition/composition.hpp"
#include "tests/support/wide_descriptors.hpp"

namespace modslam {
namespace {

constexpr double kPi = 3.14159265358979323846;
const PinholeCamera kCamera(640, 480, 500.0, 500.0, 320.0, 240.0);
constexpr double kBf = 0.08 * 500.0;
constexpr int kPoints = 200;

double degrees(double radians) {
  return radians * 180.0 / kPi;
}

cv::Mat randomDescriptors(int rows, std::mt19937& rng) {
  std::uniform_int_distribution<int> byte(0, 255);
  cv::Mat descriptors(rows, kOrbDescriptorBytes, CV_8UC1);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < kOrbDescriptorBytes; ++c)
      descriptors.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(byte(rng));
  return descriptors;
}

// Points seen by a camera at `a` at 2-5 m that also fall inside the image of a camera at `b`.
std::vector<Eigen::Vector3d> pointsSeenByBoth(const SE3& a, const SE3& b, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(20, 620), v(20, 460), depth(2.0, 5.0);
  std::vector<Eigen::Vector3d> points;
  while (points.size() < static_cast<std::size_t>(kPoints)) {
    const Eigen::Vector3d world = a * kCamera.unproject(Eigen::Vector2d(u(rng), v(rng)), depth(rng));
    const auto pixel = kCamera.project(b.inverse() * world);
    if (pixel && kCamera.isInImage(*pixel, 10)) points.push_back(world);
  }
  return points;
}

// A keyframe seeing `world` from its true pose, with keypoint noise of 0.15 px at its octave and 1 mm depth
// noise; it creates landmarks first_landmark + j from its features through its (possibly drifted) map pose,
// as tracking's depth landmarks are made. Its 256-bit `descriptors` are re-described as `kind`.
KeyframeInsertion keyframeSeeing(SampleId id, const SE3& truth, const SE3& map_pose,
                                 const std::vector<Eigen::Vector3d>& world, const cv::Mat& descriptors,
                                 std::uint64_t first_landmark, std::mt19937& rng,
                                 const DescriptorKind& kind = kOrbDescriptorKind) {
  std::normal_distribution<double> noise(0.0, 1.0);
  auto features = std::make_shared<FeatureSet>();
  features->descriptor_kind = kind;
  features->pyramid = ScalePyramid::make(8, 1.2f);
  features->descriptors = testing::widenedRows(descriptors, kind);
  KeyframeInsertion in;
  for (std::size_t j = 0; j < world.size(); ++j) {
    const Eigen::Vector3d p = truth.inverse() * world[j];
    Keypoint kp;
    kp.octave =
        static_cast<int>(j % 4);  // the same in every keyframe, as the points are at similar distances
    const double sigma = 0.15 * features->pyramid.scale[kp.octave];
    const Eigen::Vector2d pixel = *kCamera.project(p) + sigma * Eigen::Vector2d(noise(rng), noise(rng));
    kp.undistorted = kp.raw = pixel.cast<float>();
    const double depth = p.z() + 0.001 * noise(rng);
    features->keypoints.push_back(kp);
    features->depth.push_back(static_cast<float>(depth));
    features->right_u.push_back(static_cast<float>(pixel.x() - kBf / depth));
    NewLandmark created;
    created.landmark.id = LandmarkId(first_landmark + j);
    created.landmark.position_world = map_pose * kCamera.unproject(pixel, depth);
    created.landmark.descriptor = features->descriptors.row(static_cast<int>(j)).clone();
    created.landmark.reference_sample = id;
    created.feature = static_cast<FeatureIndex>(j);
    in.created.push_back(created);
  }
  in.sample.id = id;
  in.sample.stamp = static_cast<double>(id.value);
  in.sample.T_world_camera = map_pose;
  in.sample.features = features;
  return in;
}

// Candidate keyframe 0 at the origin; current keyframe 1 seeing the same points from 30 cm away and turned
// 8 degrees, whose map pose has drifted by 25 cm and 4 degrees; keyframe 2 sees unrelated points with other
// descriptors; keyframe 3 has keyframe 0's descriptors on scrambled structure. A fraction of the current
// keyframe's descriptors are shuffled among themselves (wrong matches). Every keyframe's descriptors are of
// `kind`, keyframe 2's of `unrelated_kind`.
struct VerifierScene {
  static constexpr SampleId kCandidate{0}, kCurrent{1}, kUnrelated{2}, kScrambled{3};
  static constexpr std::uint64_t kCurrentLandmarks = 1000;

  explicit VerifierScene(double shuffled_fraction, const DescriptorKind& kind = kOrbDescriptorKind,
                         const DescriptorKind& unrelated_kind = kOrbDescriptorKind) {
    std::mt19937 rng(7);
    const SE3 candidate = SE3::identity();
    truth_current = SE3(so3Exp(Eigen::Vector3d(0.02, 0.14, -0.03)), Eigen::Vector3d(0.3, -0.05, 0.1));
    Vector6d drift;
    drift << 0.15, -0.1, 0.17, 0.03, -0.05, 0.04;
    const SE3 drifted_current = truth_current * SE3::exp(drift);

    const std::vector<Eigen::Vector3d> world = pointsSeenByBoth(candidate, truth_current, rng);
    const cv::Mat descriptors = randomDescriptors(kPoints, rng);
    cv::Mat current_descriptors = descriptors.clone();
    std::vector<int> shuffled(static_cast<std::size_t>(shuffled_fraction * kPoints));
    std::iota(shuffled.begin(), shuffled.end(), 0);
    std::shuffle(shuffled.begin(), shuffled.end(), rng);
    for (std::size_t i = 0; i < shuffled.size(); ++i)  // a cycle: each takes the next one's descriptor
      descriptors.row(shuffled[(i + 1) % shuffled.size()]).copyTo(current_descriptors.row(shuffled[i]));

    std::vector<Eigen::Vector3d> scrambled = world;
    std::shuffle(scrambled.begin(), scrambled.end(), rng);
    const SE3 elsewhere(so3Exp(Eigen::Vector3d(0, -0.3, 0)), Eigen::Vector3d(-1.0, 0, 0.5));

    MapChange change;
    change.insertions.push_back(
        keyframeSeeing(kCandidate, candidate, candidate, world, descriptors, 0, rng, kind));
    change.insertions.push_back(keyframeSeeing(kCurrent, truth_current, drifted_current, world,
                                               current_descriptors, kCurrentLandmarks, rng, kind));
    change.insertions.push_back(keyframeSeeing(kUnrelated, elsewhere, elsewhere,
                                               pointsSeenByBoth(elsewhere, elsewhere, rng),
                                               randomDescriptors(kPoints, rng), 2000, rng, unrelated_kind));
    change.insertions.push_back(
        keyframeSeeing(kScrambled, candidate, candidate, scrambled, descriptors, 3000, rng, kind));
    store.apply(change);
    map = store.snapshot();
  }

  LoopVerificationInput input(std::vector<SampleId> candidates) const {
    return LoopVerificationInput{&map->value, kCurrent, std::move(candidates), kCamera, kBf};
  }

  KeyframeMapStore store{KeyframeMapStore::Options{}};
  std::shared_ptr<const Versioned<KeyframeMap>> map;
  SE3 truth_current;  // T_world_current; the candidate is at the world origin
};

// `max_translation_error`: the keypoint noise leaves about 0.5 mm of error with 200 true pairs (over 30
// seeds: 0.2-1.1 mm; 0.2-1.9 mm with 120), more with fewer.
void expectRecoversTruth(const VerifierScene& scene, const CorrespondenceSet<C6SampleSample>& result,
                         double max_translation_error) {
  ASSERT_EQ(result.size(), 1u);
  const C6SampleSample& c = result.items[0];
  EXPECT_EQ(c.from, VerifierScene::kCurrent);
  EXPECT_EQ(c.to, VerifierScene::kCandidate);
  EXPECT_EQ(c.kind, C6SampleSample::Kind::kLoopConstraint);
  EXPECT_GE(c.weight, 40);
  ASSERT_TRUE(c.T_from_to.has_value());
  const SE3 truth = scene.truth_current.inverse();  // T_current_candidate with the candidate at the origin
  const SE3 error = truth.inverse() * *c.T_from_to;
  EXPECT_LT(error.translation().norm(), max_translation_error);
  EXPECT_LT(degrees(error.rotationAngle()), 0.1);
  // The drifted map poses are far from it: the constraint is measured, not read from the map.
  const auto& map = scene.map->value;
  const SE3 from_map = map.keyframe(VerifierScene::kCurrent)->sample.T_world_camera.inverse() *
                       map.keyframe(VerifierScene::kCandidate)->sample.T_world_camera;
  EXPECT_GT((truth.inverse() * from_map).translation().norm(), 0.1);

  ASSERT_TRUE(c.covariance.has_value());
  const Matrix6d& covariance = *c.covariance;
  EXPECT_LT((covariance - covariance.transpose()).norm(), 1e-9 * covariance.norm());
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eigen(covariance);
  EXPECT_GT(eigen.eigenvalues().minCoeff(), 0);
  // For 1 px keypoint noise at octave 0: translation known to millimetres, rotation to a small fraction of
  // a degree; the actual error (noise of 0.15 px at the octave) lies within two of its standard deviations.
  EXPECT_LT(std::sqrt(covariance.topLeftCorner<3, 3>().trace()), 0.01);
  EXPECT_LT(degrees(std::sqrt(covariance.bottomRightCorner<3, 3>().trace())), 0.2);
  const Vector6d xi = error.log();
  EXPECT_LT(xi.dot(covariance.ldlt().solve(xi)), 4.0);
}

TEST(RigidLoopVerifier, RecoversTheTrueRelativePoseOfADriftedKeyframe) {
  const VerifierScene scene(0.0);
  RigidLoopVerifier verifier(RigidLoopVerifier::Options{});
  const auto start = std::chrono::steady_clock::now();
  const auto result = verifier.match(scene.input({VerifierScene::kCandidate}));
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  RecordProperty("verification_ms", std::to_string(ms));
  std::printf("verification of one true candidate (%d landmarks each): %.2f ms\n", kPoints, ms);
  expectRecoversTruth(scene, result, 1e-3);
  EXPECT_TRUE(verifier.lastRejection().empty()) << verifier.lastRejection();
}

TEST(RigidLoopVerifier, RecoversItWithFortyPercentWrongMatches) {
  const VerifierScene scene(0.4);
  RigidLoopVerifier verifier(RigidLoopVerifier::Options{});
  // 120 true pairs remain.
  expectRecoversTruth(scene, verifier.match(scene.input({VerifierScene::kCandidate})), 2e-3);
}

// 512 and 486 bits: the thresholds are fractions of the bits, so the same scene verifies, and an unrelated
// keyframe still finds no match.
TEST(RigidLoopVerifier, VerifiesLoopsWithAnyBinaryDescriptorLength) {
  for (const DescriptorKind& kind : {testing::kBinary512, testing::kBinary486}) {
    SCOPED_TRACE(kind.name);
    const VerifierScene scene(0.4, kind, kind);
    RigidLoopVerifier verifier(RigidLoopVerifier::Options{});
    EXPECT_EQ(verifier.descriptorRefusal(kind), "");
    expectRecoversTruth(scene, verifier.match(scene.input({VerifierScene::kCandidate})), 2e-3);
    EXPECT_GE(verifier.lastMatches().size(), 100u);
    EXPECT_TRUE(verifier.match(scene.input({VerifierScene::kUnrelated})).empty());
    EXPECT_NE(verifier.lastRejection().find("keyframe 2: 0 descriptor matches"), std::string::npos)
        << verifier.lastRejection();
  }
}

TEST(RigidLoopVerifier, RejectsACandidateWithDescriptorsOfAnotherKind) {
  const VerifierScene scene(0.0, kOrbDescriptorKind, testing::kBinary512);
  RigidLoopVerifier verifier(RigidLoopVerifier::Options{});
  EXPECT_TRUE(verifier.match(scene.input({VerifierScene::kUnrelated})).empty());
  EXPECT_NE(verifier.lastRejection().find("keyframe 2: the current keyframe has orb256 (256-bit binary, "
                                          "Hamming) descriptors but the candidate has binary512"),
            std::string::npos)
      << verifier.lastRejection();
  EXPECT_NE(verifier.descriptorRefusal(DescriptorKind{"none", 0, DescriptorMetric::kHamming}), "");
}

TEST(RigidLoopVerifier, DefaultThresholdIsOrbSlamsFiftyBitsOfOrb) {
  EXPECT_EQ(distanceInBits(RigidLoopVerifier::Options{}.max_descriptor_distance, kOrbDescriptorKind), 50);
}

TEST(RigidLoopVerifier, PairsTheLandmarksOfTheSamePointForFusion) {
  const VerifierScene scene(0.4);
  RigidLoopVerifier verifier(RigidLoopVerifier::Options{});
  ASSERT_EQ(verifier.match(scene.input({VerifierScene::kCandidate})).size(), 1u);
  // Point j is landmark j on the candidate side and kCurrentLandmarks + j on the current side; the shuffled
  // descriptors do not survive the guided search.
  EXPECT_GE(verifier.lastMatches().size(), 100u);
  for (const C4LandmarkLandmark& m : verifier.lastMatches())
    EXPECT_EQ(m.replaced.value, m.kept.value + VerifierScene::kCurrentLandmarks);
}

TEST(RigidLoopVerifier, RejectsCandidatesWithUnrelatedDescriptorsOrStructure) {
  const VerifierScene scene(0.0);
  RigidLoopVerifier verifier(RigidLoopVerifier::Options{});
  const auto result = verifier.match(scene.input({VerifierScene::kUnrelated, VerifierScene::kScrambled}));
  EXPECT_TRUE(result.empty());
  const std::string& why = verifier.lastRejection();
  EXPECT_NE(why.find("keyframe 2: 0 descriptor matches"), std::string::npos) << why;
  EXPECT_NE(why.find("keyframe 3: 200 descriptor matches"), std::string::npos) << why;
  EXPECT_TRUE(verifier.lastMatches().empty());
}

TEST(RigidLoopVerifier, AcceptsTheFirstCandidateThatVerifies) {
  const VerifierScene scene(0.0);
  RigidLoopVerifier verifier(RigidLoopVerifier::Options{});
  const auto result = verifier.match(scene.input(
      {VerifierScene::kScrambled, SampleId(99), VerifierScene::kCurrent, VerifierScene::kCandidate}));
  ASSERT_EQ(result.size(), 1u);
  EXPECT_EQ(result.items[0].to, VerifierScene::kCandidate);
  const std::string& why = verifier.lastRejection();
  EXPECT_NE(why.find("keyframe 3: "), std::string::npos) << why;
  EXPECT_NE(why.find("keyframe 99: not in the map"), std::string::npos) << why;
  EXPECT_NE(why.find("keyframe 1: is the current keyframe"), std::string::npos) << why;
}

TEST(RigidLoopVerifier, LeavesOutPairsWithNonFiniteLandmarks) {
  VerifierScene scene(0.0);
  // Five of the candidate's landmarks and five of the current keyframe's, whose positions went bad.
  MapChange change;
  for (std::uint64_t j = 0; j < 5; ++j) {
    change.landmark_positions.push_back(
        {LandmarkId(10 * j), Eigen::Vector3d(std::numeric_limits<double>::quiet_NaN(), 0, 0)});
    change.landmark_positions.push_back({LandmarkId(VerifierScene::kCurrentLandmarks + 10 * j + 5),
                                         Eigen::Vector3d(0, 0, std::numeric_limits<double>::infinity())});
  }
  scene.store.apply(change);
  scene.map = scene.store.snapshot();
  RigidLoopVerifier verifier(RigidLoopVerifier::Options{});
  expectRecoversTruth(scene, verifier.match(scene.input({VerifierScene::kCandidate})), 1e-3);
  EXPECT_TRUE(verifier.lastRejection().empty()) << verifier.lastRejection();
}

// --- Essential graph ------------------------------------------------------------------------------------

// A ring of keyframes 30 cm apart, turning about the world z axis, whose map poses integrate odometry with a
// heading bias (0.17 degrees per step) and noise (1 mm, 0.03 degrees). No scale bias: an SE3 graph cannot
// shorten every edge, so a ring drawn too large stays too large. Spanning tree: k -> k-1. Covisibility: k
// with k+-1 (250), k+-2 (150), k+-3 (60, below the default threshold) and, as after a loop fusion, the last
// with the first (300; measured by the drifted map poses, so the optimiser must leave it out). One landmark
// per keyframe 2 m in front of it, observed by it and the next; every tenth has a reference keyframe that is
// gone, so its first observer (the next keyframe) carries it.
struct Ring {
  explicit Ring(int n) {
    const double radius = 0.3 * n / (2 * kPi);
    std::mt19937 rng(3);
    std::normal_distribution<double> noise(0.0, 1.0);
    Vector6d bias;
    bias << 0, 0, 0, 0, 0, 0.003;
    for (int k = 0; k < n; ++k) {
      const double angle = 2 * kPi * k / n;
      truth.emplace_back(so3Exp(Eigen::Vector3d(0, 0, angle)),
                         Eigen::Vector3d(radius * std::cos(angle), radius * std::sin(angle), 0));
      if (k == 0) {
        drifted.push_back(truth[0]);
        continue;
      }
      Vector6d step = bias;
      for (int i = 0; i < 6; ++i)
        step[i] += (i < 3 ? 0.001 : 0.0005) * noise(rng);
      drifted.push_back(drifted.back() * truth[k - 1].inverse() * truth[k] * SE3::exp(step));
    }

    const PersistentTable<SampleId, Keyframe> no_keyframes;
    PersistentTable<SampleId, Keyframe>::Editor keyframes(no_keyframes);
    for (int k = 0; k < n; ++k) {
      auto keyframe = std::make_shared<Keyframe>();
      keyframe->sample.id = SampleId(k);
      keyframe->sample.T_world_camera = drifted[k];
      keyframe->sample.features = std::make_shared<FeatureSet>();
      keyframe->landmarks = std::make_shared<std::vector<LandmarkId>>();
      if (k > 0) keyframe->parent = SampleId(k - 1);
      if (k + 1 < n) keyframe->children.push_back(SampleId(k + 1));
      if (k == 0 || k == n - 1) keyframe->covisible.push_back({SampleId(n - 1 - k), 300});
      for (const auto& [offset, weight] : {std::pair(1, 250), std::pair(2, 150), std::pair(3, 60)})
        for (const int other : {k - offset, k + offset})
          if (other >= 0 && other < n) keyframe->covisible.push_back({SampleId(other), weight});
      keyframes.set(SampleId(k), std::move(keyframe));
    }
    map.keyframes = std::move(keyframes).commit();

    const PersistentTable<LandmarkId, MapPoint> no_points;
    PersistentTable<LandmarkId, MapPoint>::Editor points(no_points);
    for (int k = 0; k + 1 < n; ++k) {
      auto point = std::make_shared<MapPoint>();
      point->landmark.id = LandmarkId(k);
      point->landmark.position_world = drifted[k] * Eigen::Vector3d(0.1, 0.2, 2.0);
      point->landmark.reference_sample = k % 10 == 5 ? SampleId(9999) : SampleId(k);
      point->observations = {{LandmarkId(k), SampleId(k % 10 == 5 ? k + 1 : k), 0},
                             {LandmarkId(k), SampleId(k % 10 == 5 ? k : k + 1), 0}};
      points.set(LandmarkId(k), std::move(point));
    }
    map.points = std::move(points).commit();
    map.newest_keyframe = SampleId(n - 1);

    loop.from = SampleId(n - 1);
    loop.to = SampleId(0);
    loop.kind = C6SampleSample::Kind::kLoopConstraint;
    loop.T_from_to = truth[n - 1].inverse() * truth[0];
  }

  EssentialGraphInput input() const { return EssentialGraphInput{&map, {loop}, {}, SampleId(0)}; }
  double positionError(const MapEstimate& result, int k) const {
    return (result.sample_poses.at(SampleId(k)).translation() - truth[k].translation()).norm();
  }

  std::vector<SE3> truth, drifted;
  KeyframeMap map;
  C6SampleSample loop;
};

TEST(EssentialGraphOptimizer, ClosesADriftedRing) {
  const Ring ring(60);
  const double drift = (ring.drifted.back().translation() - ring.truth.back().translation()).norm();
  ASSERT_GT(drift, 0.3);
  EssentialGraphOptimizer optimizer(EssentialGraphOptimizer::Options{});
  const MapEstimate result = optimizer.optimise(ring.input());
  ASSERT_EQ(result.sample_poses.size(), 60u);
  EXPECT_TRUE(result.converged);
  EXPECT_GT(result.final_cost, 0);
  EXPECT_LT(ring.positionError(result, 59), 0.1 * drift);
  for (int k = 0; k < 60; ++k) {
    EXPECT_LT(ring.positionError(result, k), 0.1 * drift) << "keyframe " << k;
    const SE3 error = ring.truth[k].inverse() * result.sample_poses.at(SampleId(k));
    EXPECT_LT(degrees(error.rotationAngle()), 1.0) << "keyframe " << k;
  }
}

TEST(EssentialGraphOptimizer, HoldsTheFixedKeyframe) {
  const Ring ring(60);
  EssentialGraphOptimizer optimizer(EssentialGraphOptimizer::Options{});
  EssentialGraphInput input = ring.input();
  input.fixed = SampleId(30);
  const MapEstimate result = optimizer.optimise(input);
  EXPECT_TRUE(result.sample_poses.at(SampleId(30)).matrix().isApprox(ring.drifted[30].matrix(), 1e-12));
  EXPECT_GT((result.sample_poses.at(SampleId(0)).translation() - ring.drifted[0].translation()).norm(), 0.1);
  // Without a valid one, the root holds still.
  input.fixed = SampleId();
  const MapEstimate rooted = optimizer.optimise(input);
  EXPECT_TRUE(rooted.sample_poses.at(SampleId(0)).matrix().isApprox(ring.drifted[0].matrix(), 1e-12));
  const double drift = (ring.drifted.back().translation() - ring.truth.back().translation()).norm();
  EXPECT_LT(ring.positionError(rooted, 59), 0.1 * drift);
}

TEST(EssentialGraphOptimizer, MovesLandmarksWithTheirReferenceKeyframe) {
  const Ring ring(60);
  EssentialGraphOptimizer optimizer(EssentialGraphOptimizer::Options{});
  const MapEstimate result = optimizer.optimise(ring.input());
  ASSERT_EQ(result.landmark_positions.size(), 59u);
  for (int k = 0; k + 1 < 60; ++k) {
    const int reference = k % 10 == 5 ? k + 1 : k;
    const Eigen::Vector3d expected =
        result.sample_poses.at(SampleId(reference)) *
        (ring.drifted[reference].inverse() * ring.map.point(LandmarkId(k))->landmark.position_world);
    EXPECT_LT((result.landmark_positions.at(LandmarkId(k)) - expected).norm(), 1e-9) << "landmark " << k;
  }
}

TEST(EssentialGraphOptimizer, StartsFromTheCorrectedPosesButMeasuresWithTheMapPoses) {
  const Ring ring(60);
  EssentialGraphOptimizer optimizer(EssentialGraphOptimizer::Options{});
  EssentialGraphInput input = ring.input();
  // The loop closer's feed-forward correction of the current keyframe's neighbourhood.
  for (int k = 55; k < 60; ++k)
    input.corrected_poses[SampleId(k)] = ring.truth[k];
  const MapEstimate corrected = optimizer.optimise(input);
  const MapEstimate plain = optimizer.optimise(ring.input());
  EXPECT_TRUE(corrected.converged);
  for (int k = 0; k < 60; ++k)
    EXPECT_LT((corrected.sample_poses.at(SampleId(k)).translation() -
               plain.sample_poses.at(SampleId(k)).translation())
                  .norm(),
              1e-3);
  // A landmark moves with its reference's correction from its map pose, not from the corrected start.
  const Eigen::Vector3d expected =
      corrected.sample_poses.at(SampleId(57)) *
      (ring.drifted[57].inverse() * ring.map.point(LandmarkId(57))->landmark.position_world);
  EXPECT_LT((corrected.landmark_positions.at(LandmarkId(57)) - expected).norm(), 1e-9);
}

TEST(EssentialGraphOptimizer, KeepsTheStartOfAKeyframeWithoutEdges) {
  KeyframeMap map;
  const PersistentTable<SampleId, Keyframe> none;
  PersistentTable<SampleId, Keyframe>::Editor keyframes(none);
  for (int k = 0; k < 2; ++k) {
    auto keyframe = std::make_shared<Keyframe>();
    keyframe->sample.id = SampleId(k);
    keyframe->sample.T_world_camera = SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(k, 0, 0));
    keyframe->landmarks = std::make_shared<std::vector<LandmarkId>>();
    keyframes.set(SampleId(k), std::move(keyframe));
  }
  map.keyframes = std::move(keyframes).commit();
  const SE3 start(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1, 2, 3));
  EssentialGraphOptimizer optimizer(EssentialGraphOptimizer::Options{});
  const MapEstimate result =
      optimizer.optimise(EssentialGraphInput{&map, {}, {{SampleId(1), start}}, SampleId()});
  EXPECT_TRUE(result.converged);
  EXPECT_TRUE(result.sample_poses.at(SampleId(1)).matrix().isApprox(start.matrix()));
}

TEST(EssentialGraphOptimizer, RejectsALoopConstraintWithoutTransform) {
  const Ring ring(10);
  EssentialGraphInput input = ring.input();
  input.loop_constraints[0].T_from_to.reset();
  EssentialGraphOptimizer optimizer(EssentialGraphOptimizer::Options{});
  EXPECT_THROW(optimizer.optimise(input), std::invalid_argument);
}

// Invalid input must be left out and counted, never reach Ceres: a residual naming one block twice is a
// CHECK failure there, which kills the test process (and the daemon), and a non-finite value fails the solve.

const double kNaN = std::numeric_limits<double>::quiet_NaN();

void editKeyframe(Ring& ring, int k, const std::function<void(Keyframe&)>& edit) {
  PersistentTable<SampleId, Keyframe>::Editor keyframes(ring.map.keyframes);
  auto keyframe = std::make_shared<Keyframe>(*ring.map.keyframes.find(SampleId(k)));
  edit(*keyframe);
  keyframes.set(SampleId(k), std::move(keyframe));
  ring.map.keyframes = std::move(keyframes).commit();
}

// The ring closed as without the bad items: every keyframe but those `left_out` within 10% of the drift.
void expectClosed(const Ring& ring, const MapEstimate& result, const std::set<int>& left_out = {}) {
  const double drift = (ring.drifted.back().translation() - ring.truth.back().translation()).norm();
  EXPECT_TRUE(result.converged);
  EXPECT_EQ(result.sample_poses.size(), ring.truth.size() - left_out.size());
  for (int k = 0; k < static_cast<int>(ring.truth.size()); ++k) {
    if (left_out.count(k)) continue;
    EXPECT_LT(ring.positionError(result, k), 0.1 * drift) << "keyframe " << k;
  }
}

TEST(EssentialGraphOptimizer, LeavesOutALoopConstraintFromAKeyframeToItself) {
  const Ring ring(60);
  EssentialGraphInput input = ring.input();
  C6SampleSample self = ring.loop;
  self.from = self.to = SampleId(30);
  self.T_from_to = SE3::identity();
  input.loop_constraints.push_back(self);
  EssentialGraphOptimizer optimizer(EssentialGraphOptimizer::Options{});
  const MapEstimate result = optimizer.optimise(input);
  EXPECT_EQ(result.skipped_inputs, 1u);
  EXPECT_EQ(result.skipped_detail, "loop constraint 30 -> 30: a self edge");
  expectClosed(ring, result);
}

TEST(EssentialGraphOptimizer, LeavesOutAParentOrCovisibleEntryNamingTheKeyframeItself) {
  Ring ring(60);
  editKeyframe(ring, 20, [](Keyframe& k) { k.parent = k.sample.id; });
  editKeyframe(ring, 40, [](Keyframe& k) { k.covisible.insert(k.covisible.begin(), {k.sample.id, 500}); });
  EssentialGraphOptimizer optimizer(EssentialGraphOptimizer::Options{});
  const MapEstimate result = optimizer.optimise(ring.input());
  EXPECT_EQ(result.skipped_inputs, 2u);
  EXPECT_NE(result.skipped_detail.find("keyframe 20: the parent of itself"), std::string::npos)
      << result.skipped_detail;
  EXPECT_NE(result.skipped_detail.find("keyframe 40: covisible with itself"), std::string::npos)
      << result.skipped_detail;
  expectClosed(ring, result);
}

TEST(EssentialGraphOptimizer, LeavesOutAKeyframeWithANonFinitePose) {
  Ring ring(60);
  editKeyframe(ring, 10, [](Keyframe& k) {
    k.sample.T_world_camera = SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(kNaN, 0, 0));
  });
  EssentialGraphInput input = ring.input();
  input.corrected_poses[SampleId(50)] = SE3(Eigen::Quaterniond(kNaN, 0, 0, 0), Eigen::Vector3d::Zero());
  EssentialGraphOptimizer optimizer(EssentialGraphOptimizer::Options{});
  // Keyframe 50's map pose is fine but its start is not: it is left out as well.
  const MapEstimate result = optimizer.optimise(input);
  EXPECT_EQ(result.skipped_inputs, 2u);
  EXPECT_EQ(result.sample_poses.count(SampleId(10)), 0u);
  EXPECT_EQ(result.sample_poses.count(SampleId(50)), 0u);
  expectClosed(ring, result, {10, 50});
  // Landmarks 10 and 50, whose reference keyframe is left out, move with their other observer.
  for (const auto& [id, position] : result.landmark_positions)
    EXPECT_TRUE(position.allFinite()) << "landmark " << id.value;
}

TEST(EssentialGraphOptimizer, LeavesOutALoopConstraintWithANonFiniteTransform) {
  const Ring ring(60);
  EssentialGraphInput input = ring.input();
  C6SampleSample broken = ring.loop;
  broken.from = SampleId(58);
  broken.T_from_to = SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, kNaN, 0));
  input.loop_constraints.push_back(broken);
  EssentialGraphOptimizer optimizer(EssentialGraphOptimizer::Options{});
  const MapEstimate result = optimizer.optimise(input);
  EXPECT_EQ(result.skipped_inputs, 1u);
  EXPECT_EQ(result.skipped_detail, "loop constraint 58 -> 0: T_from_to not finite");
  expectClosed(ring, result);
}

TEST(EssentialGraphOptimizer, OptimisesTwoHundredKeyframes) {
  const Ring ring(200);
  const double drift = (ring.drifted.back().translation() - ring.truth.back().translation()).norm();
  EssentialGraphOptimizer optimizer(EssentialGraphOptimizer::Options{});
  const auto start = std::chrono::steady_clock::now();
  const MapEstimate result = optimizer.optimise(ring.input());
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  RecordProperty("essential_graph_200_ms", std::to_string(ms));
  std::printf("essential graph of 200 keyframes: %.2f ms (last keyframe %.3f -> %.3f m)\n", ms, drift,
              ring.positionError(result, 199));
  ASSERT_EQ(result.sample_poses.size(), 200u);
  EXPECT_LT(ring.positionError(result, 199), 0.1 * drift);
}

// --- Configuration ---------------------------------------------------------------------------------------

// Each one-key YAML must be refused by the component's Parameters constructor, naming the key.
template <class Component>
void expectRejectedNamingTheKey(std::initializer_list<const char*> yamls) {
  for (const char* yaml : yamls) {
    Parameters parameters(YAML::Load(yaml), "loop_closing.slot");
    const std::string key = YAML::Load(yaml).begin()->first.as<std::string>();
    try {
      Component component(parameters);
      ADD_FAILURE() << yaml << " was accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("loop_closing.slot." + key), std::string::npos) << e.what();
    }
  }
}

TEST(LoopGeometryConfiguration, ParametersRejectBadValuesNamingTheKey) {
  expectRejectedNamingTheKey<RigidLoopVerifier>(
      {"{ratio: 0}", "{max_descriptor_distance: 50}", "{min_matches: 3}", "{ransac_iterations: 0}",
       "{chi2: -1}", "{min_inliers: 2}", "{covisible_neighbours: -1}", "{min_projected_matches: 0}"});
  expectRejectedNamingTheKey<EssentialGraphOptimizer>({"{iterations: 0}", "{min_covisibility_weight: 0}"});
}

TEST(LoopGeometryConfiguration, BothAreBuiltFromACompositionByName) {
  ComponentRegistry registry;
  RigidLoopVerifier::registerWith(registry);
  EssentialGraphOptimizer::registerWith(registry);
  auto composition = Composition::parse(R"(
loop_closing:
  verifier: {component: rigid_loop_verifier, params: {min_projected_matches: 50, ratio: 0.7}}
  optimiser: {component: ceres_essential_graph_optimizer, params: {iterations: 10, min_covisibility_weight: 50}}
)");
  const auto verifier_component = registry.create<CComponent<LoopVerificationInput, C6SampleSample>>(
      composition.slot("loop_closing", "verifier"));
  const auto* verifier = dynamic_cast<const RigidLoopVerifier*>(verifier_component.get());
  ASSERT_NE(verifier, nullptr);
  EXPECT_EQ(verifier->options().min_projected_matches, 50);
  EXPECT_DOUBLE_EQ(verifier->options().ratio, 0.7);
  const auto optimiser_component =
      registry.create<OEComponent<EssentialGraphInput>>(composition.slot("loop_closing", "optimiser"));
  const auto* optimizer = dynamic_cast<const EssentialGraphOptimizer*>(optimiser_component.get());
  ASSERT_NE(optimizer, nullptr);
  EXPECT_EQ(optimizer->options().iterations, 10);
  EXPECT_EQ(optimizer->options().min_covisibility_weight, 50);
}

}  // namespace
}  // namespace modslam
