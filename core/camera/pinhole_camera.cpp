#include "core/camera/pinhole_camera.hpp"

#include <stdexcept>

namespace modslam {

PinholeCamera::PinholeCamera(int width, int height, double fx, double fy, double cx, double cy,
                             RadTanDistortion distortion)
    : width_(width), height_(height), fx_(fx), fy_(fy), cx_(cx), cy_(cy), distortion_(distortion) {
  if (width <= 0 || height <= 0) throw std::invalid_argument("camera image size must be positive");
  if (!(fx > 0) || !(fy > 0)) throw std::invalid_argument("camera focal lengths must be positive");
}

Eigen::Matrix3d PinholeCamera::intrinsicMatrix() const {
  Eigen::Matrix3d k;
  k << fx_, 0, cx_, 0, fy_, cy_, 0, 0, 1;
  return k;
}

std::optional<Eigen::Vector2d> PinholeCamera::project(const Eigen::Vector3d& p) const {
  if (!(p.z() > 1e-9)) return std::nullopt;
  const double inv_z = 1.0 / p.z();
  return Eigen::Vector2d(fx_ * p.x() * inv_z + cx_, fy_ * p.y() * inv_z + cy_);
}

Eigen::Vector3d PinholeCamera::unproject(const Eigen::Vector2d& pixel, double depth) const {
  return Eigen::Vector3d((pixel.x() - cx_) / fx_ * depth, (pixel.y() - cy_) / fy_ * depth, depth);
}

Eigen::Vector2d PinholeCamera::distort(const Eigen::Vector2d& ideal) const {
  if (distortion_.isZero()) return ideal;
  const double x = (ideal.x() - cx_) / fx_;
  const double y = (ideal.y() - cy_) / fy_;
  const double r2 = x * x + y * y;
  const auto& d = distortion_;
  const double radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  const double xd = x * radial + 2.0 * d.p1 * x * y + d.p2 * (r2 + 2.0 * x * x);
  const double yd = y * radial + d.p1 * (r2 + 2.0 * y * y) + 2.0 * d.p2 * x * y;
  return Eigen::Vector2d(fx_ * xd + cx_, fy_ * yd + cy_);
}

Eigen::Vector2d PinholeCamera::undistort(const Eigen::Vector2d& raw) const {
  if (distortion_.isZero()) return raw;
  const double xd = (raw.x() - cx_) / fx_;
  const double yd = (raw.y() - cy_) / fy_;
  const auto& d = distortion_;
  // Same fixed-point scheme as OpenCV's undistortPoints; converges in a few steps for real lenses.
  double x = xd, y = yd;
  for (int i = 0; i < 20; ++i) {
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
    const double dx = 2.0 * d.p1 * x * y + d.p2 * (r2 + 2.0 * x * x);
    const double dy = d.p1 * (r2 + 2.0 * y * y) + 2.0 * d.p2 * x * y;
    const double nx = (xd - dx) / radial;
    const double ny = (yd - dy) / radial;
    const bool converged = std::abs(nx - x) < 1e-12 && std::abs(ny - y) < 1e-12;
    x = nx;
    y = ny;
    if (converged) break;
  }
  return Eigen::Vector2d(fx_ * x + cx_, fy_ * y + cy_);
}

void PinholeCamera::undistortInPlace(std::vector<Eigen::Vector2d>& pixels) const {
  if (distortion_.isZero()) return;
  for (auto& p : pixels)
    p = undistort(p);
}

bool PinholeCamera::isInImage(const Eigen::Vector2d& pixel, double border) const {
  return pixel.x() >= border && pixel.y() >= border && pixel.x() <= width_ - 1 - border &&
         pixel.y() <= height_ - 1 - border;
}

}  // namespace modslam
