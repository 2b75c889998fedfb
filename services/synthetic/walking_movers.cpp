#include "services/synthetic/walking_movers.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <stdexcept>
#include <string>

#include <Eigen/Geometry>

#include "services/synthetic/seed.hpp"

namespace modslam::synthetic {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Walking speeds of people indoors; a mover stops at each end of its line and turns round on the spot.
constexpr double kMinSpeed = 0.8, kMaxSpeed = 1.6;  // m/s
constexpr double kTurnSeconds = 1.0;

// Between a mover's footprint circle and the walls or fixed objects.
constexpr double kObstacleMargin = 0.05;  // metres
// A walking line reaches at least kMinHalfLine on both sides of its crossing point, so that the mover walks
// across the whole view rather than appearing at one side of it, and at most kMaxHalfLine, so that it comes
// back within seconds rather than pacing the whole room.
constexpr double kMinHalfLine = 0.8, kMaxHalfLine = 2.5;  // metres
// Movers cross the view up to kMaxBearing to the side of the optical axis, at up to kMaxObliquity from
// square on (so that some come obliquely closer): freedom to fit walking lines into a furnished room.
constexpr double kMaxBearing = 15.0 * kPi / 180.0, kMaxObliquity = 35.0 * kPi / 180.0;
// Crossings covering less than this fraction of the image are not worth a mover; farther than
// kMaxCrossingDistance the mover would be small and often hidden behind the fixed objects.
constexpr double kMinCrossingCoverage = 0.08;
constexpr double kMaxCrossingDistance = 3.0;  // metres
// Resolution of walking lines (how far they reach) and of the crossing distance.
constexpr double kLineStep = 0.02, kDistanceStep = 0.05;  // metres
// The planner's coverage estimate casts one ray per square of this many pixels: 1200 rays at 640x480,
// within about a percent of the rendered coverage and cheap enough to evaluate for every frame.
constexpr int kCoverageGridStep = 16;
// Drawing a crossing is cheap; checking it over the whole sequence is not, and only crossings that fit the
// room get that far. Each is tried at several walking speeds, which move the mover's later passes in time
// (away from another mover, or from the camera).
constexpr int kCrossingsPerMover = 300;
constexpr int kSpeedsPerCrossing = 6;

// Random streams of one mover: one texture per face (0..5), then its shape and path.
constexpr std::uint64_t kPathStream = 6;

// Fixed per-face brightness, as the room bakes its shading: the movers turn, so a light direction would not
// stay consistent, but adjacent faces should still differ the way lit solids do.
constexpr double kFaceBrightness[6] = {0.9, 0.9, 1.0, 1.0, 0.8, 1.0};

double footprintRadius(const MoverPath& path) {
  return path.half_size.head<2>().norm();
}

// Distance from the vertical axis through `p` (floor plane) to the walls and to every fixed object lower
// than `height`: how far a mover standing there keeps clear of them, plus its footprint radius. Objects
// mounted above a mover's head do not block it.
double floorClearance(const TexturedRoomScene& scene, const Eigen::Vector2d& p, double height) {
  double distance = std::min({p.x() - scene.roomMin().x(), scene.roomMax().x() - p.x(),
                              p.y() - scene.roomMin().y(), scene.roomMax().y() - p.y()});
  for (const SceneBox& box : scene.boxes()) {
    if (box.centre.z() - box.half_size.z() >= height) continue;
    // At the object's own mid-height the 3-D signed distance is the distance in the floor plane.
    distance = std::min(distance, boxSignedDistance(box, std::cos(box.yaw), std::sin(box.yaw),
                                                    Eigen::Vector3d(p.x(), p.y(), box.centre.z())));
  }
  return distance;
}

MoverSnapshot snapshotOf(std::span<const MoverPath> paths, double stamp) {
  std::vector<SceneBox> boxes;
  for (const MoverPath& path : paths)
    boxes.push_back(path.boxAt(stamp));
  return MoverSnapshot(std::move(boxes));
}

// Fraction of the image that shows a mover, from a coarse grid of pixel rays, each checked against the room
// for fixed objects standing in front of the mover.
double estimateCoverage(const TexturedRoomScene& scene, const PinholeCamera& camera,
                        const SE3& T_world_camera, const MoverSnapshot& movers) {
  std::vector<int> all(movers.boxes().size());
  std::iota(all.begin(), all.end(), 0);
  const Eigen::Matrix3d rotation = T_world_camera.rotationMatrix();
  const Eigen::Vector3d& origin = T_world_camera.translation();
  int rays = 0, on_movers = 0;
  for (int v = kCoverageGridStep / 2; v < camera.height(); v += kCoverageGridStep) {
    for (int u = kCoverageGridStep / 2; u < camera.width(); u += kCoverageGridStep) {
      ++rays;
      const Eigen::Vector3d direction =
          rotation * Eigen::Vector3d((u - camera.cx()) / camera.fx(), (v - camera.cy()) / camera.fy(), 1.0);
      MoverHit hit;
      if (!movers.intersect(origin, direction, all, std::numeric_limits<double>::infinity(), hit)) continue;
      if (scene.intersect(origin, direction).t > hit.t) ++on_movers;
    }
  }
  return rays > 0 ? static_cast<double>(on_movers) / rays : 0.0;
}

// At every frame: `path` keeps `clearance` from the camera centre, and its footprint circle stays out of
// every other mover's.
bool keepsClear(const MoverPath& path, std::span<const MoverPath> others, const Trajectory& trajectory,
                double clearance) {
  for (const StampedPose& pose : trajectory) {
    const SceneBox box = path.boxAt(pose.stamp);
    if (boxSignedDistance(box, std::cos(box.yaw), std::sin(box.yaw), pose.T_world_camera.translation()) <
        clearance)
      return false;
    for (const MoverPath& other : others)
      if ((box.centre - other.boxAt(pose.stamp).centre).head<2>().norm() <
          footprintRadius(path) + footprintRadius(other))
        return false;
  }
  return true;
}

bool withinCoverageCap(const TexturedRoomScene& scene, const PinholeCamera& camera,
                       const Trajectory& trajectory, std::span<const MoverPath> paths, double cap) {
  return std::all_of(trajectory.begin(), trajectory.end(), [&](const StampedPose& pose) {
    return estimateCoverage(scene, camera, pose.T_world_camera, snapshotOf(paths, pose.stamp)) <= cap;
  });
}

// A walking line through the view of one frame: the mover is at `point` at that frame's time.
struct Crossing {
  MoverPath path;  // speed and departure still to be chosen
  Eigen::Vector2d point;
};

// A walking line for `mover` (its shape set) crossing the view of `frame` at about `target` coverage, with
// random side, bearing and obliquity; nothing if the room has no space for it there.
std::optional<Crossing> drawCrossing(const TexturedRoomScene& scene, const PinholeCamera& camera,
                                     const StampedPose& frame, const MoverPath& mover, double target,
                                     double camera_clearance, cv::RNG& rng) {
  const double side = rng.uniform(0, 2) == 0 ? 1.0 : -1.0;
  const double bearing = rng.uniform(-kMaxBearing, kMaxBearing);
  const double obliquity = rng.uniform(-kMaxObliquity, kMaxObliquity);
  const Eigen::Vector2d camera_position = frame.T_world_camera.translation().head<2>();
  const Eigen::Vector2d optical_axis = frame.T_world_camera.rotationMatrix().col(2).head<2>();
  if (optical_axis.norm() < 0.3) return std::nullopt;  // looking at the floor or ceiling: nobody crosses that
  const Eigen::Vector2d forward = Eigen::Rotation2Dd(bearing) * optical_axis.normalized();
  const Eigen::Vector2d across =
      Eigen::Rotation2Dd(obliquity) * (side * Eigen::Vector2d(-forward.y(), forward.x()));

  const auto coverageAt = [&](double distance) {
    MoverPath probe = mover;
    probe.from = camera_position + distance * forward;
    probe.to = probe.from + across;
    probe.speed = 1.0;
    probe.departure = frame.stamp;
    return estimateCoverage(scene, camera, frame.T_world_camera,
                            snapshotOf(std::span(&probe, 1), frame.stamp));
  };
  // Coverage falls with distance: bisect for the nearest distance that covers no more than the target.
  const double nearest = camera_clearance + footprintRadius(mover);
  double near = nearest, far = kMaxCrossingDistance;
  if (coverageAt(near) > target) {
    for (int i = 0; i < 12; ++i) {
      const double middle = 0.5 * (near + far);
      (coverageAt(middle) > target ? near : far) = middle;
    }
    near = far;
  }

  const double height = 2.0 * mover.half_size.z();
  const auto standable = [&](const Eigen::Vector2d& p) {
    return floorClearance(scene, p, height) >= footprintRadius(mover) + kObstacleMargin;
  };
  const auto reach = [&](const Eigen::Vector2d& p, const Eigen::Vector2d& direction) {
    double distance = 0;
    while (distance + kLineStep <= kMaxHalfLine && standable(p + (distance + kLineStep) * direction))
      distance += kLineStep;
    return distance;
  };
  // The distance closest to that one, nearer or farther, whose crossing point has room for a walking line on
  // both sides (in a furnished room the free space ahead is often shallower than the target distance).
  for (int step = 0;; ++step) {
    const double offset = ((step + 1) / 2) * kDistanceStep;
    if (near - offset < nearest && near + offset > kMaxCrossingDistance) return std::nullopt;
    const double distance = step % 2 == 0 ? near + offset : near - offset;
    if (distance < nearest || distance > kMaxCrossingDistance) continue;
    const Eigen::Vector2d crossing = camera_position + distance * forward;
    if (!standable(crossing)) continue;
    const double behind = reach(crossing, -across), ahead = reach(crossing, across);
    if (behind < kMinHalfLine || ahead < kMinHalfLine) continue;
    MoverPath path = mover;
    path.from = crossing - behind * across;
    path.to = crossing + ahead * across;
    return Crossing{path, crossing};
  }
}

void checkOptions(const Trajectory& trajectory, const PinholeCamera& camera, const MoverOptions& options) {
  if (options.count < 0) throw std::invalid_argument("the number of movers cannot be negative");
  if (!(options.peak_coverage > 0) || !(options.max_coverage >= options.peak_coverage) ||
      !(options.max_coverage <= 1))
    throw std::invalid_argument("mover coverage: need 0 < peak_coverage <= max_coverage <= 1");
  if (!(options.camera_clearance >= 0) || !std::isfinite(options.camera_clearance))
    throw std::invalid_argument("mover camera clearance must be zero or positive");
  if (options.count > 0 && trajectory.empty())
    throw std::invalid_argument("movers are planned around a camera trajectory: it cannot be empty");
  if (!camera.distortion().isZero())
    throw std::invalid_argument("movers are planned for an ideal pinhole camera: distortion must be zero");
}

}  // namespace

MoverSnapshot::MoverSnapshot(std::vector<SceneBox> boxes, std::span<const SurfaceTexture> textures)
    : boxes_(std::move(boxes)), textures_(textures) {
  for (const SceneBox& box : boxes_)
    yaw_cos_sin_.emplace_back(std::cos(box.yaw), std::sin(box.yaw));
}

bool MoverSnapshot::intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                              std::span<const int> candidates, double t_limit, MoverHit& hit) const {
  BoxEntry best;
  int best_mover = -1;
  for (const int k : candidates) {
    BoxEntry entry;
    if (!enterBox(boxes_[k], yaw_cos_sin_[k].x(), yaw_cos_sin_[k].y(), origin, direction, t_limit, entry))
      continue;
    t_limit = entry.t;
    best = entry;
    best_mover = k;
  }
  if (best_mover < 0) return false;
  hit.t = best.t;
  hit.mover = best_mover;
  hit.face = best.face();
  hit.surface = best.surface(boxes_[best_mover].half_size);
  hit.normal = boxFaceNormal(hit.face, yaw_cos_sin_[best_mover].x(), yaw_cos_sin_[best_mover].y());
  return true;
}

cv::Vec3f MoverSnapshot::colour(const MoverHit& hit, double footprint) const {
  return textures_[6 * static_cast<std::size_t>(hit.mover) + hit.face].sample(hit.surface.x(),
                                                                              hit.surface.y(), footprint);
}

SceneBox MoverPath::boxAt(double stamp) const {
  const Eigen::Vector2d line = to - from;
  const double length = line.norm();
  const Eigen::Vector2d direction = line / length;
  const double heading = std::atan2(direction.y(), direction.x());
  const double walk = length / speed;
  const double period = 2.0 * (walk + kTurnSeconds);
  double phase = std::fmod(stamp - departure, period);
  if (phase < 0) phase += period;
  // Turning eases in and out, as a person turning round does.
  const auto turned = [](double fraction) { return kPi * 0.5 * (1.0 - std::cos(kPi * fraction)); };
  Eigen::Vector2d position;
  double yaw;
  if (phase < walk) {
    position = from + speed * phase * direction;
    yaw = heading;
  } else if (phase < walk + kTurnSeconds) {
    position = to;
    yaw = heading + turned((phase - walk) / kTurnSeconds);
  } else if (phase < 2.0 * walk + kTurnSeconds) {
    position = to - speed * (phase - walk - kTurnSeconds) * direction;
    yaw = heading + kPi;
  } else {
    position = from;
    yaw = heading + kPi + turned((phase - 2.0 * walk - kTurnSeconds) / kTurnSeconds);
  }
  return {Eigen::Vector3d(position.x(), position.y(), half_size.z()), half_size,
          std::remainder(yaw, 2.0 * kPi)};
}

WalkingMovers::WalkingMovers(const TexturedRoomScene& scene, const Trajectory& camera_trajectory,
                             const PinholeCamera& camera, const MoverOptions& options) {
  checkOptions(camera_trajectory, camera, options);
  if (options.count == 0) return;
  const double start = camera_trajectory.front().stamp;
  const double duration = camera_trajectory.back().stamp - start;

  for (int k = 0; k < options.count; ++k) {
    cv::RNG rng(mixSeed(mixSeed(options.seed, static_cast<std::uint64_t>(k)), kPathStream));
    // People-sized: 0.3-0.4 m front to back, 0.44-0.56 m shoulder to shoulder, 1.6-1.84 m tall.
    MoverPath mover;
    mover.half_size = {rng.uniform(0.15, 0.2), rng.uniform(0.22, 0.28), rng.uniform(0.8, 0.92)};
    bool placed = false;
    for (int attempt = 0; attempt < kCrossingsPerMover && !placed; ++attempt) {
      // Crossing times are evenly spaced over the sequence, each anywhere in its share of it so that retries
      // try other views.
      const double wanted_time = start + duration * (k + 0.5 + rng.uniform(-0.45, 0.45)) / options.count;
      const StampedPose& frame =
          *std::min_element(camera_trajectory.begin(), camera_trajectory.end(),
                            [&](const StampedPose& a, const StampedPose& b) {
                              return std::abs(a.stamp - wanted_time) < std::abs(b.stamp - wanted_time);
                            });
      // A crossing that overshoots the image cap (the camera turning towards the mover as it passes) is
      // retried a little farther away.
      const double target =
          (k == 0 ? options.peak_coverage : rng.uniform(kMinCrossingCoverage, options.peak_coverage)) *
          std::pow(0.99, attempt);
      const std::optional<Crossing> crossing =
          drawCrossing(scene, camera, frame, mover, target, options.camera_clearance, rng);
      if (!crossing) continue;
      MoverPath path = crossing->path;
      for (int s = 0; s < kSpeedsPerCrossing && !placed; ++s) {
        path.speed = rng.uniform(kMinSpeed, kMaxSpeed);
        path.departure = frame.stamp - (crossing->point - path.from).norm() / path.speed;
        if (!keepsClear(path, paths_, camera_trajectory, options.camera_clearance)) continue;
        std::vector<MoverPath> with = paths_;
        with.push_back(path);
        placed = withinCoverageCap(scene, camera, camera_trajectory, with, options.max_coverage);
      }
      if (placed) mover = path;
    }
    if (!placed)
      throw std::runtime_error("cannot plan a path for mover " + std::to_string(k) + " of " +
                               std::to_string(options.count) +
                               " around this camera trajectory (try fewer movers or another mover seed)");
    paths_.push_back(mover);
  }

  for (std::size_t k = 0; k < paths_.size(); ++k) {
    const Eigen::Vector3d size = 2.0 * paths_[k].half_size;
    for (int face = 0; face < 6; ++face) {
      const int axis = face / 2;
      textures_.push_back(SurfaceTexture::generate(
          size[kFaceAxes[axis][0]], size[kFaceAxes[axis][1]], TexturedRoomScene::kTexelsPerMetre,
          mixSeed(mixSeed(options.seed, k), static_cast<std::uint64_t>(face)), kFaceBrightness[face]));
    }
  }
}

SceneBox WalkingMovers::box(int mover, double stamp) const {
  return paths_.at(static_cast<std::size_t>(mover)).boxAt(stamp);
}

SE3 WalkingMovers::pose(int mover, double stamp) const {
  const SceneBox placed = box(mover, stamp);
  return SE3(Eigen::Quaterniond(Eigen::AngleAxisd(placed.yaw, Eigen::Vector3d::UnitZ())), placed.centre);
}

MoverSnapshot WalkingMovers::at(double stamp) const {
  std::vector<SceneBox> boxes;
  for (const MoverPath& path : paths_)
    boxes.push_back(path.boxAt(stamp));
  return MoverSnapshot(std::move(boxes), textures_);
}

}  // namespace modslam::synthetic
