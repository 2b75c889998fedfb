#include "core/geometry/se3.hpp"

#include <random>

#include <gtest/gtest.h>

namespace modslam {
namespace {

Vector6d randomTangent(std::mt19937& rng, double translation_scale, double rotation_scale) {
  std::normal_distribution<double> n(0.0, 1.0);
  Vector6d xi;
  for (int i = 0; i < 3; ++i)
    xi(i) = translation_scale * n(rng);
  for (int i = 3; i < 6; ++i)
    xi(i) = rotation_scale * n(rng);
  return xi;
}

TEST(SE3, ExpLogRoundTrip) {
  std::mt19937 rng(7);
  for (int i = 0; i < 1000; ++i) {
    const Vector6d xi = randomTangent(rng, 2.0, 0.8);
    if (xi.tail<3>().norm() >= M_PI)
      continue;  // log is only the inverse of exp inside the injectivity radius
    const Vector6d back = SE3::exp(xi).log();
    EXPECT_LT((back - xi).norm(), 1e-9) << "sample " << i;
  }
}

TEST(SE3, ExpLogNearIdentityAndNearPi) {
  Vector6d tiny;
  tiny << 1e-3, -2e-3, 5e-4, 1e-9, -2e-9, 3e-9;
  EXPECT_LT((SE3::exp(tiny).log() - tiny).norm(), 1e-12);
  Vector6d near_pi;
  near_pi << 0.3, 0.1, -0.2, 0.0, 0.0, M_PI - 1e-6;
  EXPECT_LT((SE3::exp(near_pi).log() - near_pi).norm(), 1e-6);
}

TEST(SE3, ExpMatchesMatrixExponentialOfTwist) {
  Vector6d xi;
  xi << 0.4, -0.3, 1.2, 0.2, -0.5, 0.7;
  // Reference: integrate the twist with many small steps (exp(xi) = lim (I + xi^/n)^n).
  Eigen::Matrix4d twist = Eigen::Matrix4d::Zero();
  twist.topLeftCorner<3, 3>() = skew(xi.tail<3>());
  twist.topRightCorner<3, 1>() = xi.head<3>();
  Eigen::Matrix4d step = Eigen::Matrix4d::Identity() + twist / 1048576.0;
  Eigen::Matrix4d reference = step;
  for (int i = 0; i < 20; ++i)
    reference = reference * reference;
  EXPECT_LT((SE3::exp(xi).matrix() - reference).norm(), 1e-5);
}

TEST(SE3, ComposeInverseAndActOnPoints) {
  std::mt19937 rng(11);
  const SE3 a = SE3::exp(randomTangent(rng, 1.0, 0.5));
  const SE3 b = SE3::exp(randomTangent(rng, 1.0, 0.5));
  const Eigen::Vector3d p(0.3, -1.2, 2.5);
  EXPECT_LT(((a * b) * p - a * (b * p)).norm(), 1e-12);
  EXPECT_LT(((a * a.inverse()).log()).norm(), 1e-12);
  EXPECT_LT(((a * b).matrix() - a.matrix() * b.matrix()).norm(), 1e-12);
}

TEST(SE3, AdjointMovesTangentVectors) {
  std::mt19937 rng(3);
  const SE3 t = SE3::exp(randomTangent(rng, 1.0, 0.6));
  const Vector6d xi = randomTangent(rng, 0.1, 0.1);
  const SE3 lhs = t * SE3::exp(xi) * t.inverse();
  const SE3 rhs = SE3::exp(t.adjoint() * xi);
  EXPECT_LT((lhs.matrix() - rhs.matrix()).norm(), 1e-10);
}

TEST(SE3, TumRoundTripAndQuaternionOrder) {
  // 90 degrees about z: qx qy qz qw = 0 0 sin45 cos45.
  const SE3 t = SE3::fromTum({1, 2, 3, 0, 0, std::sqrt(0.5), std::sqrt(0.5)});
  EXPECT_LT((t * Eigen::Vector3d(1, 0, 0) - Eigen::Vector3d(1, 3, 3)).norm(), 1e-12);
  const auto v = t.toTum();
  const SE3 back = SE3::fromTum(v);
  EXPECT_LT((back.matrix() - t.matrix()).norm(), 1e-12);
  EXPECT_NEAR(t.rotationAngle(), M_PI / 2, 1e-12);
}

TEST(Sim3, ComposeAndInverse) {
  const Sim3 s(2.0, SE3::exp((Vector6d() << 1, 2, 3, 0.1, 0.2, 0.3).finished()));
  const Sim3 r(0.5, SE3::exp((Vector6d() << -1, 0, 2, -0.3, 0.1, 0.0).finished()));
  const Eigen::Vector3d p(0.5, -0.25, 4.0);
  EXPECT_LT(((s * r) * p - s * (r * p)).norm(), 1e-12);
  EXPECT_LT((s.inverse() * (s * p) - p).norm(), 1e-12);
  EXPECT_NEAR((s * s.inverse()).scale(), 1.0, 1e-15);
}

}  // namespace
}  // namespace modslam
