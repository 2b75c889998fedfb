#include "components/mapping/local_bundle_adjuster.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <set>
#include <stdexcept>
#include <thread>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "core/composition/component_registry.hpp"
#include "core/composition/composition.hpp"

namespace modslam {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kFocal = 525.0;

struct WindowSpec {
  int keyframes = 10;
  int fixed_each_end = 1;  // the outer keyframes on either end of the arc are fixed
  int points = 300;
  double noise_px = 2.0;
  double outlier_ratio = 0.0;
  double pose_perturbation_m = 0.03, pose_perturbation_rad = kPi / 180.0;
  double point_perturbation_m = 0.03;
  unsigned seed = 3;
};

// Keyframes on a 120-degree arc of radius 2 m around the centre of a 4 m room, looking at it, observing
// random points filling the middle 1.6 m of the room. With 2 px noise the least-squares optimum itself lies
// several millimetres from the truth (a point has about ten observations, each 7-8 mm wide at 2 m), so the
// bounds below are what noise allows, not what the optimiser reaches without noise (0.05 mm). The input holds
// the exact poses of the fixed keyframes, perturbed poses for the others, perturbed points, and noisy
// observations (every other one with right_u from a noisy depth, as RGB-D association makes it).
struct Window {
  LocalBundleAdjustmentInput input;
  std::vector<SE3> true_poses;  // per input keyframe
  std::vector<Eigen::Vector3d> true_points;
  std::set<std::pair<std::uint64_t, std::uint64_t>> outliers;  // (landmark, keyframe) of moved observations
};

Eigen::Vector3d randomDirection(std::mt19937& rng) {
  std::normal_distribution<double> gauss(0.0, 1.0);
  return Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)).normalized();
}

SE3 lookAt(const Eigen::Vector3d& centre, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - centre).normalized();
  const Eigen::Vector3d x = Eigen::Vector3d::UnitY().cross(z).normalized();  // world y points down
  Eigen::Matrix3d r;
  r << x, z.cross(x), z;
  return SE3(r, centre);
}

Window makeWindow(const WindowSpec& spec) {
  Window w;
  auto& in = w.input;
  in.camera = PinholeCamera(640, 480, kFocal, kFocal, 319.5, 239.5);
  in.bf = 0.08 * kFocal;
  std::mt19937 rng(spec.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);

  for (int i = 0; i < spec.keyframes; ++i) {
    const double angle = (-60.0 + 120.0 * i / std::max(1, spec.keyframes - 1)) * kPi / 180.0;
    const SE3 truth =
        lookAt(Eigen::Vector3d(2.0 * std::sin(angle), -0.3, -2.0 * std::cos(angle)), Eigen::Vector3d::Zero());
    const bool fixed = i < spec.fixed_each_end || i >= spec.keyframes - spec.fixed_each_end;
    Vector6d xi;
    xi << spec.pose_perturbation_m * randomDirection(rng), spec.pose_perturbation_rad * randomDirection(rng);
    w.true_poses.push_back(truth);
    in.keyframes.push_back({SampleId(100 + i), fixed ? truth : truth * SE3::exp(xi), fixed});
  }
  // Every point is seen by at least three keyframes, as a point of a local map is.
  while (w.true_points.size() < static_cast<std::size_t>(spec.points)) {
    const Eigen::Vector3d truth(1.6 * unit(rng) - 0.8, 1.6 * unit(rng) - 0.8, 1.6 * unit(rng) - 0.8);
    const auto seen_by = std::count_if(w.true_poses.begin(), w.true_poses.end(), [&](const SE3& pose) {
      const auto pixel = in.camera.project(pose.inverse() * truth);
      return pixel && in.camera.isInImage(*pixel, 10.0);
    });
    if (seen_by < 3) continue;
    in.landmarks.push_back(
        {LandmarkId(w.true_points.size()), truth + spec.point_perturbation_m * randomDirection(rng)});
    w.true_points.push_back(truth);
  }
  for (int i = 0; i < spec.keyframes; ++i) {
    const SE3 T_camera_world = w.true_poses[i].inverse();
    for (int j = 0; j < spec.points; ++j) {
      const Eigen::Vector3d p = T_camera_world * w.true_points[j];
      const auto pixel = in.camera.project(p);
      if (!pixel || !in.camera.isInImage(*pixel, 10.0)) continue;
      LocalBundleAdjustmentInput::Observation o;
      o.keyframe = in.keyframes[i].id;
      o.landmark = in.landmarks[j].id;
      o.feature = static_cast<FeatureIndex>(j);
      o.pixel = *pixel + spec.noise_px * Eigen::Vector2d(gauss(rng), gauss(rng));
      o.inv_sigma2 = 1.0 / (spec.noise_px * spec.noise_px);
      if (in.observations.size() % 2 == 0) {
        const double depth = p.z() * (1.0 + 0.01 * gauss(rng));
        o.right_u = o.pixel.x() - in.bf / depth;
      }
      if (unit(rng) < spec.outlier_ratio) {
        const double direction = 2 * kPi * unit(rng);
        const Eigen::Vector2d shift = 30.0 * Eigen::Vector2d(std::cos(direction), std::sin(direction));
        o.pixel += shift;
        if (o.right_u >= 0) o.right_u += shift.x();
        w.outliers.insert({o.landmark.value, o.keyframe.value});
      }
      in.observations.push_back(o);
    }
  }
  return w;
}

struct Errors {
  double point_rms = 0, point_max = 0;
  double translation_max = 0, rotation_max_deg = 0;
};

Errors errorsOf(const Window& w, const MapEstimate& estimate) {
  Errors e;
  double sum = 0;
  for (std::size_t j = 0; j < w.true_points.size(); ++j) {
    const double error = (estimate.landmark_positions.at(w.input.landmarks[j].id) - w.true_points[j]).norm();
    sum += error * error;
    e.point_max = std::max(e.point_max, error);
  }
  e.point_rms = std::sqrt(sum / static_cast<double>(w.true_points.size()));
  for (std::size_t i = 0; i < w.true_poses.size(); ++i) {
    const auto it = estimate.sample_poses.find(w.input.keyframes[i].id);
    if (it == estimate.sample_poses.end()) continue;
    e.translation_max =
        std::max(e.translation_max, (it->second.translation() - w.true_poses[i].translation()).norm());
    e.rotation_max_deg =
        std::max(e.rotation_max_deg, (w.true_poses[i].inverse() * it->second).rotationAngle() * 180.0 / kPi);
  }
  return e;
}

MapEstimate startOf(const Window& w) {
  MapEstimate start;
  for (const auto& k : w.input.keyframes)
    if (!k.fixed) start.sample_poses[k.id] = k.T_world_camera;
  for (const auto& l : w.input.landmarks)
    start.landmark_positions[l.id] = l.position_world;
  return start;
}

void print(const char* what, const Errors& e) {
  std::printf("%s: points RMS %.2f mm, max %.2f mm; poses max %.2f mm, %.3f deg\n", what, 1e3 * e.point_rms,
              1e3 * e.point_max, 1e3 * e.translation_max, e.rotation_max_deg);
}

TEST(LocalBundleAdjuster, ConvergesToTheTruthOnANoisyWindow) {
  const Window w = makeWindow({});
  ASSERT_GT(w.input.observations.size(), 2000u);
  const Errors start = errorsOf(w, startOf(w));
  print("start", start);
  ASSERT_GT(start.point_rms, 0.025);

  LocalBundleAdjuster adjuster(LocalBundleAdjuster::Options{});
  const MapEstimate estimate = adjuster.optimise(w.input);
  const Errors end = errorsOf(w, estimate);
  print("after local BA", end);
  EXPECT_FALSE(estimate.interrupted);
  EXPECT_GT(estimate.final_cost, 0.0);
  EXPECT_LT(end.point_rms, 0.01);
  // The worst point is one seen by three neighbouring keyframes only, whose depth is poorly triangulated.
  EXPECT_LT(end.point_max, 0.075);
  EXPECT_LT(end.translation_max, 0.01);
  EXPECT_LT(end.rotation_max_deg, 0.25);
  // Gaussian noise alone: the 95% thresholds reject about 5% of the observations, no more.
  EXPECT_LT(estimate.rejected_observations.size(), w.input.observations.size() / 10);
}

TEST(LocalBundleAdjuster, RejectsGrossOutliersWithoutLosingAccuracy) {
  const Window w = makeWindow({.outlier_ratio = 0.05, .seed = 5});
  ASSERT_GT(w.outliers.size(), 50u);
  LocalBundleAdjuster adjuster(LocalBundleAdjuster::Options{});
  const MapEstimate estimate = adjuster.optimise(w.input);
  const Errors end = errorsOf(w, estimate);
  print("with 5% outliers", end);

  std::size_t outliers_rejected = 0, inliers_rejected = 0;
  for (const auto& r : estimate.rejected_observations) {
    const bool outlier = w.outliers.count({r.landmark.value, r.sample.value}) > 0;
    ++(outlier ? outliers_rejected : inliers_rejected);
    EXPECT_EQ(r.feature, static_cast<FeatureIndex>(r.landmark.value));  // the feature index is carried
  }
  EXPECT_EQ(outliers_rejected, w.outliers.size());
  EXPECT_LT(inliers_rejected, (w.input.observations.size() - w.outliers.size()) / 10);
  EXPECT_LT(end.point_rms, 0.01);
  EXPECT_LT(end.translation_max, 0.01);
  EXPECT_LT(end.rotation_max_deg, 0.25);
}

TEST(LocalBundleAdjuster, ReturnsOnlyTheKeyframesItMayMove) {
  const Window w = makeWindow({.fixed_each_end = 2});
  LocalBundleAdjuster adjuster(LocalBundleAdjuster::Options{});
  const MapEstimate estimate = adjuster.optimise(w.input);
  ASSERT_EQ(estimate.sample_poses.size(), 6u);
  for (const auto& k : w.input.keyframes)
    EXPECT_EQ(estimate.sample_poses.count(k.id), k.fixed ? 0u : 1u);
  EXPECT_EQ(estimate.landmark_positions.size(), w.input.landmarks.size());
  EXPECT_LT(errorsOf(w, estimate).point_rms, 0.01);
}

TEST(LocalBundleAdjuster, AbortBeforeTheStartReturnsTheInputAtOnce) {
  Window w = makeWindow({});
  const std::atomic<bool> abort{true};
  w.input.abort = &abort;
  LocalBundleAdjuster adjuster(LocalBundleAdjuster::Options{});
  const auto started = std::chrono::steady_clock::now();
  const MapEstimate estimate = adjuster.optimise(w.input);
  EXPECT_LT(std::chrono::steady_clock::now() - started, std::chrono::milliseconds(50));
  EXPECT_TRUE(estimate.interrupted);
  EXPECT_FALSE(estimate.converged);
  EXPECT_TRUE(estimate.rejected_observations.empty());
  const MapEstimate start = startOf(w);
  ASSERT_EQ(estimate.sample_poses.size(), start.sample_poses.size());
  for (const auto& [id, pose] : start.sample_poses)
    EXPECT_TRUE(estimate.sample_poses.at(id).matrix().isApprox(pose.matrix()));
  for (const auto& [id, position] : start.landmark_positions)
    EXPECT_EQ(estimate.landmark_positions.at(id), position);
}

TEST(LocalBundleAdjuster, AbortDuringTheSolveStopsAtABetterIterate) {
  // A window large enough that a 50-iteration first pass takes far longer than the 5 ms after which another
  // thread raises the flag, as the mapping thread does when a keyframe arrives.
  Window w = makeWindow({.keyframes = 20, .fixed_each_end = 2, .points = 3000});
  std::atomic<bool> abort{false};
  w.input.abort = &abort;
  LocalBundleAdjuster adjuster(LocalBundleAdjuster::Options{.first_iterations = 50});
  std::thread raiser([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    abort = true;
  });
  const MapEstimate estimate = adjuster.optimise(w.input);
  raiser.join();
  // How fast the flag is seen is a latency figure for bench/, not asserted here.
  ASSERT_TRUE(estimate.interrupted) << "the solve ended before the flag was raised";
  EXPECT_FALSE(estimate.converged);
  EXPECT_LE(errorsOf(w, estimate).point_rms, errorsOf(w, startOf(w)).point_rms);
}

TEST(LocalBundleAdjuster, RejectsObservationsOutsideTheWindow) {
  Window w = makeWindow({.points = 20});
  w.input.observations.front().landmark = LandmarkId(999);
  LocalBundleAdjuster adjuster(LocalBundleAdjuster::Options{});
  EXPECT_THROW(adjuster.optimise(w.input), std::invalid_argument);
}

// Invalid values must be left out and counted, never reach Ceres (one non-finite value fails the whole
// solve, which left the window as it was), and what remains must be adjusted as usual.

const double kNaN = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

// errorsOf() over the landmarks and keyframes the estimate has; every one but `left_out` must be there.
Errors errorsOfTheRest(const Window& w, const MapEstimate& estimate, std::set<std::uint64_t> left_out) {
  Window rest = w;
  rest.input.landmarks.clear();
  rest.true_points.clear();
  for (std::size_t j = 0; j < w.input.landmarks.size(); ++j) {
    const LandmarkId id = w.input.landmarks[j].id;
    EXPECT_EQ(estimate.landmark_positions.count(id), left_out.count(id.value) ? 0u : 1u) << id.value;
    if (left_out.count(id.value)) continue;
    rest.input.landmarks.push_back(w.input.landmarks[j]);
    rest.true_points.push_back(w.true_points[j]);
  }
  return errorsOf(rest, estimate);
}

TEST(LocalBundleAdjuster, LeavesOutALandmarkWithANonFinitePosition) {
  Window w = makeWindow({});
  w.input.landmarks[5].position_world.y() = kNaN;
  w.input.landmarks[7].position_world.z() = kInf;
  LocalBundleAdjuster adjuster(LocalBundleAdjuster::Options{});
  const MapEstimate estimate = adjuster.optimise(w.input);
  EXPECT_EQ(estimate.skipped_inputs, 2u);
  EXPECT_NE(estimate.skipped_detail.find("landmark 5: position not finite"), std::string::npos)
      << estimate.skipped_detail;
  const Errors end = errorsOfTheRest(w, estimate, {5, 7});
  EXPECT_LT(end.point_rms, 0.01);
  EXPECT_LT(end.translation_max, 0.01);
  for (const auto& r : estimate.rejected_observations)
    EXPECT_TRUE(r.landmark.value != 5 && r.landmark.value != 7);
}

TEST(LocalBundleAdjuster, LeavesOutObservationsWithNonFiniteMeasurements) {
  Window w = makeWindow({});
  auto& observations = w.input.observations;
  ASSERT_GE(observations[0].right_u, 0);  // every other observation has depth
  observations[0].right_u = kInf;
  observations[1].pixel.x() = kNaN;
  observations[3].inv_sigma2 = -1;
  observations[4].disparity_inv_sigma2 = kNaN;
  LocalBundleAdjuster adjuster(LocalBundleAdjuster::Options{});
  const MapEstimate estimate = adjuster.optimise(w.input);
  EXPECT_EQ(estimate.skipped_inputs, 4u);
  EXPECT_NE(estimate.skipped_detail.find("observation of landmark " +
                                         std::to_string(observations[1].landmark.value) + " by keyframe " +
                                         std::to_string(observations[1].keyframe.value)),
            std::string::npos)
      << estimate.skipped_detail;
  const Errors end = errorsOf(w, estimate);
  EXPECT_LT(end.point_rms, 0.01);
  EXPECT_LT(end.translation_max, 0.01);
  // Left out, never judged: not rejected either.
  for (const auto& r : estimate.rejected_observations)
    for (const int i : {0, 1, 3, 4})
      EXPECT_FALSE(r.landmark == observations[i].landmark && r.sample == observations[i].keyframe) << i;
}

TEST(LocalBundleAdjuster, LeavesOutAKeyframeWithANonFinitePose) {
  Window w = makeWindow({});
  const SampleId broken = w.input.keyframes[4].id;
  ASSERT_FALSE(w.input.keyframes[4].fixed);
  w.input.keyframes[4].T_world_camera = SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, kNaN, 0));
  LocalBundleAdjuster adjuster(LocalBundleAdjuster::Options{});
  const MapEstimate estimate = adjuster.optimise(w.input);
  EXPECT_EQ(estimate.skipped_inputs, 1u);
  EXPECT_EQ(estimate.sample_poses.count(broken), 0u);
  EXPECT_EQ(estimate.sample_poses.size(), 7u);
  const Errors end = errorsOf(w, estimate);
  EXPECT_LT(end.point_rms, 0.01);
  EXPECT_LT(end.translation_max, 0.01);
  for (const auto& r : estimate.rejected_observations)
    EXPECT_NE(r.sample, broken);
}

TEST(LocalBundleAdjuster, RefusesAKeyframeGivenTwiceOrANonFiniteCamera) {
  Window w = makeWindow({.points = 20});
  LocalBundleAdjuster adjuster(LocalBundleAdjuster::Options{});
  LocalBundleAdjustmentInput twice = w.input;
  twice.keyframes.push_back(twice.keyframes[3]);
  EXPECT_THROW(adjuster.optimise(twice), std::invalid_argument);
  LocalBundleAdjustmentInput no_baseline = w.input;
  no_baseline.bf = kNaN;
  EXPECT_THROW(adjuster.optimise(no_baseline), std::invalid_argument);
  // The adjuster is still usable after refusing.
  EXPECT_LT(errorsOf(w, adjuster.optimise(w.input)).point_rms, errorsOf(w, startOf(w)).point_rms);
}

TEST(LocalBundleAdjuster, ParametersRejectBadValuesNamingTheKey) {
  for (const char* yaml : {"{first_iterations: 0}", "{second_iterations: -1}", "{chi2_mono: 0}",
                           "{chi2_stereo: -3.0}", "{max_threads: 0}"}) {
    Parameters parameters(YAML::Load(yaml), "mapping.local_bundle_adjustment");
    const std::string key = YAML::Load(yaml).begin()->first.as<std::string>();
    try {
      LocalBundleAdjuster adjuster(parameters);
      ADD_FAILURE() << yaml << " was accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("mapping.local_bundle_adjustment." + key), std::string::npos)
          << e.what();
    }
  }
  EXPECT_THROW(LocalBundleAdjuster(LocalBundleAdjuster::Options{.max_threads = 0}), ConfigError);
}

TEST(LocalBundleAdjuster, IsBuiltFromACompositionByName) {
  const auto names = builtinComponents().names<OEComponent<LocalBundleAdjustmentInput>>();
  EXPECT_NE(std::find(names.begin(), names.end(), "ceres_local_bundle_adjuster"), names.end());

  ComponentRegistry registry;
  LocalBundleAdjuster::registerWith(registry);
  auto composition = Composition::parse(R"(
mapping:
  local_bundle_adjustment: {component: ceres_local_bundle_adjuster, params: {first_iterations: 3, max_threads: 2}}
)");
  auto component = registry.create<OEComponent<LocalBundleAdjustmentInput>>(
      composition.slot("mapping", "local_bundle_adjustment"));
  auto* adjuster = dynamic_cast<LocalBundleAdjuster*>(component.get());
  ASSERT_NE(adjuster, nullptr);
  EXPECT_EQ(adjuster->options().first_iterations, 3);
  EXPECT_EQ(adjuster->options().max_threads, 2);

  auto misspelt = Composition::parse(
      "mapping:\n  local_bundle_adjustment: {component: ceres_local_bundle_adjuster, params: {max_thread: "
      "2}}\n");
  EXPECT_THROW(registry.create<OEComponent<LocalBundleAdjustmentInput>>(
                   misspelt.slot("mapping", "local_bundle_adjustment")),
               ConfigError);
}

}  // namespace
}  // namespace modslam
