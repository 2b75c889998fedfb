// The C2 projection matcher as local-map tracking calls it, on the synthetic room (rendered once at
// start-up): the frame is view 300 of the 600-frame loop, 1000 ORB features with depth and its grid; the
// local map is the landmarks of ten keyframes around it (views 300 +- 6, 12, 18, 24, 30: ORB features
// back-projected with the rendered depth, with descriptor, distance range and viewing direction as the
// map store sets them) that pass the tracker's frustum test from the frame's predicted pose, which is the
// true pose moved by 1 cm and 0.3 degrees. The argument is the number of candidates (a fixed shuffle of
// that pool); features taken by the motion-model stage are left out (none taken), the radius is the
// tracker's local-map radius (4 px at level 0). Time per match() call; counters give the matches made.
// Repetitions report the median.
#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/imgproc.hpp>

#include "components/features/feature_grid.hpp"
#include "components/features/orb_extractor.hpp"
#include "components/features/rgbd_depth_association.hpp"
#include "components/tracking/projection_matcher.hpp"
#include "services/synthetic/ray_cast_renderer.hpp"
#include "services/synthetic/synthetic_sensor.hpp"
#include "services/synthetic/synthetic_trajectory.hpp"
#include "services/synthetic/textured_room_scene.hpp"

namespace modslam {
namespace {

constexpr std::size_t kFrameView = 300;
constexpr int kKeyframeOffsets[] = {-30, -24, -18, -12, -6, 6, 12, 18, 24, 30};

struct LocalMapScene {
  RgbdCamera camera = synthetic::syntheticRgbdCamera();
  SE3 predicted;
  FeatureSet features;
  std::unique_ptr<FeatureGrid> grid;
  std::vector<FeatureSet> keyframes;      // own the descriptors the candidates point into
  std::vector<ProjectionCandidate> pool;  // every local-map landmark in the frustum, shuffled
  std::size_t local_map_landmarks = 0;    // before the frustum test
};

// ORB features of one rendered view with their depth.
FeatureSet view(const synthetic::TexturedRoomScene& room, const RgbdCamera& camera, const SE3& T_world_camera,
                OrbExtractor& extractor, RgbdDepthAssociation& association) {
  const auto rendered = synthetic::renderRgbd(room, camera.camera, T_world_camera);
  cv::Mat grey;
  cv::cvtColor(rendered.colour, grey, cv::COLOR_BGR2GRAY);
  const FeatureSet features = extractor.extract({grey, &camera.camera});
  return association.extract({&features, rendered.depth, &camera});
}

// The tracker's frustum test (services/tracking/tracker.cpp).
bool inFrustum(const ProjectionCandidate& c, const SE3& T_world_camera, const PinholeCamera& camera) {
  const auto pixel = camera.project(T_world_camera.inverse() * c.position_world);
  if (!pixel || !camera.isInImage(*pixel)) return false;
  const Eigen::Vector3d ray = c.position_world - T_world_camera.translation();
  const double distance = ray.norm();
  if (distance > 1.2 * c.max_distance || distance < 0.8 * c.min_distance) return false;
  return ray.dot(c.viewing_direction) >= 0.5 * distance;
}

const LocalMapScene& scene() {
  static const LocalMapScene built = [] {
    LocalMapScene s;
    const synthetic::TexturedRoomScene room(1);
    const Trajectory path = synthetic::makeSyntheticTrajectory(synthetic::TrajectoryKind::kLoop, 600, 30.0);
    OrbExtractor extractor{OrbExtractorOptions{}};
    RgbdDepthAssociation association{RgbdDepthAssociation::Options{}};
    const SE3& truth = path[kFrameView].T_world_camera;
    const Eigen::Vector3d axis = Eigen::Vector3d(0.3, -1.0, 0.4).normalized();
    const Eigen::Vector3d direction = Eigen::Vector3d(-1.0, 0.6, -0.5).normalized();
    s.predicted = truth * SE3(so3Exp(axis * 0.3 * std::numbers::pi / 180.0), direction * 0.01);
    s.features = view(room, s.camera, truth, extractor, association);
    s.grid = std::make_unique<FeatureGrid>(s.features, s.camera.camera.width(), s.camera.camera.height());
    s.keyframes.reserve(std::size(kKeyframeOffsets));
    std::vector<SE3> keyframe_poses;
    for (const int offset : kKeyframeOffsets) {
      keyframe_poses.push_back(path[std::size_t(int(kFrameView) + offset)].T_world_camera);
      s.keyframes.push_back(view(room, s.camera, keyframe_poses.back(), extractor, association));
    }
    std::uint64_t next_id = 1;
    for (std::size_t k = 0; k < s.keyframes.size(); ++k) {
      const FeatureSet& kf = s.keyframes[k];
      const SE3& T_world_kf = keyframe_poses[k];
      for (FeatureIndex i = 0; i < kf.size(); ++i) {
        if (!kf.hasDepth(i)) continue;
        ProjectionCandidate c;
        c.landmark = LandmarkId(next_id++);
        c.position_world =
            T_world_kf * s.camera.camera.unproject(kf.keypoints[i].undistorted.cast<double>(), kf.depth[i]);
        c.descriptor = kf.descriptors.ptr<std::uint8_t>(int(i));
        const Eigen::Vector3d ray = c.position_world - T_world_kf.translation();
        c.max_distance = ray.norm() * kf.pyramid.scale[kf.keypoints[i].octave];
        c.min_distance = c.max_distance / kf.pyramid.scale[kf.pyramid.levels - 1];
        c.viewing_direction = ray.normalized();
        ++s.local_map_landmarks;
        if (inFrustum(c, s.predicted, s.camera.camera)) s.pool.push_back(c);
      }
    }
    std::mt19937 rng(11);
    std::shuffle(s.pool.begin(), s.pool.end(), rng);
    return s;
  }();
  return built;
}

void BM_ProjectionMatchLocalMap(benchmark::State& state) {
  const LocalMapScene& s = scene();
  const std::size_t count = std::min<std::size_t>(std::size_t(state.range(0)), s.pool.size());
  const std::vector<ProjectionCandidate> candidates(s.pool.begin(), s.pool.begin() + long(count));
  const std::vector<bool> taken(s.features.size(), false);
  ProjectionMatcher matcher{ProjectionMatcher::Options{}};
  const ProjectionMatchInput input{&s.features, s.grid.get(), &s.camera.camera, s.camera.bf(),
                                   s.predicted, &candidates,  &taken,           4.0f};
  std::size_t matches = 0;
  for (auto _ : state) {
    const auto found = matcher.match(input);
    matches = found.size();
    benchmark::DoNotOptimize(found);
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(count));  // candidates per second
  state.counters["candidates"] = double(count);
  state.counters["matches"] = double(matches);
  state.counters["features"] = double(s.features.size());
  state.counters["local_map"] = double(s.local_map_landmarks);
  state.counters["in_frustum"] = double(s.pool.size());
}
BENCHMARK(BM_ProjectionMatchLocalMap)
    ->Arg(1000)
    ->Arg(2000)
    ->Arg(3000)
    ->Unit(benchmark::kMicrosecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

}  // namespace
}  // namespace modslam

BENCHMARK_MAIN();
