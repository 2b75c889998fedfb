// Ceres manifold for a camera pose T_camera_world stored as 7 numbers [qx qy qz qw tx ty tz], with the 6-dof
// left perturbation of core/geometry/se3.hpp (xi = [rho, phi], T <- exp(xi) * T) as its tangent space.
// Shared by the pose-only optimiser and local bundle adjustment. Their cost functions write
// d(residual)/d(xi) analytically into the first six columns of the 7-column "ambient" Jacobian (much cheaper
// than autodiff through a quaternion), so the plus-Jacobian Ceres chains them with is [I6; 0] and chaining
// it is a column copy.
#pragma once

#include <algorithm>

#include <ceres/manifold.h>

#include "core/geometry/se3.hpp"

namespace modslam {

class LeftSe3Manifold final : public ceres::Manifold {
 public:
  static constexpr int kAmbientSize = 7;
  static constexpr int kTangentSize = 6;
  using Tangent = Eigen::Matrix<double, kTangentSize, 1>;

  int AmbientSize() const override { return kAmbientSize; }
  int TangentSize() const override { return kTangentSize; }

  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override {
    toArray(SE3::exp(Eigen::Map<const Tangent>(delta)) * fromArray(x), x_plus_delta);
    return true;
  }
  bool PlusJacobian(const double*, double* jacobian) const override {
    Eigen::Map<Eigen::Matrix<double, kAmbientSize, kTangentSize, Eigen::RowMajor>> j(jacobian);
    j.setZero();
    j.topRows<kTangentSize>().setIdentity();
    return true;
  }
  bool RightMultiplyByPlusJacobian(const double*, const int num_rows, const double* ambient_matrix,
                                   double* tangent_matrix) const override {
    for (int row = 0; row < num_rows; ++row)
      std::copy_n(ambient_matrix + row * kAmbientSize, kTangentSize, tangent_matrix + row * kTangentSize);
    return true;
  }
  bool Minus(const double* y, const double* x, double* y_minus_x) const override {
    Eigen::Map<Tangent> out(y_minus_x);
    out = (fromArray(y) * fromArray(x).inverse()).log();
    return true;
  }
  bool MinusJacobian(const double*, double* jacobian) const override {
    Eigen::Map<Eigen::Matrix<double, kTangentSize, kAmbientSize, Eigen::RowMajor>> j(jacobian);
    j.setZero();
    j.leftCols<kTangentSize>().setIdentity();
    return true;
  }

  static SE3 fromArray(const double* x) {
    return SE3(Eigen::Quaterniond(x[3], x[0], x[1], x[2]), Eigen::Vector3d(x[4], x[5], x[6]));
  }
  static void toArray(const SE3& pose, double* x) {
    const auto& q = pose.rotation();
    const auto& t = pose.translation();
    x[0] = q.x(), x[1] = q.y(), x[2] = q.z(), x[3] = q.w();
    x[4] = t.x(), x[5] = t.y(), x[6] = t.z();
  }
};

}  // namespace modslam
