#include "services/synthetic/ray_cast_renderer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <span>
#include <stdexcept>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace modslam::synthetic {

namespace {

// Below this incidence cosine the footprint stops growing: at grazing angles a footprint stretched along the
// tilt would blur the whole pixel to the face's mean colour.
constexpr double kMinFootprintCosine = 0.1;

// Pixels are grouped into square tiles, each with the list of objects whose image bounds overlap it.
constexpr int kTileSize = 16;

cv::Vec3b toPixel(const cv::Vec3f& colour) {
  return {cv::saturate_cast<uchar>(colour[0]), cv::saturate_cast<uchar>(colour[1]),
          cv::saturate_cast<uchar>(colour[2])};
}

class ViewRenderer {
 public:
  ViewRenderer(const TexturedRoomScene& scene, const MoverSnapshot& movers, const PinholeCamera& camera,
               const SE3& T_world_camera)
      : scene_(scene),
        movers_(movers),
        camera_(camera),
        rotation_(T_world_camera.rotationMatrix()),
        origin_(T_world_camera.translation()) {
    if (!camera.distortion().isZero())
      throw std::invalid_argument(
          "the synthetic renderer draws ideal pinhole images: camera distortion must be zero");
    if (movers.boxes().size() > 255)
      throw std::invalid_argument("the synthetic renderer labels at most 255 movers");
    tiles_x_ = (camera.width() + kTileSize - 1) / kTileSize;
    const std::size_t tiles =
        static_cast<std::size_t>(tiles_x_) * ((camera.height() + kTileSize - 1) / kTileSize);
    tile_boxes_.resize(tiles);
    tile_movers_.resize(tiles);
    const SE3 T_camera_world = T_world_camera.inverse();
    for (int k = 0; k < static_cast<int>(scene.boxes().size()); ++k)
      addToOverlappedTiles(scene.boxes()[k], k, T_camera_world, tile_boxes_);
    for (int k = 0; k < static_cast<int>(movers.boxes().size()); ++k)
      addToOverlappedTiles(movers.boxes()[k], k, T_camera_world, tile_movers_);
  }

  RenderedRgbd render() const {
    const int width = camera_.width(), height = camera_.height();
    RenderedRgbd view{cv::Mat(height, width, CV_8UC3), cv::Mat(height, width, CV_32FC1),
                      cv::Mat(height, width, CV_32FC1), cv::Mat(height, width, CV_8UC1)};
    std::vector<int> surfaces(static_cast<std::size_t>(width) * height);
    for (int v = 0; v < height; ++v) {
      auto* colour = view.colour.ptr<cv::Vec3b>(v);
      auto* depth = view.depth.ptr<float>(v);
      auto* cosine = view.incidence_cosine.ptr<float>(v);
      auto* mover = view.mover.ptr<uchar>(v);
      for (int u = 0; u < width; ++u) {
        const RaySample sample = cast(rayDirection(u, v), u, v, 1.0);
        // The ray's z component in the camera frame is 1, so the ray parameter is the depth.
        depth[u] = static_cast<float>(sample.t);
        cosine[u] = static_cast<float>(sample.incidence);
        colour[u] = toPixel(sample.colour);
        mover[u] = static_cast<uchar>(sample.mover + 1);
        surfaces[static_cast<std::size_t>(v) * width + u] = sample.surface;
      }
    }
    for (int v = 0; v < height; ++v) {
      auto* colour = view.colour.ptr<cv::Vec3b>(v);
      for (int u = 0; u < width; ++u) {
        const int surface = surfaces[static_cast<std::size_t>(v) * width + u];
        const auto differs = [&](int du, int dv) {
          const int nu = u + du, nv = v + dv;
          return nu >= 0 && nv >= 0 && nu < width && nv < height &&
                 surfaces[static_cast<std::size_t>(nv) * width + nu] != surface;
        };
        if (differs(-1, 0) || differs(1, 0) || differs(0, -1) || differs(0, 1)) colour[u] = supersample(u, v);
      }
    }
    return view;
  }

 private:
  // Conservative: the projected corners' bounding box (plus a pixel) contains the object's image when all
  // corners are in front of the camera; an object straddling the camera plane may appear anywhere.
  void addToOverlappedTiles(const SceneBox& box, int box_index, const SE3& T_camera_world,
                            std::vector<std::vector<int>>& tiles) {
    const double c = std::cos(box.yaw), s = std::sin(box.yaw);
    double u_min = std::numeric_limits<double>::infinity(), v_min = u_min, u_max = -u_min, v_max = -u_min;
    int in_front = 0;
    bool straddles = false;
    for (int corner = 0; corner < 8; ++corner) {
      const Eigen::Vector3d local((corner & 1 ? 1 : -1) * box.half_size.x(),
                                  (corner & 2 ? 1 : -1) * box.half_size.y(),
                                  (corner & 4 ? 1 : -1) * box.half_size.z());
      const Eigen::Vector3d world = box.centre + Eigen::Vector3d(c * local.x() - s * local.y(),
                                                                 s * local.x() + c * local.y(), local.z());
      const Eigen::Vector3d p = T_camera_world * world;
      if (p.z() > 0) ++in_front;
      const auto pixel = camera_.project(p);
      if (p.z() < 1e-3 || !pixel) {
        straddles = true;
        continue;
      }
      u_min = std::min(u_min, pixel->x());
      u_max = std::max(u_max, pixel->x());
      v_min = std::min(v_min, pixel->y());
      v_max = std::max(v_max, pixel->y());
    }
    if (in_front == 0) return;
    const int last_tile_x = tiles_x_ - 1;
    const int last_tile_y = static_cast<int>(tiles.size()) / tiles_x_ - 1;
    int x0 = 0, x1 = last_tile_x, y0 = 0, y1 = last_tile_y;
    if (!straddles) {
      if (u_max < -1 || v_max < -1 || u_min > camera_.width() || v_min > camera_.height()) return;
      x0 = std::clamp(static_cast<int>(std::floor((u_min - 1) / kTileSize)), 0, last_tile_x);
      x1 = std::clamp(static_cast<int>(std::floor((u_max + 1) / kTileSize)), 0, last_tile_x);
      y0 = std::clamp(static_cast<int>(std::floor((v_min - 1) / kTileSize)), 0, last_tile_y);
      y1 = std::clamp(static_cast<int>(std::floor((v_max + 1) / kTileSize)), 0, last_tile_y);
    }
    for (int ty = y0; ty <= y1; ++ty)
      for (int tx = x0; tx <= x1; ++tx)
        tiles[static_cast<std::size_t>(ty) * tiles_x_ + tx].push_back(box_index);
  }

  std::size_t tileOf(int u, int v) const {
    return static_cast<std::size_t>(v / kTileSize) * tiles_x_ + u / kTileSize;
  }

  // What one ray through pixel (u, v) sees: the nearest of the room's surfaces and the movers. Surfaces are
  // numbered for the silhouette test, room faces from 0 and mover faces from -1 down.
  struct RaySample {
    double t = 0;
    double incidence = 0;
    cv::Vec3f colour;
    int surface = 0;
    int mover = -1;
  };

  RaySample cast(const Eigen::Vector3d& direction, int u, int v, double footprint_scale) const {
    const std::size_t tile = tileOf(u, v);
    const SurfaceHit hit = scene_.intersect(origin_, direction, tile_boxes_[tile]);
    MoverHit mover;
    if (movers_.intersect(origin_, direction, tile_movers_[tile], hit.t, mover)) {
      const double incidence = std::abs(mover.normal.dot(direction)) / direction.norm();
      return {mover.t, incidence, movers_.colour(mover, footprint_scale * footprint(mover.t, incidence)),
              -1 - (6 * mover.mover + mover.face), mover.mover};
    }
    const double incidence = std::abs(hit.normal.dot(direction)) / direction.norm();
    return {hit.t, incidence, scene_.colour(hit, footprint_scale * footprint(hit.t, incidence)), hit.face,
            -1};
  }

  Eigen::Vector3d rayDirection(double u, double v) const {
    return rotation_ *
           Eigen::Vector3d((u - camera_.cx()) / camera_.fx(), (v - camera_.cy()) / camera_.fy(), 1.0);
  }

  // Metres of surface one pixel covers; the square root of the incidence cosine is a compromise between the
  // footprint across the tilt (unchanged) and along it (stretched by 1 / cosine).
  double footprint(double depth, double incidence) const {
    return depth / camera_.fx() / std::sqrt(std::max(incidence, kMinFootprintCosine));
  }

  cv::Vec3b supersample(int u, int v) const {
    static constexpr double kOffsets[4][2] = {{-0.25, -0.25}, {0.25, -0.25}, {-0.25, 0.25}, {0.25, 0.25}};
    cv::Vec3f sum(0, 0, 0);
    for (const auto& offset : kOffsets)
      sum += cast(rayDirection(u + offset[0], v + offset[1]), u, v, 0.5).colour;
    return toPixel(sum * 0.25f);
  }

  const TexturedRoomScene& scene_;
  const MoverSnapshot& movers_;
  const PinholeCamera& camera_;
  Eigen::Matrix3d rotation_;
  Eigen::Vector3d origin_;
  int tiles_x_ = 0;
  std::vector<std::vector<int>> tile_boxes_;   // the room's objects whose image bounds overlap each tile
  std::vector<std::vector<int>> tile_movers_;  // and the movers'
};

cv::Mat toGrey(const cv::Mat& colour) {
  cv::Mat grey;
  cv::cvtColor(colour, grey, cv::COLOR_BGR2GRAY);
  return grey;
}

}  // namespace

RenderedRgbd renderRgbd(const TexturedRoomScene& scene, const PinholeCamera& camera,
                        const SE3& T_world_camera, const MoverSnapshot& movers) {
  return ViewRenderer(scene, movers, camera, T_world_camera).render();
}

RenderedStereo renderStereo(const TexturedRoomScene& scene, const StereoCamera& camera,
                            const SE3& T_world_left, const MoverSnapshot& movers) {
  const SE3 T_left_right(Eigen::Quaterniond::Identity(), Eigen::Vector3d(camera.baseline, 0.0, 0.0));
  const RenderedRgbd left = ViewRenderer(scene, movers, camera.camera, T_world_left).render();
  const RenderedRgbd right = ViewRenderer(scene, movers, camera.camera, T_world_left * T_left_right).render();
  return {toGrey(left.colour), toGrey(right.colour), left.mover, right.mover};
}

}  // namespace modslam::synthetic
