// Pose-only optimisation as the tracker calls it: 500 C2 matches, 20% outliers, 1 px noise (at octave 0),
// half of them stereo, an initial pose 5 cm / 3 deg off. Repetitions report the median time per call.
#include <random>

#include <benchmark/benchmark.h>

#include "components/features/orb_descriptor.hpp"
#include "components/tracking/pose_optimizer.hpp"

namespace modslam {
namespace {

struct Scene {
  PinholeCamera camera{640, 480, 525.0, 525.0, 319.5, 239.5};
  double bf = 0.08 * 525.0;
  SE3 T_world_camera;
  SE3 initial;
  FeatureSet features;
  CorrespondenceSet<C2FeatureLandmark> matches;
  std::vector<Eigen::Vector3d> landmarks;
};

Scene makeScene(int points, double outlier_ratio) {
  Scene scene;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_int_distribution<int> octave(0, 7);
  scene.T_world_camera = SE3(so3Exp(Eigen::Vector3d(0.1, -0.3, 0.05)), Eigen::Vector3d(1.0, -0.5, 2.0));
  Vector6d xi;
  xi << 0.03, -0.03, 0.02, 0.02, 0.04, -0.01;  // ~5 cm, ~3 deg
  scene.initial = scene.T_world_camera * SE3::exp(xi);
  scene.features.descriptor_kind = kOrbDescriptorKind;
  scene.features.pyramid = ScalePyramid::make(8, 1.2f);
  for (int i = 0; i < points; ++i) {
    const Eigen::Vector2d pixel(10 + unit(rng) * 620, 10 + unit(rng) * 460);
    const double depth = 1.0 + unit(rng) * 7.0;
    Keypoint kp;
    kp.octave = octave(rng);
    const double sigma = scene.features.pyramid.scale[kp.octave];
    Eigen::Vector2d observed = pixel + sigma * Eigen::Vector2d(gauss(rng), gauss(rng));
    double right_u = pixel.x() - scene.bf / depth + sigma * gauss(rng);
    if (unit(rng) < outlier_ratio) {
      observed = Eigen::Vector2d(unit(rng) * 640, unit(rng) * 480);
      right_u = observed.x() - unit(rng) * 40;
    }
    kp.raw = kp.undistorted = observed.cast<float>();
    scene.features.keypoints.push_back(kp);
    scene.features.right_u.push_back(i % 2 == 0 ? static_cast<float>(right_u) : -1.0f);
    scene.matches.items.push_back({static_cast<FeatureIndex>(i), LandmarkId(i), 0});
    scene.landmarks.push_back(scene.T_world_camera * scene.camera.unproject(pixel, depth));
  }
  return scene;
}

void BM_PoseOptimizer500(benchmark::State& state) {
  const Scene scene = makeScene(500, 0.2);
  const PoseOptimizationInput input{&scene.features, &scene.matches, scene.landmarks,
                                    scene.camera,    scene.bf,       scene.initial};
  PoseOptimizer optimizer(PoseOptimizer::Options{});
  std::size_t inliers = 0;
  for (auto _ : state) {
    const auto estimate = optimizer.estimate(input);
    if (!estimate.valid) state.SkipWithError(estimate.failure_reason.c_str());
    inliers = estimate.inliers;
    benchmark::DoNotOptimize(estimate);
  }
  state.counters["inliers"] = static_cast<double>(inliers);
}
BENCHMARK(BM_PoseOptimizer500)->Unit(benchmark::kMillisecond)->Repetitions(10)->ReportAggregatesOnly(true);

}  // namespace
}  // namespace modslam

BENCHMARK_MAIN();
