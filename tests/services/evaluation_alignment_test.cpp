// ATE and its alignment on constructions with a known answer: a rigidly moved copy, a scaled copy, and noise
// whose effect on the RMSE is known exactly (or to a stated statistical tolerance).
#include <cmath>
#include <numbers>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "services/evaluation/trajectory_evaluation.hpp"

namespace modslam {
namespace {

// A smooth path that spreads in all three axes, rotating as it goes, so the alignment is well determined.
Trajectory lissajousTrajectory(std::size_t count, double rate_hz) {
  Trajectory trajectory;
  for (std::size_t k = 0; k < count; ++k) {
    const double t = static_cast<double>(k) / rate_hz;
    const Eigen::Vector3d position(2.0 * std::sin(0.3 * t), 1.5 * std::sin(0.5 * t + 1.0),
                                   0.5 * std::sin(0.7 * t));
    const Eigen::Vector3d rotation(0.3 * std::sin(0.2 * t), 0.5 * std::cos(0.15 * t), 0.04 * t);
    trajectory.push_back({t, SE3(so3Exp(rotation), position)});
  }
  return trajectory;
}

SE3 randomPose(std::mt19937& rng) {
  std::uniform_real_distribution<double> angle(-1.0, 1.0);
  std::uniform_real_distribution<double> offset(-5.0, 5.0);
  const Eigen::Vector3d phi = Eigen::Vector3d(angle(rng), angle(rng), angle(rng)).normalized() * 2.5;
  return SE3(so3Exp(phi), Eigen::Vector3d(offset(rng), offset(rng), offset(rng)));
}

Eigen::Vector3d randomUnitVector(std::mt19937& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  return Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
}

TEST(EvaluationAlignment, RigidlyMovedCopyHasZeroAteAndInverseAlignment) {
  std::mt19937 rng(7);
  const Trajectory gt = lissajousTrajectory(300, 10.0);
  const SE3 T_other_world = randomPose(rng);
  Trajectory est;
  for (const StampedPose& p : gt)
    est.push_back({p.stamp, T_other_world * p.T_world_camera});

  const TrajectoryEvaluation e = evaluateTrajectory(gt, est, EvaluationOptions{});
  EXPECT_EQ(e.matched_poses, 300u);
  EXPECT_LT(e.ate_m.rmse, 1e-9);
  EXPECT_LT(e.ate_m.max, 1e-9);
  EXPECT_DOUBLE_EQ(e.alignment.scale, 1.0);
  const SE3 should_be_identity = e.alignment.T_gt_est * T_other_world;
  EXPECT_LT(should_be_identity.rotationAngle(), 1e-9);
  EXPECT_LT(should_be_identity.translation().norm(), 1e-9);
  // Relative motions do not see a change of world frame.
  EXPECT_LT(e.rpe_translation_m.max, 1e-9);
  EXPECT_LT(e.rpe_rotation_deg.max, 1e-7);
}

TEST(EvaluationAlignment, Sim3RecoversKnownScale) {
  std::mt19937 rng(11);
  const Trajectory gt = lissajousTrajectory(200, 10.0);
  const Sim3 S_other_world(2.5, randomPose(rng));
  Trajectory est;
  for (const StampedPose& p : gt) {
    const SE3& T = p.T_world_camera;
    est.push_back({p.stamp, SE3(S_other_world.rotation() * T.rotation(), S_other_world * T.translation())});
  }

  EvaluationOptions sim3;
  sim3.align_sim3 = true;
  const TrajectoryEvaluation e = evaluateTrajectory(gt, est, sim3);
  EXPECT_NEAR(e.alignment.scale, 1.0 / 2.5, 1e-9);
  EXPECT_LT(e.ate_m.rmse, 1e-9);
  const Sim3 should_be_identity = Sim3(e.alignment.scale, e.alignment.T_gt_est) * S_other_world;
  EXPECT_NEAR(should_be_identity.scale(), 1.0, 1e-9);
  EXPECT_LT(should_be_identity.rigid().rotationAngle(), 1e-9);
  EXPECT_LT(should_be_identity.translation().norm(), 1e-9);
  // The estimated relative translations are rescaled, so a scaled copy has no relative error either.
  EXPECT_LT(e.rpe_translation_m.max, 1e-9);

  // A rigid alignment cannot absorb the scale.
  EXPECT_GT(evaluateTrajectory(gt, est, EvaluationOptions{}).ate_m.rmse, 0.5);
}

// The loop is flown twice; each pose of the first lap is offset by r*u (u a random unit vector) and the pose
// at the same place on the second lap by -r*u. The offsets then sum to zero and are uncorrelated with the
// positions (sum (p - mean) d^T = 0), so the cross-covariance is the positions' own, symmetric positive
// definite: the optimal alignment is exactly the identity and every residual is exactly r.
TEST(EvaluationAlignment, BalancedOffsetsOfKnownLengthGiveExactlyThatAte) {
  constexpr std::size_t kPerLap = 400;
  constexpr double kRadius = 0.037;
  std::mt19937 rng(3);
  Trajectory gt;
  Trajectory est;
  std::vector<Eigen::Vector3d> offsets;
  for (std::size_t k = 0; k < 2 * kPerLap; ++k) {
    const double theta = 2.0 * std::numbers::pi * static_cast<double>(k % kPerLap) / kPerLap;
    const Eigen::Vector3d p(3.0 * std::cos(theta), 2.0 * std::sin(theta), 0.5 * std::sin(2.0 * theta));
    if (k < kPerLap) offsets.push_back(kRadius * randomUnitVector(rng));
    const Eigen::Vector3d d = k < kPerLap ? offsets[k] : -offsets[k - kPerLap];
    const double stamp = 0.05 * static_cast<double>(k);
    gt.push_back({stamp, SE3(Eigen::Quaterniond::Identity(), p)});
    est.push_back({stamp, SE3(Eigen::Quaterniond::Identity(), p + d)});
  }

  const TrajectoryEvaluation e = evaluateTrajectory(gt, est, EvaluationOptions{});
  EXPECT_EQ(e.matched_poses, 2 * kPerLap);
  EXPECT_NEAR(e.ate_m.rmse, kRadius, 1e-9 * kRadius);
  EXPECT_NEAR(e.ate_m.mean, kRadius, 1e-9 * kRadius);
  EXPECT_NEAR(e.ate_m.median, kRadius, 1e-9 * kRadius);
  EXPECT_NEAR(e.ate_m.max, kRadius, 1e-9 * kRadius);
  EXPECT_LT(e.alignment.T_gt_est.rotationAngle(), 1e-12);
  EXPECT_LT(e.alignment.T_gt_est.translation().norm(), 1e-12);
}

// Isotropic Gaussian position noise sigma per axis over N poses: the alignment's 6 degrees of freedom absorb
// on average 6 sigma^2 of the 3N sigma^2 total, so E[RMSE^2] = sigma^2 (3 - 6/N). The sample RMSE has a
// relative standard deviation of 0.5 * sqrt(2 / (3N)) = 0.18% for N = 50000 (|d|^2 / sigma^2 is chi-square
// with 3 degrees of freedom), so 1% is more than five standard deviations.
TEST(EvaluationAlignment, GaussianNoiseGivesExpectedAte) {
  constexpr std::size_t kPoses = 50000;
  constexpr double kSigma = 0.01;
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, kSigma);
  const Trajectory gt = lissajousTrajectory(kPoses, 100.0);
  Trajectory est = gt;
  for (StampedPose& p : est) {
    const SE3& T = p.T_world_camera;
    p.T_world_camera =
        SE3(T.rotation(), T.translation() + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  }

  const TrajectoryEvaluation e = evaluateTrajectory(gt, est, EvaluationOptions{});
  EXPECT_EQ(e.matched_poses, kPoses);
  const double expected = kSigma * std::sqrt(3.0 - 6.0 / static_cast<double>(kPoses));
  EXPECT_NEAR(e.ate_m.rmse, expected, 0.01 * expected);
}

TEST(EvaluationAlignment, FewerThanThreeMatchesThrowsWithTheCount) {
  const Trajectory gt = lissajousTrajectory(100, 10.0);
  Trajectory est(gt.begin(), gt.begin() + 2);
  try {
    evaluateTrajectory(gt, est, EvaluationOptions{});
    FAIL() << "expected EvaluationError";
  } catch (const EvaluationError& error) {
    EXPECT_NE(std::string(error.what()).find("only 2 poses matched"), std::string::npos) << error.what();
  }

  // The right poses on a clock 0.05 s off, halfway between the 10 Hz ground-truth stamps: nothing matches.
  Trajectory shifted = gt;
  for (StampedPose& p : shifted)
    p.stamp += 0.05;
  EXPECT_THROW(evaluateTrajectory(gt, shifted, EvaluationOptions{}), EvaluationError);
}

TEST(EvaluationAlignment, UmeyamaRejectsDegenerateInput) {
  const std::vector<Eigen::Vector3d> two(2, Eigen::Vector3d::Zero());
  EXPECT_THROW(alignUmeyama(two, two, false), EvaluationError);
  const std::vector<Eigen::Vector3d> same_point(5, Eigen::Vector3d(1, 2, 3));
  const std::vector<Eigen::Vector3d> spread = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}};
  EXPECT_THROW(alignUmeyama(same_point, spread, true), EvaluationError);
  EXPECT_THROW(alignUmeyama(spread, two, false), EvaluationError);
}

}  // namespace
}  // namespace modslam
