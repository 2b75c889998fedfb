#include "services/synthetic/textured_room_scene.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <thread>

#include "services/synthetic/seed.hpp"

namespace modslam::synthetic {

namespace {

// Fixed Lambertian shading from a light above and to the side, baked into each face's texture: adjacent faces
// of a box then differ in brightness (as they would under room lighting) while any world point keeps one
// colour whatever the viewpoint. The range is kept narrow so that no face loses the contrast ORB needs.
double faceBrightness(const Eigen::Vector3d& normal) {
  const Eigen::Vector3d light = Eigen::Vector3d(0.4, 0.3, 1.0).normalized();
  return 0.85 + 0.15 * std::max(0.0, normal.dot(light));
}

// Objects keep clear of the central area (|x| < 2.3, |y| < 1.6) where the trajectories run, and stand close
// enough to the walls to give parallax against them.
std::vector<SceneBox> roomLayout() {
  return {
      {{-2.9, -2.1, 0.45}, {0.4, 0.35, 0.45}, 0.2},   // crate in a corner
      {{2.8, 2.0, 0.6}, {0.5, 0.3, 0.6}, -0.35},      // cupboard, turned
      {{2.8, 2.0, 1.4}, {0.2, 0.2, 0.2}, 0.5},        // small box on the cupboard
      {{3.2, -1.0, 0.8}, {0.25, 0.25, 0.8}, 0.0},     // pillar
      {{-3.2, 1.9, 0.35}, {0.3, 0.5, 0.35}, 0.1},     // low chest
      {{0.5, 2.5, 0.4}, {0.6, 0.25, 0.4}, 0.0},       // bench against the +y wall
      {{-1.0, -2.5, 0.5}, {0.4, 0.25, 0.5}, -0.15},   // box near the -y wall
      {{-2.0, 2.88, 1.3}, {0.5, 0.12, 0.3}, 0.0},     // cabinet mounted on the +y wall
      {{1.5, -2.85, 1.5}, {0.45, 0.15, 0.25}, 0.0},   // cabinet mounted on the -y wall
      {{-3.55, -0.3, 0.95}, {0.3, 0.6, 0.95}, 0.05},  // tall cupboard just off the -x wall
      {{3.4, 0.8, 0.7}, {0.3, 0.45, 0.7}, -0.1},      // cupboard near the +x wall
  };
}

}  // namespace

TexturedRoomScene::TexturedRoomScene(std::uint64_t seed)
    : room_min_(-4.0, -3.0, 0.0), room_max_(4.0, 3.0, 3.0), boxes_(roomLayout()) {
  const Eigen::Vector3d room_extent = room_max_ - room_min_;
  for (int axis = 0; axis < 3; ++axis) {
    for (int side = 0; side < 2; ++side) {
      Face face;
      face.extent = {room_extent[kFaceAxes[axis][0]], room_extent[kFaceAxes[axis][1]]};
      face.normal = Eigen::Vector3d::Unit(axis) * (side == 0 ? 1.0 : -1.0);
      faces_.push_back(std::move(face));
    }
  }
  for (const SceneBox& box : boxes_) {
    all_boxes_.push_back(static_cast<int>(all_boxes_.size()));
    yaw_cos_sin_.emplace_back(std::cos(box.yaw), std::sin(box.yaw));
    for (int axis = 0; axis < 3; ++axis) {
      for (int side = 0; side < 2; ++side) {
        Face face;
        face.extent = {2.0 * box.half_size[kFaceAxes[axis][0]], 2.0 * box.half_size[kFaceAxes[axis][1]]};
        face.normal = boxFaceNormal(2 * axis + side, yaw_cos_sin_.back().x(), yaw_cos_sin_.back().y());
        faces_.push_back(std::move(face));
      }
    }
  }
  // Faces are independent: generate them on plain threads (not OpenCV's pool, whose synchronisation lives in
  // uninstrumented libraries and so looks like a race to ThreadSanitizer).
  std::atomic<std::size_t> next{0};
  const auto worker = [&] {
    for (std::size_t i = next++; i < faces_.size(); i = next++) {
      Face& face = faces_[i];
      face.texture =
          SurfaceTexture::generate(face.extent.x(), face.extent.y(), kTexelsPerMetre,
                                   mixSeed(seed, static_cast<std::uint64_t>(i)), faceBrightness(face.normal));
    }
  };
  std::vector<std::thread> pool(std::max(1u, std::thread::hardware_concurrency()));
  for (auto& thread : pool)
    thread = std::thread(worker);
  for (auto& thread : pool)
    thread.join();
}

SurfaceHit TexturedRoomScene::intersect(const Eigen::Vector3d& origin,
                                        const Eigen::Vector3d& direction) const {
  return intersect(origin, direction, all_boxes_);
}

SurfaceHit TexturedRoomScene::intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                                        std::span<const int> candidate_boxes) const {
  double best_t = std::numeric_limits<double>::infinity();
  int best_axis = 0, best_side = 0, best_box = -1;
  for (int axis = 0; axis < 3; ++axis) {
    if (direction[axis] > 0) {
      const double t = (room_max_[axis] - origin[axis]) / direction[axis];
      if (t < best_t) {
        best_t = t;
        best_axis = axis;
        best_side = 1;
      }
    } else if (direction[axis] < 0) {
      const double t = (room_min_[axis] - origin[axis]) / direction[axis];
      if (t < best_t) {
        best_t = t;
        best_axis = axis;
        best_side = 0;
      }
    }
  }

  BoxEntry best_entry;
  for (const int k : candidate_boxes) {
    BoxEntry entry;
    if (!enterBox(boxes_[k], yaw_cos_sin_[k].x(), yaw_cos_sin_[k].y(), origin, direction, best_t, entry))
      continue;
    best_t = entry.t;
    best_box = k;
    best_entry = entry;
  }

  SurfaceHit hit;
  hit.t = best_t;
  if (best_box < 0) {
    const int s_axis = kFaceAxes[best_axis][0], t_axis = kFaceAxes[best_axis][1];
    const Eigen::Vector3d point = origin + best_t * direction;
    hit.face = 2 * best_axis + best_side;
    hit.surface = {point[s_axis] - room_min_[s_axis], point[t_axis] - room_min_[t_axis]};
  } else {
    hit.face = 6 + 6 * best_box + best_entry.face();
    hit.surface = best_entry.surface(boxes_[best_box].half_size);
  }
  hit.normal = faces_[hit.face].normal;
  return hit;
}

cv::Vec3f TexturedRoomScene::colour(const SurfaceHit& hit, double footprint) const {
  return faces_[hit.face].texture.sample(hit.surface.x(), hit.surface.y(), footprint);
}

double TexturedRoomScene::clearance(const Eigen::Vector3d& point) const {
  double distance = std::min((point - room_min_).minCoeff(), (room_max_ - point).minCoeff());
  for (std::size_t k = 0; k < boxes_.size(); ++k) {
    distance =
        std::min(distance, boxSignedDistance(boxes_[k], yaw_cos_sin_[k].x(), yaw_cos_sin_[k].y(), point));
  }
  return distance;
}

}  // namespace modslam::synthetic
