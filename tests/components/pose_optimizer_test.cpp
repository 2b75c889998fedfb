#include "components/tracking/pose_optimizer.hpp"

#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "components/features/orb_descriptor.hpp"
#include "core/composition/component_registry.hpp"

namespace modslam {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kFocal = 525.0;

enum class Sensor { kMono, kStereo, kMixed };

struct SceneSpec {
  int points = 300;
  double outlier_ratio = 0.0;
  double noise_px = 0.0;  // standard deviation at octave 0, scaled by the octave's scale like real features
  Sensor sensor = Sensor::kMixed;
  double min_depth = 2.0, max_depth = 5.0;
  unsigned seed = 1;
};

// A frame observing random landmarks from a known pose, with its C2 matches in the optimiser's input form.
struct Scene {
  PinholeCamera camera{640, 480, kFocal, kFocal, 319.5, 239.5};
  double bf = 0.08 * kFocal;
  SE3 T_world_camera;
  FeatureSet features;
  CorrespondenceSet<C2FeatureLandmark> matches;
  std::vector<Eigen::Vector3d> landmarks;
  std::vector<bool> outlier;

  PoseOptimizationInput input(const SE3& initial) const {
    return PoseOptimizationInput{&features, &matches, landmarks, camera, bf, initial};
  }
};

Scene makeScene(const SceneSpec& spec) {
  Scene scene;
  std::mt19937 rng(spec.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_int_distribution<int> octave(0, 7);
  scene.T_world_camera = SE3(so3Exp(Eigen::Vector3d(0.1, -0.3, 0.05)), Eigen::Vector3d(1.0, -0.5, 2.0));
  scene.features.descriptor_kind = kOrbDescriptorKind;
  scene.features.pyramid = ScalePyramid::make(8, 1.2f);

  for (int i = 0; i < spec.points; ++i) {
    const Eigen::Vector2d pixel(10 + unit(rng) * 620, 10 + unit(rng) * 460);
    const double depth = spec.min_depth + unit(rng) * (spec.max_depth - spec.min_depth);
    const Eigen::Vector3d p_camera = scene.camera.unproject(pixel, depth);
    const bool stereo = spec.sensor == Sensor::kStereo || (spec.sensor == Sensor::kMixed && i % 2 == 0);
    const bool is_outlier = unit(rng) < spec.outlier_ratio;

    Keypoint kp;
    kp.octave = octave(rng);
    const double sigma = spec.noise_px * scene.features.pyramid.scale[kp.octave];
    Eigen::Vector2d observed = pixel + sigma * Eigen::Vector2d(gauss(rng), gauss(rng));
    double right_u = pixel.x() - scene.bf / depth + sigma * gauss(rng);
    if (is_outlier) {
      observed = Eigen::Vector2d(unit(rng) * 640, unit(rng) * 480);
      right_u = observed.x() - unit(rng) * 40;
    }
    kp.raw = kp.undistorted = observed.cast<float>();
    scene.features.keypoints.push_back(kp);
    scene.features.right_u.push_back(stereo ? static_cast<float>(right_u) : -1.0f);
    scene.matches.items.push_back({static_cast<FeatureIndex>(i), LandmarkId(1000 + i), 0});
    scene.landmarks.push_back(scene.T_world_camera * p_camera);
    scene.outlier.push_back(is_outlier);
  }
  return scene;
}

// The true pose moved by `metres` along a fixed direction and rotated by `degrees` about a fixed axis.
SE3 perturbed(const SE3& pose, double metres, double degrees) {
  Vector6d xi;
  xi.head<3>() = Eigen::Vector3d(1, -1, 0.5).normalized() * metres;
  xi.tail<3>() = Eigen::Vector3d(-0.3, 1, 0.2).normalized() * degrees * kPi / 180.0;
  const SE3 delta = SE3::exp(xi);
  return SE3(pose.rotation() * delta.rotation(), pose.translation() + delta.translation());
}

double translationError(const SE3& a, const SE3& b) {
  return (a.translation() - b.translation()).norm();
}
double rotationErrorDeg(const SE3& a, const SE3& b) {
  return (a.inverse() * b).rotationAngle() * 180.0 / kPi;
}

struct Flags {
  int missed_outliers = 0;   // outliers reported as inliers
  int rejected_inliers = 0;  // true matches reported as outliers
};
Flags compareFlags(const Scene& scene, const SamplePoseEstimate& estimate) {
  Flags flags;
  for (std::size_t i = 0; i < scene.outlier.size(); ++i) {
    if (scene.outlier[i] && estimate.inlier_mask[i]) ++flags.missed_outliers;
    if (!scene.outlier[i] && !estimate.inlier_mask[i]) ++flags.rejected_inliers;
  }
  return flags;
}

void expectExactRecovery(Sensor sensor, unsigned seed) {
  const Scene scene = makeScene({.points = 300, .outlier_ratio = 0.3, .sensor = sensor, .seed = seed});
  PoseOptimizer optimizer(PoseOptimizer::Options{});
  const auto estimate = optimizer.estimate(scene.input(perturbed(scene.T_world_camera, 0.05, 3.0)));
  ASSERT_TRUE(estimate.valid) << estimate.failure_reason;
  EXPECT_LT(translationError(estimate.T_world_camera.pose, scene.T_world_camera), 1e-3);
  EXPECT_LT(rotationErrorDeg(estimate.T_world_camera.pose, scene.T_world_camera), 0.05);
  ASSERT_EQ(estimate.inlier_mask.size(), scene.matches.size());
  const Flags flags = compareFlags(scene, estimate);
  EXPECT_LE(flags.missed_outliers, 1);
  EXPECT_EQ(flags.rejected_inliers, 0);
  const auto true_inliers = std::count(scene.outlier.begin(), scene.outlier.end(), false);
  EXPECT_NEAR(static_cast<double>(estimate.inliers), static_cast<double>(true_inliers), 1.0);
}

TEST(PoseOptimizer, RecoversExactPoseAndFlagsOutliersMixedMonoStereo) {
  expectExactRecovery(Sensor::kMixed, 1);
}

TEST(PoseOptimizer, RecoversExactPoseMonocularOnly) {
  expectExactRecovery(Sensor::kMono, 2);
}

TEST(PoseOptimizer, RecoversExactPoseStereoOnly) {
  expectExactRecovery(Sensor::kStereo, 3);
}

TEST(PoseOptimizer, StaysAccurateUnderPixelNoise) {
  for (unsigned seed = 10; seed < 15; ++seed) {
    const Scene scene = makeScene({.points = 300, .outlier_ratio = 0.1, .noise_px = 1.0, .seed = seed});
    PoseOptimizer optimizer(PoseOptimizer::Options{});
    const auto estimate = optimizer.estimate(scene.input(perturbed(scene.T_world_camera, 0.05, 3.0)));
    ASSERT_TRUE(estimate.valid) << estimate.failure_reason;
    EXPECT_LT(translationError(estimate.T_world_camera.pose, scene.T_world_camera), 0.01) << "seed " << seed;
    EXPECT_LT(rotationErrorDeg(estimate.T_world_camera.pose, scene.T_world_camera), 0.3) << "seed " << seed;
    // Noise makes ~5% of the true matches fail the 95% chi-square test; outliers must still not get in.
    EXPECT_LE(compareFlags(scene, estimate).missed_outliers, 1);
  }
}

TEST(PoseOptimizer, CovarianceIsConsistentWithTheError) {
  const Scene scene = makeScene({.points = 300, .noise_px = 1.0, .seed = 21});
  PoseOptimizer optimizer(PoseOptimizer::Options{});
  const auto estimate = optimizer.estimate(scene.input(perturbed(scene.T_world_camera, 0.05, 3.0)));
  ASSERT_TRUE(estimate.valid) << estimate.failure_reason;
  ASSERT_TRUE(estimate.T_world_camera.covariance_known);
  const Matrix6d& covariance = estimate.T_world_camera.covariance;
  EXPECT_TRUE(covariance.isApprox(covariance.transpose(), 1e-9));
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Matrix6d>(covariance).eigenvalues().minCoeff(), 0);
  // The error, as a right perturbation of the estimate, should be a plausible draw: Mahalanobis distance
  // well inside the chi-square(6) tail (99.9% quantile 22.5).
  const Vector6d error = (estimate.T_world_camera.pose.inverse() * scene.T_world_camera).log();
  EXPECT_LT(error.dot(covariance.ldlt().solve(error)), 22.5);
}

TEST(PoseOptimizer, ReusesItsPoolsAcrossCallsOfDifferentSizes) {
  PoseOptimizer optimizer(PoseOptimizer::Options{});
  for (const int points : {500, 40, 300}) {
    const Scene scene =
        makeScene({.points = points, .outlier_ratio = 0.2, .seed = static_cast<unsigned>(points)});
    const auto estimate = optimizer.estimate(scene.input(perturbed(scene.T_world_camera, 0.05, 3.0)));
    ASSERT_TRUE(estimate.valid) << estimate.failure_reason;
    EXPECT_LT(translationError(estimate.T_world_camera.pose, scene.T_world_camera), 1e-3) << points;
    EXPECT_EQ(compareFlags(scene, estimate).rejected_inliers, 0) << points;
  }
}

TEST(PoseOptimizer, TooFewMatchesIsInvalidWithAReason) {
  const Scene scene = makeScene({.points = 5});
  PoseOptimizer optimizer(PoseOptimizer::Options{});
  const auto estimate = optimizer.estimate(scene.input(scene.T_world_camera));
  EXPECT_FALSE(estimate.valid);
  EXPECT_EQ(estimate.failure_reason, "too few matches (5 < 10)");
}

TEST(PoseOptimizer, MostlyOutliersIsInvalidWithAReason) {
  const Scene scene = makeScene({.points = 30, .outlier_ratio = 0.9, .seed = 4});
  PoseOptimizer optimizer(PoseOptimizer::Options{});
  const auto estimate = optimizer.estimate(scene.input(perturbed(scene.T_world_camera, 0.05, 3.0)));
  EXPECT_FALSE(estimate.valid);
  EXPECT_NE(estimate.failure_reason.find("too few inliers after optimisation"), std::string::npos)
      << estimate.failure_reason;
}

TEST(PoseOptimizer, MismatchedInputIsInvalidWithAReason) {
  Scene scene = makeScene({.points = 20});
  scene.landmarks.pop_back();
  PoseOptimizer optimizer(PoseOptimizer::Options{});
  const auto estimate = optimizer.estimate(scene.input(scene.T_world_camera));
  EXPECT_FALSE(estimate.valid);
  EXPECT_EQ(estimate.failure_reason, "landmark_positions has 19 entries for 20 matches");
}

// Non-finite input is an invalid estimate with a reason or a match left out, never an exception (the
// tracking thread catches none) nor a Ceres failure of the whole frame.

const double kNaN = std::numeric_limits<double>::quiet_NaN();

TEST(PoseOptimizer, LeavesOutMatchesWithNonFiniteValues) {
  Scene scene = makeScene({.points = 300, .outlier_ratio = 0.1, .seed = 31});
  scene.landmarks[3].x() = kNaN;
  scene.landmarks[8].z() = std::numeric_limits<double>::infinity();
  scene.features.keypoints[12].undistorted.y() = std::numeric_limits<float>::quiet_NaN();
  ASSERT_GE(scene.features.right_u[20], 0);  // even matches have depth in the mixed scene
  scene.features.right_u[20] = std::numeric_limits<float>::infinity();
  for (const int i : {3, 8, 12, 20})
    scene.outlier[i] = true;
  PoseOptimizer optimizer(PoseOptimizer::Options{});
  const auto estimate = optimizer.estimate(scene.input(perturbed(scene.T_world_camera, 0.05, 3.0)));
  ASSERT_TRUE(estimate.valid) << estimate.failure_reason;
  EXPECT_LT(translationError(estimate.T_world_camera.pose, scene.T_world_camera), 1e-3);
  EXPECT_LT(rotationErrorDeg(estimate.T_world_camera.pose, scene.T_world_camera), 0.05);
  for (const int i : {3, 8, 12, 20})
    EXPECT_FALSE(estimate.inlier_mask[i]) << i;
  EXPECT_EQ(compareFlags(scene, estimate).rejected_inliers, 0);
  EXPECT_TRUE(estimate.T_world_camera.covariance.allFinite());
}

TEST(PoseOptimizer, ANonFiniteStartOrTooFewUsableMatchesIsInvalidWithAReason) {
  Scene scene = makeScene({.points = 20});
  PoseOptimizer optimizer(PoseOptimizer::Options{});
  const SE3 nowhere(Eigen::Quaterniond::Identity(), Eigen::Vector3d(kNaN, 0, 0));
  const auto no_start = optimizer.estimate(scene.input(nowhere));
  EXPECT_FALSE(no_start.valid);
  EXPECT_EQ(no_start.failure_reason, "the initial pose is not finite");

  for (int i = 0; i < 12; ++i)
    scene.landmarks[i].y() = kNaN;
  const auto few = optimizer.estimate(scene.input(scene.T_world_camera));
  EXPECT_FALSE(few.valid);
  EXPECT_EQ(few.failure_reason, "too few usable matches (8 < 10; 12 with non-finite values)");
}

TEST(PoseOptimizer, ParametersRejectBadValuesNamingTheKey) {
  for (const char* yaml : {"{rounds: 0}", "{iterations_per_round: -1}", "{min_inliers: 2}", "{chi2_mono: 0}",
                           "{chi2_stereo: -3.0}"}) {
    Parameters parameters(YAML::Load(yaml), "tracking.pose_optimizer");
    const std::string key = YAML::Load(yaml).begin()->first.as<std::string>();
    try {
      PoseOptimizer optimizer(parameters);
      ADD_FAILURE() << yaml << " was accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("tracking.pose_optimizer." + key), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(PoseOptimizer(PoseOptimizer::Options{.rounds = 0}), ConfigError);
}

TEST(PoseOptimizer, IsBuiltFromACompositionByName) {
  ComponentRegistry registry;
  PoseOptimizer::registerWith(registry);
  auto composition = Composition::parse(R"(
tracking:
  pose_optimizer: {component: ceres_pose_optimizer, params: {rounds: 3, min_inliers: 15}}
)");
  auto component =
      registry.create<XComponent<PoseOptimizationInput>>(composition.slot("tracking", "pose_optimizer"));
  auto* optimizer = dynamic_cast<PoseOptimizer*>(component.get());
  ASSERT_NE(optimizer, nullptr);
  EXPECT_EQ(optimizer->options().rounds, 3);
  EXPECT_EQ(optimizer->options().min_inliers, 15);

  auto misspelt = Composition::parse(
      "tracking:\n  pose_optimizer: {component: ceres_pose_optimizer, params: {round: 3}}\n");
  EXPECT_THROW(
      registry.create<XComponent<PoseOptimizationInput>>(misspelt.slot("tracking", "pose_optimizer")),
      ConfigError);
}

}  // namespace
}  // namespace modslam
