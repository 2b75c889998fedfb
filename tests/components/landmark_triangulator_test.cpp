#include "components/mapping/landmark_triangulator.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "core/composition/component_registry.hpp"

namespace modslam {
namespace {

using Outcome = LandmarkTriangulator::Outcome;

// Two keyframes `baseline` apart (mostly sideways, slightly rotated) and points between `near` and `far`
// metres in front of keyframe 1, visible in both. Point k is feature k in both sets and match k.
struct Scene {
  Scene(unsigned seed, double baseline, double near, double far, int points = 200) : rng(seed) {
    T_world_camera1 = SE3(so3Exp(Eigen::Vector3d(0.05, -0.1, 0.02)), Eigen::Vector3d(0.3, -0.2, 0.1));
    T_world_camera2 = T_world_camera1 * SE3(so3Exp(Eigen::Vector3d(0.01, -0.04, 0.01)),
                                            baseline * Eigen::Vector3d(0.95, 0.1, 0.3).normalized());
    for (FeatureSet* f : {&features1, &features2})
      f->pyramid = ScalePyramid::make(8, 1.2f);
    while (static_cast<int>(truth.size()) < points) {
      const Eigen::Vector2d pixel1(uniform(10, 630), uniform(10, 470));
      const Eigen::Vector3d world = T_world_camera1 * camera.unproject(pixel1, uniform(near, far));
      const auto pixel2 = camera.project(T_world_camera2.inverse() * world);
      if (!pixel2 || !camera.isInImage(*pixel2, 10)) continue;
      add(pixel1, *pixel2, 0, 0);
      truth.push_back(world);
    }
  }

  double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }

  void add(const Eigen::Vector2d& pixel1, const Eigen::Vector2d& pixel2, int octave1, int octave2) {
    for (auto [f, pixel, octave] :
         {std::tuple{&features1, pixel1, octave1}, std::tuple{&features2, pixel2, octave2}}) {
      Keypoint kp;
      kp.raw = kp.undistorted = pixel.cast<float>();
      kp.octave = octave;
      f->keypoints.push_back(kp);
    }
    const auto index = static_cast<FeatureIndex>(matches.size());
    matches.items.push_back(C1FeatureFeature{index, index, 0});
  }

  // Gaussian pixel noise of `sigma` px on every feature of both keyframes.
  void addNoise(double sigma) {
    std::normal_distribution<double> noise(0, sigma);
    for (FeatureSet* f : {&features1, &features2})
      for (Keypoint& kp : f->keypoints)
        kp.undistorted += Eigen::Vector2f(float(noise(rng)), float(noise(rng)));
  }

  // Stereo/RGB-D measurements (exact) for keyframe 1's features.
  void giveDepth1(double bf) {
    features1.depth.clear();
    features1.right_u.clear();
    for (std::size_t k = 0; k < truth.size(); ++k) {
      const double z = (T_world_camera1.inverse() * truth[k]).z();
      features1.depth.push_back(float(z));
      features1.right_u.push_back(float(features1.keypoints[k].undistorted.x() - bf / z));
    }
  }

  TriangulationInput input(double bf = 0) const {
    TriangulationInput in;
    in.features1 = &features1;
    in.features2 = &features2;
    in.camera = &camera;
    in.bf = bf;
    in.T_world_camera1 = T_world_camera1;
    in.T_world_camera2 = T_world_camera2;
    in.matches = &matches;
    return in;
  }

  std::mt19937 rng;
  PinholeCamera camera{640, 480, 525.0, 525.0, 319.5, 239.5};
  SE3 T_world_camera1, T_world_camera2;
  FeatureSet features1, features2;
  CorrespondenceSet<C1FeatureFeature> matches;
  std::vector<Eigen::Vector3d> truth;
};

int count(const std::vector<Outcome>& outcomes, Outcome outcome) {
  return static_cast<int>(std::count(outcomes.begin(), outcomes.end(), outcome));
}

TEST(LandmarkTriangulator, RecoversPointsFromExactPixels) {
  Scene scene(1, 0.25, 2.0, 6.0);
  LandmarkTriangulator triangulator(LandmarkTriangulator::Options{});
  const auto result = triangulator.triangulate(scene.input());
  ASSERT_EQ(result.outcomes.size(), scene.truth.size());
  EXPECT_EQ(count(result.outcomes, Outcome::kAccepted), static_cast<int>(scene.truth.size()));
  ASSERT_EQ(result.estimates.landmarks.size(), scene.truth.size());
  ASSERT_EQ(result.pairs.size(), scene.truth.size());
  double worst = 0;
  for (std::size_t k = 0; k < result.estimates.landmarks.size(); ++k) {
    const LandmarkEstimate& e = result.estimates.landmarks[k];
    EXPECT_EQ(e.feature, result.pairs[k].query);
    worst = std::max(worst, (e.position_world - scene.truth[e.feature]).norm());
  }
  EXPECT_LT(worst, 0.003);
  // The role interface returns the same estimates.
  const LandmarkEstimates estimates = triangulator.estimate(scene.input());
  ASSERT_EQ(estimates.landmarks.size(), result.estimates.landmarks.size());
  for (std::size_t k = 0; k < estimates.landmarks.size(); ++k)
    EXPECT_EQ(estimates.landmarks[k].position_world, result.estimates.landmarks[k].position_world);
}

TEST(LandmarkTriangulator, ErrorWithOnePixelNoiseFollowsTheDepthUncertainty) {
  // 30 cm baseline, 2-4 m: the depth error is z^2 / (f b) per pixel of disparity error (2.5 to 10 cm), and
  // 1 px noise in each view is a disparity error of sqrt(2) px; the lateral error is far smaller. So the
  // error divided by z^2 / (f b) is about |N(0, 1.41)|: median 0.95, 95th percentile 2.8, with a longer tail
  // towards the image corners, where the oblique rays see a shorter effective baseline.
  Scene scene(2, 0.30, 2.0, 4.0, 300);
  scene.addNoise(1.0);
  LandmarkTriangulator triangulator(LandmarkTriangulator::Options{});
  const auto result = triangulator.triangulate(scene.input());
  // 5.991 keeps 95% of a 2-dof chi-square per view.
  EXPECT_GT(count(result.outcomes, Outcome::kAccepted), 0.85 * scene.truth.size());
  std::vector<double> errors, normalised;
  for (const LandmarkEstimate& e : result.estimates.landmarks) {
    const double z = (scene.T_world_camera1.inverse() * scene.truth[e.feature]).z();
    const double error = (e.position_world - scene.truth[e.feature]).norm();
    errors.push_back(error);
    normalised.push_back(error / (z * z / (scene.camera.fx() * 0.30)));
  }
  std::sort(errors.begin(), errors.end());
  std::sort(normalised.begin(), normalised.end());
  EXPECT_LT(errors[errors.size() / 2], 0.08);
  EXPECT_LT(normalised[normalised.size() / 2], 1.5);
  EXPECT_LT(normalised[normalised.size() * 95 / 100], 5.0);
}

TEST(LandmarkTriangulator, RejectsNearParallelRays) {
  Scene scene(3, 0.25, 300.0, 1000.0, 50);
  LandmarkTriangulator triangulator(LandmarkTriangulator::Options{});
  const auto result = triangulator.triangulate(scene.input());
  EXPECT_EQ(count(result.outcomes, Outcome::kNoParallax), 50);
  EXPECT_TRUE(result.estimates.landmarks.empty());
  // A looser parallax bound lets them through (exact pixels, so they still reproject).
  LandmarkTriangulator loose(LandmarkTriangulator::Options{.min_parallax_cos = 1.0});
  EXPECT_EQ(count(loose.triangulate(scene.input()).outcomes, Outcome::kAccepted), 50);
}

TEST(LandmarkTriangulator, RejectsPointsBehindTheCameras) {
  Scene scene(4, 0.30, 2.0, 4.0, 20);
  // Keyframe 2 sees the mirror image of each point through keyframe 1's centre: the rays meet behind both.
  const Eigen::Matrix3d K = scene.camera.intrinsicMatrix();
  for (std::size_t k = 0; k < scene.truth.size(); ++k) {
    const Eigen::Vector3d mirror = 2 * scene.T_world_camera1.translation() - scene.truth[k];
    const Eigen::Vector3d p2 = scene.T_world_camera2.inverse() * mirror;
    ASSERT_LT(p2.z(), 0);
    scene.features2.keypoints[k].undistorted = (K * p2).hnormalized().cast<float>();
  }
  LandmarkTriangulator triangulator(LandmarkTriangulator::Options{});
  const auto result = triangulator.triangulate(scene.input());
  EXPECT_EQ(count(result.outcomes, Outcome::kBehindCamera), 20);
}

TEST(LandmarkTriangulator, RejectsAMismatchedPairByItsReprojectionError) {
  Scene scene(5, 0.30, 2.0, 4.0, 40);
  // Move every other keyframe-2 feature 15 px across its epipolar line: no point explains both pixels.
  const SE3 T_21 = scene.T_world_camera2.inverse() * scene.T_world_camera1;
  const Eigen::Matrix3d K_inv = scene.camera.intrinsicMatrix().inverse();
  const Eigen::Matrix3d F = K_inv.transpose() * skew(T_21.translation()) * T_21.rotationMatrix() * K_inv;
  for (std::size_t k = 0; k < scene.truth.size(); k += 2) {
    const Eigen::Vector3d line = F * scene.features1.keypoints[k].undistorted.cast<double>().homogeneous();
    scene.features2.keypoints[k].undistorted += (15.0 * line.head<2>().normalized()).cast<float>();
  }
  LandmarkTriangulator triangulator(LandmarkTriangulator::Options{});
  const auto result = triangulator.triangulate(scene.input());
  for (std::size_t k = 0; k < scene.truth.size(); ++k)
    EXPECT_EQ(result.outcomes[k], k % 2 ? Outcome::kAccepted : Outcome::kReprojection) << k;
  for (const C1FeatureFeature& pair : result.pairs)
    EXPECT_EQ(pair.query % 2, 1u);
}

TEST(LandmarkTriangulator, RejectsInconsistentScales) {
  Scene scene(6, 0.30, 2.0, 4.0, 0);
  const std::vector<std::pair<int, int>> octaves = {{0, 0}, {0, 2}, {2, 0}, {3, 4}, {0, 5}, {6, 0}, {0, 7}};
  for (const auto& [o1, o2] : octaves) {
    const Eigen::Vector2d pixel1(scene.uniform(100, 540), scene.uniform(100, 380));
    const Eigen::Vector3d world = scene.T_world_camera1 * scene.camera.unproject(pixel1, 3.0);
    scene.add(pixel1, *scene.camera.project(scene.T_world_camera2.inverse() * world), o1, o2);
    scene.truth.push_back(world);
  }
  LandmarkTriangulator triangulator(LandmarkTriangulator::Options{});
  const auto outcomes = triangulator.triangulate(scene.input()).outcomes;
  // Distances from the two centres agree within 10%, so only octave ratios beyond 1.5 x 1.2 fail.
  const std::vector<Outcome> expected = {Outcome::kAccepted, Outcome::kAccepted, Outcome::kAccepted,
                                         Outcome::kAccepted, Outcome::kScale,    Outcome::kScale,
                                         Outcome::kScale};
  EXPECT_EQ(outcomes, expected);
}

TEST(LandmarkTriangulator, PlacesFromDepthWhenTheStereoAngleIsWider) {
  // 2 cm between the keyframes: the rays are too parallel, but keyframe 1's 8 cm virtual stereo at 1.5-2.5 m
  // sees each point under about 2 degrees.
  const double bf = 0.08 * 525.0;
  Scene scene(7, 0.02, 1.5, 2.5, 50);
  LandmarkTriangulator triangulator(LandmarkTriangulator::Options{});
  EXPECT_EQ(count(triangulator.triangulate(scene.input()).outcomes, Outcome::kNoParallax), 50);
  scene.giveDepth1(bf);
  const auto result = triangulator.triangulate(scene.input(bf));
  EXPECT_EQ(count(result.outcomes, Outcome::kAccepted), 50);
  for (const LandmarkEstimate& e : result.estimates.landmarks)
    EXPECT_LT((e.position_world - scene.truth[e.feature]).norm(), 1e-3);
}

TEST(LandmarkTriangulator, ChecksTheRightImageCoordinate) {
  // Wide keyframe baseline: triangulated from the rays, then the stereo residual must agree too.
  const double bf = 0.08 * 525.0;
  Scene scene(8, 0.30, 2.0, 4.0, 40);
  scene.giveDepth1(bf);
  for (std::size_t k = 0; k < scene.truth.size(); k += 2)
    scene.features1.right_u[k] -= 10.0f;
  LandmarkTriangulator triangulator(LandmarkTriangulator::Options{});
  const auto result = triangulator.triangulate(scene.input(bf));
  for (std::size_t k = 0; k < scene.truth.size(); ++k)
    EXPECT_EQ(result.outcomes[k], k % 2 ? Outcome::kAccepted : Outcome::kReprojection) << k;
  for (const LandmarkEstimate& e : result.estimates.landmarks)
    EXPECT_LT((e.position_world - scene.truth[e.feature]).norm(), 3e-3);
}

TEST(LandmarkTriangulator, RejectsMatchesOutsideTheFeatureSets) {
  Scene scene(9, 0.25, 2.0, 4.0, 5);
  scene.matches.items.push_back(C1FeatureFeature{0, 99, 0});
  LandmarkTriangulator triangulator(LandmarkTriangulator::Options{});
  EXPECT_THROW(triangulator.triangulate(scene.input()), std::invalid_argument);
}

TEST(LandmarkTriangulator, ParametersAreReadAndBadValuesRejectedNamingTheKey) {
  for (const char* yaml : {"{min_parallax_cos: 0}", "{min_parallax_cos: 1.5}", "{chi2_mono: 0}",
                           "{chi2_stereo: -1}", "{scale_consistency: 0.9}"}) {
    Parameters parameters(YAML::Load(yaml), "mapping.triangulator");
    const std::string key = YAML::Load(yaml).begin()->first.as<std::string>();
    try {
      LandmarkTriangulator triangulator(parameters);
      ADD_FAILURE() << yaml << " was accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("mapping.triangulator." + key), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(LandmarkTriangulator(LandmarkTriangulator::Options{.chi2_mono = 0}), ConfigError);
}

TEST(LandmarkTriangulator, IsBuiltFromACompositionByName) {
  using Interface = XComponent<TriangulationInput, LandmarkEstimates>;
  const auto names = builtinComponents().names<Interface>();
  EXPECT_NE(std::find(names.begin(), names.end(), "landmark_triangulator"), names.end());

  auto composition = Composition::parse(R"(
mapping:
  triangulator: {component: landmark_triangulator, params: {min_parallax_cos: 0.9995, scale_consistency: 2}}
)");
  auto component = builtinComponents().create<Interface>(composition.slot("mapping", "triangulator"));
  auto* triangulator = dynamic_cast<LandmarkTriangulator*>(component.get());
  ASSERT_NE(triangulator, nullptr);
  EXPECT_DOUBLE_EQ(triangulator->options().min_parallax_cos, 0.9995);
  EXPECT_DOUBLE_EQ(triangulator->options().scale_consistency, 2.0);

  auto misspelt =
      Composition::parse("mapping:\n  triangulator: {component: landmark_triangulator, params: {chi2: 3}}\n");
  EXPECT_THROW(builtinComponents().create<Interface>(misspelt.slot("mapping", "triangulator")), ConfigError);
}

}  // namespace
}  // namespace modslam
