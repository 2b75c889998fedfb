// Local bundle adjustment of a window the size of ORB-SLAM2's usual one: 10 local keyframes with 5 fixed
// outer keyframes on either side, 2000 points each seen by up to 5 neighbouring keyframes (~10000
// observations, half of them stereo), 1 px noise, local poses 3 cm / 1 deg off and points 3 cm off.
// Repetitions report the median time per call; the argument is max_threads.
#include <random>

#include <benchmark/benchmark.h>

#include "components/mapping/local_bundle_adjuster.hpp"

namespace modslam {
namespace {

constexpr int kKeyframes = 20;
constexpr int kFixedEachEnd = 5;
constexpr int kPoints = 2000;
constexpr int kTrack = 2;  // a point is observed by its anchor keyframe and up to kTrack on either side

LocalBundleAdjustmentInput makeWindow() {
  LocalBundleAdjustmentInput in;
  in.camera = PinholeCamera(640, 480, 525.0, 525.0, 319.5, 239.5);
  in.bf = 0.08 * 525.0;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const auto direction = [&] { return Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)).normalized(); };

  // A camera sliding sideways 15 cm per keyframe and turning slightly, looking along +z.
  std::vector<SE3> truth;
  for (int i = 0; i < kKeyframes; ++i) {
    truth.emplace_back(so3Exp(Eigen::Vector3d(0, 0.01 * i, 0)), Eigen::Vector3d(0.15 * i, 0, 0));
    const bool fixed = i < kFixedEachEnd || i >= kKeyframes - kFixedEachEnd;
    Vector6d xi;
    xi << 0.03 * direction(), 0.0175 * direction();
    in.keyframes.push_back({SampleId(i), fixed ? truth[i] : truth[i] * SE3::exp(xi), fixed});
  }
  std::uniform_int_distribution<int> anchor(kTrack + 1, kKeyframes - kTrack - 2);
  for (int j = 0; j < kPoints; ++j) {
    const int a = anchor(rng);
    const Eigen::Vector2d pixel(20 + unit(rng) * 600, 20 + unit(rng) * 440);
    const Eigen::Vector3d point = truth[a] * in.camera.unproject(pixel, 2.0 + unit(rng) * 4.0);
    in.landmarks.push_back({LandmarkId(j), point + 0.03 * direction()});
    for (int i = a - kTrack; i <= a + kTrack; ++i) {
      const Eigen::Vector3d p = truth[i].inverse() * point;
      const auto projected = in.camera.project(p);
      if (!projected || !in.camera.isInImage(*projected)) continue;
      LocalBundleAdjustmentInput::Observation o;
      o.keyframe = SampleId(i);
      o.landmark = LandmarkId(j);
      o.pixel = *projected + Eigen::Vector2d(gauss(rng), gauss(rng));
      if (in.observations.size() % 2 == 0)
        o.right_u = o.pixel.x() - in.bf / (p.z() * (1 + 0.01 * gauss(rng)));
      in.observations.push_back(o);
    }
  }
  return in;
}

void BM_LocalBundleAdjustment(benchmark::State& state) {
  const LocalBundleAdjustmentInput input = makeWindow();
  LocalBundleAdjuster adjuster(LocalBundleAdjuster::Options{.max_threads = static_cast<int>(state.range(0))});
  std::size_t rejected = 0;
  for (auto _ : state) {
    const MapEstimate estimate = adjuster.optimise(input);
    rejected = estimate.rejected_observations.size();
    benchmark::DoNotOptimize(estimate);
  }
  state.counters["observations"] = static_cast<double>(input.observations.size());
  state.counters["rejected"] = static_cast<double>(rejected);
}
BENCHMARK(BM_LocalBundleAdjustment)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(10)
    ->ReportAggregatesOnly(true);

}  // namespace
}  // namespace modslam

BENCHMARK_MAIN();
