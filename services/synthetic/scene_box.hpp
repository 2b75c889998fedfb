// The one solid the synthetic world is built from, a box rotated about the world z axis, and its geometry:
// where a ray enters it (which face, at which texture coordinates) and the signed distance of a point to it.
// The room's fixed objects and the walking movers share it, so both are intersected exactly alike.
//
// Face numbering of a box: 2 * axis + side, where side 0 is the face on the negative end of the box's own
// axis; a face's texture coordinates are metres from the box's minimum corner along the two other axes
// (kFaceAxes).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include <Eigen/Core>

namespace modslam::synthetic {

struct SceneBox {
  Eigen::Vector3d centre;
  Eigen::Vector3d half_size;
  double yaw = 0;
};

// The two in-face axes (texture s, t) of a face whose normal is along `axis`.
constexpr int kFaceAxes[3][2] = {{1, 2}, {0, 2}, {0, 1}};

inline Eigen::Vector3d rotateYaw(const Eigen::Vector3d& v, double cos_yaw, double sin_yaw) {
  return {cos_yaw * v.x() - sin_yaw * v.y(), sin_yaw * v.x() + cos_yaw * v.y(), v.z()};
}

// Where a ray enters a box, in the box's own frame.
struct BoxEntry {
  double t = 0;
  int axis = 0;
  int side = 0;
  Eigen::Vector3d local_point = Eigen::Vector3d::Zero();

  int face() const { return 2 * axis + side; }
  Eigen::Vector2d surface(const Eigen::Vector3d& half_size) const {
    const int s_axis = kFaceAxes[axis][0], t_axis = kFaceAxes[axis][1];
    return {local_point[s_axis] + half_size[s_axis], local_point[t_axis] + half_size[t_axis]};
  }
};

// Slab test in the box's own frame (cos_yaw, sin_yaw of box.yaw precomputed by the caller, since this runs
// per pixel); the entry face is the axis whose slab is entered last. False when the ray misses the box,
// starts inside it, or enters it at t_limit or beyond.
inline bool enterBox(const SceneBox& box, double cos_yaw, double sin_yaw, const Eigen::Vector3d& origin,
                     const Eigen::Vector3d& direction, double t_limit, BoxEntry& entry) {
  const Eigen::Vector3d o = rotateYaw(origin - box.centre, cos_yaw, -sin_yaw);
  const Eigen::Vector3d d = rotateYaw(direction, cos_yaw, -sin_yaw);
  double t_near = -std::numeric_limits<double>::infinity();
  double t_far = std::numeric_limits<double>::infinity();
  int near_axis = 0;
  for (int axis = 0; axis < 3; ++axis) {
    const double h = box.half_size[axis];
    if (d[axis] == 0) {
      if (std::abs(o[axis]) > h) return false;
      continue;
    }
    const double inv = 1.0 / d[axis];
    double t0 = (-h - o[axis]) * inv, t1 = (h - o[axis]) * inv;
    if (t0 > t1) std::swap(t0, t1);
    if (t0 > t_near) {
      t_near = t0;
      near_axis = axis;
    }
    t_far = std::min(t_far, t1);
    if (t_near > t_far) return false;
  }
  if (!(t_near > 0) || t_near >= t_limit) return false;
  entry.t = t_near;
  entry.axis = near_axis;
  entry.side = d[near_axis] > 0 ? 0 : 1;
  entry.local_point = o + t_near * d;
  return true;
}

// Outward unit normal (world frame) of face `face` of a box with the given yaw.
inline Eigen::Vector3d boxFaceNormal(int face, double cos_yaw, double sin_yaw) {
  return rotateYaw(Eigen::Vector3d::Unit(face / 2) * (face % 2 == 0 ? -1.0 : 1.0), cos_yaw, sin_yaw);
}

// Signed distance from `point` to the box's surface: negative inside.
inline double boxSignedDistance(const SceneBox& box, double cos_yaw, double sin_yaw,
                                const Eigen::Vector3d& point) {
  const Eigen::Vector3d local = rotateYaw(point - box.centre, cos_yaw, -sin_yaw).cwiseAbs() - box.half_size;
  return local.cwiseMax(0.0).norm() + std::min(local.maxCoeff(), 0.0);
}

}  // namespace modslam::synthetic
