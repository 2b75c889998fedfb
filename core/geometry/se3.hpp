// Rigid and similarity transforms on Eigen, with the exponential/logarithm maps the optimisers need.
//
// Convention used everywhere in modslam: a pose `T_a_b` maps points expressed in frame b into frame a
// (p_a = T_a_b * p_b). A camera pose stored on a Sample is T_world_camera (camera-to-world), the same as
// TUM trajectory files. Tangent vectors are ordered [rho (translation part), phi (rotation part)].
#pragma once

#include <array>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace modslam {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

// Rotation exponential (Rodrigues) and logarithm, robust near zero and near pi.
Eigen::Quaterniond so3Exp(const Eigen::Vector3d& phi);
Eigen::Vector3d so3Log(const Eigen::Quaterniond& q);
Eigen::Matrix3d skew(const Eigen::Vector3d& v);

class SE3 {
 public:
  SE3() : rotation_(Eigen::Quaterniond::Identity()), translation_(Eigen::Vector3d::Zero()) {}
  SE3(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation);
  SE3(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation);

  static SE3 identity() { return SE3(); }
  static SE3 fromMatrix(const Eigen::Matrix4d& m);
  static SE3 exp(const Vector6d& xi);
  // TUM order: tx ty tz qx qy qz qw. The quaternion is normalised; a zero quaternion is rejected by callers.
  static SE3 fromTum(const std::array<double, 7>& v);

  Vector6d log() const;
  std::array<double, 7> toTum() const;
  Eigen::Matrix4d matrix() const;
  Eigen::Matrix<double, 3, 4> matrix3x4() const;

  const Eigen::Quaterniond& rotation() const { return rotation_; }
  Eigen::Matrix3d rotationMatrix() const { return rotation_.toRotationMatrix(); }
  const Eigen::Vector3d& translation() const { return translation_; }

  SE3 inverse() const;
  SE3 operator*(const SE3& other) const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return rotation_ * p + translation_; }

  // Adjoint maps a tangent vector at identity through this pose: T * exp(xi) * T^-1 = exp(Ad_T * xi).
  Matrix6d adjoint() const;

  // Angle of the rotation in radians, in [0, pi].
  double rotationAngle() const;

 private:
  Eigen::Quaterniond rotation_;
  Eigen::Vector3d translation_;
};

// A similarity transform p_a = s * R * p_b + t (monocular maps and Sim(3) loop corrections).
class Sim3 {
 public:
  Sim3() = default;
  Sim3(double scale, const SE3& rigid) : scale_(scale), rigid_(rigid) {}

  double scale() const { return scale_; }
  const Eigen::Quaterniond& rotation() const { return rigid_.rotation(); }
  const Eigen::Vector3d& translation() const { return rigid_.translation(); }
  // The rotation and translation as a rigid transform (scale dropped).
  const SE3& rigid() const { return rigid_; }

  Sim3 inverse() const;
  Sim3 operator*(const Sim3& other) const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const {
    return scale_ * (rigid_.rotation() * p) + rigid_.translation();
  }

 private:
  double scale_ = 1.0;
  SE3 rigid_;
};

// A pose with its uncertainty: 6x6 covariance over the tangent [rho, phi] of a right perturbation
// T * exp(delta). An unknown covariance is stated explicitly rather than left as zeros.
struct PoseWithCovariance {
  SE3 pose;
  Matrix6d covariance = Matrix6d::Identity();
  bool covariance_known = false;
};

}  // namespace modslam
