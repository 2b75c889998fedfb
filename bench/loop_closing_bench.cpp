// Loop closing on a 200-keyframe map built by the map store as mapping would: a camera going once round a
// ring of radius 9.5 m, 30 cm per keyframe, looking out at a textured cylinder 3 m away (~200 landmarks per
// keyframe, covisibility computed by the store). The map poses integrate odometry with a bias (1.5 mm and
// 0.035 degrees per keyframe), landmarks are created from them, and a keyframe only re-observes landmarks
// made in the last 10 keyframes, so the last keyframes see the first ones' points again as new landmarks: the
// loop is open. Benchmarks: verifying the true candidate (keyframe 0 for keyframe 199), and the
// essential-graph optimisation of the whole map with the constraint it gives. The constraint's error
// (error_mm, ~6 mm) is the scene's: the landmarks keyframe 199 observes were made by keyframes whose drift
// differs from its own by up to 0.3 degrees.
#include <cmath>
#include <memory>
#include <random>
#include <unordered_map>

#include <benchmark/benchmark.h>

#include "components/features/orb_descriptor.hpp"
#include "components/loop_closing/essential_graph_optimizer.hpp"
#include "components/loop_closing/rigid_loop_verifier.hpp"
#include "components/storage/keyframe_map_store.hpp"

namespace modslam {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kKeyframes = 200;
constexpr double kStep = 0.3;
constexpr double kWallDistance = 3.0;
constexpr int kWallPoints = 4000;
constexpr int kReobservedWindow = 10;  // keyframes back whose landmarks tracking would still find
const PinholeCamera kCamera(640, 480, 500.0, 500.0, 320.0, 240.0);
constexpr double kBf = 0.08 * 500.0;

// Camera at `angle` on the ring, z (forward) pointing radially out, y down along -z of the world.
SE3 ringPose(double angle, double radius) {
  const Eigen::Vector3d out(std::cos(angle), std::sin(angle), 0), down(0, 0, -1);
  Eigen::Matrix3d rotation;
  rotation << down.cross(out), down, out;
  return SE3(rotation, radius * out);
}

struct LoopScene {
  LoopScene() {
    const double radius = kStep * kKeyframes / (2 * kPi);
    std::mt19937 rng(5);
    std::normal_distribution<double> noise(0.0, 1.0);
    std::uniform_real_distribution<double> angle(0, 2 * kPi), height(-1.5, 1.5);
    std::uniform_int_distribution<int> byte(0, 255);
    std::vector<Eigen::Vector3d> wall;
    cv::Mat descriptors(kWallPoints, kOrbDescriptorBytes, CV_8UC1);
    for (int j = 0; j < kWallPoints; ++j) {
      const double a = angle(rng);
      wall.emplace_back((radius + kWallDistance) * std::cos(a), (radius + kWallDistance) * std::sin(a),
                        height(rng));
      for (int b = 0; b < kOrbDescriptorBytes; ++b)
        descriptors.at<std::uint8_t>(j, b) = static_cast<std::uint8_t>(byte(rng));
    }

    Vector6d bias;
    bias << 0.001, -0.0005, 0.001, 0.0002, -0.0003, 0.0005;
    SE3 previous_truth, drifted;
    struct Made {
      LandmarkId id;
      int keyframe;
    };
    std::unordered_map<int, Made> landmark_of_point;
    std::uint64_t next_landmark = 0;
    for (int k = 0; k < kKeyframes; ++k) {
      const SE3 truth = ringPose(2 * kPi * k / kKeyframes, radius);
      drifted = k == 0 ? truth : drifted * previous_truth.inverse() * truth * SE3::exp(bias);
      previous_truth = truth;
      if (k == kKeyframes - 1) truth_current_candidate = truth.inverse() * ringPose(0, radius);

      auto features = std::make_shared<FeatureSet>();
      features->descriptor_kind = kOrbDescriptorKind;
      features->pyramid = ScalePyramid::make(8, 1.2f);
      KeyframeInsertion in;
      std::vector<int> rows;
      for (int j = 0; j < kWallPoints; ++j) {
        const Eigen::Vector3d p = truth.inverse() * wall[j];
        const auto projected = kCamera.project(p);
        if (!projected || !kCamera.isInImage(*projected, 5)) continue;
        Keypoint kp;
        kp.octave = j % 4;  // the same in every keyframe: the camera keeps its distance to the wall
        const Eigen::Vector2d pixel =
            *projected + 0.5 * features->pyramid.scale[kp.octave] * Eigen::Vector2d(noise(rng), noise(rng));
        kp.undistorted = kp.raw = pixel.cast<float>();
        const auto f = static_cast<FeatureIndex>(features->keypoints.size());
        features->keypoints.push_back(kp);
        features->depth.push_back(static_cast<float>(p.z()));
        features->right_u.push_back(static_cast<float>(pixel.x() - kBf / p.z()));
        rows.push_back(j);
        const auto known = landmark_of_point.find(j);
        if (known != landmark_of_point.end() && k - known->second.keyframe < kReobservedWindow) {
          in.observed.push_back({f, known->second.id, 0.0f});
          continue;
        }
        NewLandmark created;
        created.landmark.id = LandmarkId(next_landmark++);
        created.landmark.position_world = drifted * kCamera.unproject(pixel, p.z());
        created.landmark.descriptor = descriptors.row(j).clone();
        created.feature = f;
        in.created.push_back(created);
        landmark_of_point[j] = {created.landmark.id, k};
      }
      features->descriptors = cv::Mat(static_cast<int>(rows.size()), kOrbDescriptorBytes, CV_8UC1);
      for (std::size_t r = 0; r < rows.size(); ++r)
        descriptors.row(rows[r]).copyTo(features->descriptors.row(static_cast<int>(r)));
      in.sample.id = SampleId(k);
      in.sample.T_world_camera = drifted;
      in.sample.features = features;
      MapChange change;
      change.insertions.push_back(std::move(in));
      store.apply(change);
    }
    map = store.snapshot();
  }

  LoopVerificationInput verification() const {
    return LoopVerificationInput{&map->value, SampleId(kKeyframes - 1), {SampleId(0)}, kCamera, kBf};
  }

  KeyframeMapStore store{KeyframeMapStore::Options{}};
  std::shared_ptr<const Versioned<KeyframeMap>> map;
  SE3 truth_current_candidate;
};

const LoopScene& scene() {
  static const LoopScene built;
  return built;
}

void BM_VerifyTrueCandidate(benchmark::State& state) {
  const LoopScene& s = scene();
  RigidLoopVerifier verifier(RigidLoopVerifier::Options{});
  CorrespondenceSet<C6SampleSample> result;
  for (auto _ : state) {
    result = verifier.match(s.verification());
    benchmark::DoNotOptimize(result);
  }
  if (result.empty()) {
    state.SkipWithError(("no loop found: " + verifier.lastRejection()).c_str());
    return;
  }
  const SE3 error = s.truth_current_candidate.inverse() * *result.items[0].T_from_to;
  state.counters["matches"] = result.items[0].weight;
  state.counters["error_mm"] = 1000 * error.translation().norm();
}
BENCHMARK(BM_VerifyTrueCandidate)->Unit(benchmark::kMillisecond)->Repetitions(5)->ReportAggregatesOnly(true);

void BM_EssentialGraph200Keyframes(benchmark::State& state) {
  const LoopScene& s = scene();
  RigidLoopVerifier verifier(RigidLoopVerifier::Options{});
  const CorrespondenceSet<C6SampleSample> loop = verifier.match(s.verification());
  if (loop.empty()) {
    state.SkipWithError(("no loop found: " + verifier.lastRejection()).c_str());
    return;
  }
  const EssentialGraphInput input{&s.map->value, loop.items, {}, SampleId(0)};
  EssentialGraphOptimizer optimizer(EssentialGraphOptimizer::Options{});
  MapEstimate result;
  for (auto _ : state) {
    result = optimizer.optimise(input);
    benchmark::DoNotOptimize(result);
  }
  const KeyframeMap& map = s.map->value;
  const SE3 corrected =
      result.sample_poses.at(SampleId(kKeyframes - 1)).inverse() * result.sample_poses.at(SampleId(0));
  const SE3 before = map.keyframe(SampleId(kKeyframes - 1))->sample.T_world_camera.inverse() *
                     map.keyframe(SampleId(0))->sample.T_world_camera;
  state.counters["loop_error_before_m"] = (s.truth_current_candidate.inverse() * before).translation().norm();
  state.counters["loop_error_after_m"] =
      (s.truth_current_candidate.inverse() * corrected).translation().norm();
  state.counters["landmarks"] = static_cast<double>(result.landmark_positions.size());
}
BENCHMARK(BM_EssentialGraph200Keyframes)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

}  // namespace
}  // namespace modslam

BENCHMARK_MAIN();
