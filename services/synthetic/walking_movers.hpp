// People walking through the textured room, for testing SLAM in dynamic scenes: people-sized boxes, every
// face with its own procedural texture (so a mover offers as many features as the room does, which is the
// hard case), pacing back and forth at walking speed on straight lines planned around one camera trajectory
// so that they really pass in front of the camera.
//
// Planning. Inputs: the room, the camera trajectory (T_world_camera) and the intrinsics it is rendered with.
// Mover k crosses the camera's view near an evenly spaced time t_k (the middle of the k-th of count equal
// shares of the sequence, anywhere in that share on retries), walking across the line of sight at the
// distance where it then covers a target fraction of the image (mover 0: options.peak_coverage; the others a
// random smaller fraction), or as close to that distance as the furniture allows. Its line runs both ways
// from there, 0.8 to 2.5 m, as far as it keeps clear of the walls and the fixed objects; it walks to one end,
// turns round on the spot, walks back, and so on for the whole sequence. A crossing is redrawn (time, side,
// angle, distance) or given another speed when the mover would ever come closer than
// options.camera_clearance to the camera, touch another mover, or make the movers cover more than
// options.max_coverage of some frame, coverage being estimated with a coarse grid of rays. Everything derives
// from options.seed: the same seed and trajectory give the same movers.
//
// Outputs: each mover's box and pose at any time, and MoverSnapshot, the movers frozen at one instant, which
// the renderer intersects with the pixel rays.
//
// A trajectory with little free space ahead of the camera (or one that never moves, like `shake`) fits fewer
// movers; asking for more fails with an error naming the mover that did not fit.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/camera/pinhole_camera.hpp"
#include "core/geometry/se3.hpp"
#include "core/geometry/trajectory.hpp"
#include "services/synthetic/scene_box.hpp"
#include "services/synthetic/surface_texture.hpp"
#include "services/synthetic/textured_room_scene.hpp"

namespace modslam::synthetic {

struct MoverOptions {
  int count = 0;
  std::uint64_t seed = 1;  // shapes, textures, speeds and paths; independent of the room's seed
  // Mover 0 crosses close enough to cover about this fraction of the image at its crossing.
  double peak_coverage = 0.45;
  // Upper bound on the fraction of any frame the movers cover together (as the planner estimates it).
  double max_coverage = 0.5;
  // Metres between the camera centre and every mover's surface, at all times.
  double camera_clearance = 0.6;
};

// Nearest mover surface along a ray origin + t * direction.
struct MoverHit {
  double t = 0;
  int mover = -1;
  int face = 0;                                       // SceneBox face numbering, 0..5
  Eigen::Vector2d surface = Eigen::Vector2d::Zero();  // metres on the face, the texture coordinates
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();   // world frame, unit, pointing out of the box
};

// The movers at one instant. A default-constructed snapshot holds none.
class MoverSnapshot {
 public:
  MoverSnapshot() = default;
  // `textures`: six per box in SceneBox face order, needed only by colour().
  explicit MoverSnapshot(std::vector<SceneBox> boxes, std::span<const SurfaceTexture> textures = {});

  const std::vector<SceneBox>& boxes() const { return boxes_; }

  // Nearest entry into one of `candidates` (indices into boxes()) closer than t_limit; false if none.
  // `direction` need not be unit (t is in units of its length, as for TexturedRoomScene::intersect).
  bool intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                 std::span<const int> candidates, double t_limit, MoverHit& hit) const;
  // Colour (BGR, 0..255) of a hit, prefiltered for a pixel footprint of `footprint` metres.
  cv::Vec3f colour(const MoverHit& hit, double footprint) const;

 private:
  std::vector<SceneBox> boxes_;
  std::vector<Eigen::Vector2d> yaw_cos_sin_;
  std::span<const SurfaceTexture> textures_;
};

// One mover's shape and walking line, as planned: it walks from `from` to `to`, turns round on the spot,
// walks back, turns round again, and so on, at any time before or after `departure` too.
struct MoverPath {
  Eigen::Vector3d half_size = Eigen::Vector3d::Zero();  // x along the walking direction, y across, z up
  Eigen::Vector2d from = Eigen::Vector2d::Zero();       // ends of the line (box centre, floor plane)
  Eigen::Vector2d to = Eigen::Vector2d::Zero();
  double speed = 0;      // metres per second
  double departure = 0;  // a time at which it leaves `from` towards `to`

  // The box at time `stamp`: standing on the floor, yaw = walking direction.
  SceneBox boxAt(double stamp) const;
};

class WalkingMovers {
 public:
  WalkingMovers() = default;  // nobody walking
  // Plans options.count movers. Throws std::invalid_argument for bad options or an empty trajectory,
  // std::runtime_error when a mover finds no path that satisfies every constraint.
  WalkingMovers(const TexturedRoomScene& scene, const Trajectory& camera_trajectory,
                const PinholeCamera& camera, const MoverOptions& options);

  int count() const { return static_cast<int>(paths_.size()); }
  // The mover's box at time `stamp` (seconds, the trajectory's clock).
  SceneBox box(int mover, double stamp) const;
  // T_world_mover: origin at the box centre, x along the walking direction, z up.
  SE3 pose(int mover, double stamp) const;
  MoverSnapshot at(double stamp) const;

 private:
  std::vector<MoverPath> paths_;
  std::vector<SurfaceTexture> textures_;  // six per mover
};

}  // namespace modslam::synthetic
