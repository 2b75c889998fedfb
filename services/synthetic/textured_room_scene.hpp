// The synthetic world: a closed 8 m x 6 m x 3 m room with boxes standing (and a few mounted) in it, every
// face covered by its own procedural texture, and the analytic ray intersection the renderer needs.
//
// World frame: x along the 8 m side, y along the 6 m side, z up; the floor is z = 0 and the room spans
// x in [-4, 4], y in [-3, 3]. The layout is fixed (trajectories are planned around it); the seed only changes
// the textures, and the same seed always gives the same appearance.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "services/synthetic/scene_box.hpp"
#include "services/synthetic/surface_texture.hpp"

namespace modslam::synthetic {

// Nearest surface along a ray origin + t * direction.
struct SurfaceHit {
  double t = 0;
  int face = -1;
  Eigen::Vector2d surface = Eigen::Vector2d::Zero();  // metres on the face, the texture coordinates
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();   // world frame, unit, facing the ray origin
};

class TexturedRoomScene {
 public:
  static constexpr double kTexelsPerMetre = 300.0;

  // Builds the textures (in parallel over faces); about a second of work.
  explicit TexturedRoomScene(std::uint64_t seed);

  const Eigen::Vector3d& roomMin() const { return room_min_; }
  const Eigen::Vector3d& roomMax() const { return room_max_; }
  const std::vector<SceneBox>& boxes() const { return boxes_; }

  // The room is closed, so every ray from a point inside it hits a surface; `direction` need not be unit
  // (t is then in units of its length, which lets the renderer read z-depth straight off t).
  SurfaceHit intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) const;
  // The same, testing only the objects listed (indices into boxes()); the renderer passes the objects whose
  // image bounds contain the pixel, which is most of its speed.
  SurfaceHit intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                       std::span<const int> candidate_boxes) const;
  // Colour (BGR, 0..255) of a hit, prefiltered for a pixel footprint of `footprint` metres.
  cv::Vec3f colour(const SurfaceHit& hit, double footprint) const;

  // Signed distance from `point` to the nearest surface: negative inside an object or outside the room.
  double clearance(const Eigen::Vector3d& point) const;

 private:
  struct Face {
    Eigen::Vector2d extent;  // metres along the face's s and t axes
    Eigen::Vector3d normal;  // world frame, pointing into free space
    SurfaceTexture texture;
  };

  Eigen::Vector3d room_min_, room_max_;
  std::vector<SceneBox> boxes_;
  std::vector<int> all_boxes_;
  std::vector<Eigen::Vector2d> yaw_cos_sin_;  // per box, so that intersecting needs no trigonometry
  std::vector<Face> faces_;  // 6 room faces, then 6 per box; face index = 2 * axis + (max side ? 1 : 0)
};

}  // namespace modslam::synthetic
