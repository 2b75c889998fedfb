#include "core/geometry/se3.hpp"

#include <cmath>

namespace modslam {

namespace {
constexpr double kSmallAngle = 1e-10;

// Left Jacobian of SO(3) and its inverse, needed for the translational part of exp/log on SE(3).
Eigen::Matrix3d so3LeftJacobian(const Eigen::Vector3d& phi) {
  const double theta = phi.norm();
  const Eigen::Matrix3d phi_hat = skew(phi);
  if (theta < 1e-6) return Eigen::Matrix3d::Identity() + 0.5 * phi_hat + phi_hat * phi_hat / 6.0;
  const double theta2 = theta * theta;
  return Eigen::Matrix3d::Identity() + (1.0 - std::cos(theta)) / theta2 * phi_hat +
         (theta - std::sin(theta)) / (theta2 * theta) * phi_hat * phi_hat;
}

Eigen::Matrix3d so3LeftJacobianInverse(const Eigen::Vector3d& phi) {
  const double theta = phi.norm();
  const Eigen::Matrix3d phi_hat = skew(phi);
  if (theta < 1e-6) return Eigen::Matrix3d::Identity() - 0.5 * phi_hat + phi_hat * phi_hat / 12.0;
  const double half = 0.5 * theta;
  const double cot_term = (1.0 - half * std::cos(half) / std::sin(half)) / (theta * theta);
  return Eigen::Matrix3d::Identity() - 0.5 * phi_hat + cot_term * phi_hat * phi_hat;
}
}  // namespace

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

Eigen::Quaterniond so3Exp(const Eigen::Vector3d& phi) {
  const double theta = phi.norm();
  if (theta < kSmallAngle) {
    Eigen::Quaterniond q(1.0, 0.5 * phi.x(), 0.5 * phi.y(), 0.5 * phi.z());
    return q.normalized();
  }
  const double half = 0.5 * theta;
  const Eigen::Vector3d axis = phi / theta;
  return Eigen::Quaterniond(std::cos(half), std::sin(half) * axis.x(), std::sin(half) * axis.y(),
                            std::sin(half) * axis.z());
}

Eigen::Vector3d so3Log(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  // q and -q are the same rotation; pick w >= 0 so the angle is in [0, pi].
  if (q.w() < 0) q.coeffs() *= -1.0;
  const Eigen::Vector3d v = q.vec();
  const double sin_half = v.norm();
  if (sin_half < kSmallAngle) return 2.0 * v / q.w();
  const double theta = 2.0 * std::atan2(sin_half, q.w());
  return theta * v / sin_half;
}

SE3::SE3(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation)
    : rotation_(rotation.normalized()), translation_(translation) {}

SE3::SE3(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation)
    : rotation_(Eigen::Quaterniond(rotation).normalized()), translation_(translation) {}

SE3 SE3::fromMatrix(const Eigen::Matrix4d& m) {
  return SE3(Eigen::Matrix3d(m.topLeftCorner<3, 3>()), Eigen::Vector3d(m.topRightCorner<3, 1>()));
}

SE3 SE3::exp(const Vector6d& xi) {
  const Eigen::Vector3d rho = xi.head<3>();
  const Eigen::Vector3d phi = xi.tail<3>();
  return SE3(so3Exp(phi), so3LeftJacobian(phi) * rho);
}

Vector6d SE3::log() const {
  const Eigen::Vector3d phi = so3Log(rotation_);
  Vector6d xi;
  xi.head<3>() = so3LeftJacobianInverse(phi) * translation_;
  xi.tail<3>() = phi;
  return xi;
}

SE3 SE3::fromTum(const std::array<double, 7>& v) {
  return SE3(Eigen::Quaterniond(v[6], v[3], v[4], v[5]), Eigen::Vector3d(v[0], v[1], v[2]));
}

std::array<double, 7> SE3::toTum() const {
  return {translation_.x(), translation_.y(), translation_.z(), rotation_.x(),
          rotation_.y(),    rotation_.z(),    rotation_.w()};
}

Eigen::Matrix4d SE3::matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation_.toRotationMatrix();
  m.topRightCorner<3, 1>() = translation_;
  return m;
}

Eigen::Matrix<double, 3, 4> SE3::matrix3x4() const {
  return matrix().topRows<3>();
}

SE3 SE3::inverse() const {
  const Eigen::Quaterniond r_inv = rotation_.conjugate();
  return SE3(r_inv, -(r_inv * translation_));
}

SE3 SE3::operator*(const SE3& other) const {
  return SE3(rotation_ * other.rotation_, rotation_ * other.translation_ + translation_);
}

Matrix6d SE3::adjoint() const {
  const Eigen::Matrix3d r = rotation_.toRotationMatrix();
  Matrix6d ad = Matrix6d::Zero();
  ad.topLeftCorner<3, 3>() = r;
  ad.topRightCorner<3, 3>() = skew(translation_) * r;
  ad.bottomRightCorner<3, 3>() = r;
  return ad;
}

double SE3::rotationAngle() const {
  return so3Log(rotation_).norm();
}

Sim3 Sim3::inverse() const {
  const Eigen::Quaterniond r_inv = rigid_.rotation().conjugate();
  const double s_inv = 1.0 / scale_;
  return Sim3(s_inv, SE3(r_inv, -s_inv * (r_inv * rigid_.translation())));
}

Sim3 Sim3::operator*(const Sim3& other) const {
  return Sim3(scale_ * other.scale_,
              SE3(rigid_.rotation() * other.rigid_.rotation(),
                  scale_ * (rigid_.rotation() * other.rigid_.translation()) + rigid_.translation()));
}

}  // namespace modslam
