// RPE on constructions with a known relative error, and the pairing rules (end of trajectory, tracking gaps,
// missing ground truth) stated in trajectory_evaluation.hpp.
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "services/evaluation/trajectory_evaluation.hpp"

namespace modslam {
namespace {

constexpr double kRate = 10.0;

SE3 groundTruthAt(double t) {
  const Eigen::Vector3d position(2.0 * std::sin(0.3 * t), 1.5 * std::sin(0.5 * t + 1.0), 0.3 * t);
  const Eigen::Vector3d rotation(0.4 * std::sin(0.2 * t), 0.6 * std::cos(0.15 * t), 0.1 * t);
  return SE3(so3Exp(rotation), position);
}

Trajectory sampled(double begin, double end) {
  Trajectory trajectory;
  for (int k = 0; begin + k / kRate <= end + 1e-9; ++k) {
    const double t = begin + k / kRate;
    trajectory.push_back({t, groundTruthAt(t)});
  }
  return trajectory;
}

// Every 1 s pair (k, k + 10) of the estimate moves by the true relative motion followed by a fixed error C:
// P_{k+10} = P_k (Q_k^-1 Q_{k+10}) C, so E = (Q_k^-1 Q_{k+10})^-1 (P_k^-1 P_{k+10}) = C for every pair.
TEST(EvaluationRpe, ConstantRelativeErrorPerSecondIsRecovered) {
  const Trajectory gt = sampled(0.0, 30.0);
  const double kAngle = 0.02;
  const Eigen::Vector3d kTranslation(0.03, -0.01, 0.02);
  const SE3 C(Eigen::Quaterniond(Eigen::AngleAxisd(kAngle, Eigen::Vector3d(1, -2, 0.5).normalized())),
              kTranslation);
  const std::size_t step = 10;
  Trajectory est(gt.begin(), gt.begin() + step);
  for (std::size_t k = step; k < gt.size(); ++k) {
    const SE3 gt_motion = gt[k - step].T_world_camera.inverse() * gt[k].T_world_camera;
    est.push_back({gt[k].stamp, est[k - step].T_world_camera * gt_motion * C});
  }

  const TrajectoryEvaluation e = evaluateTrajectory(gt, est, EvaluationOptions{});
  // 301 poses: pairs start at i = 0 .. 289; from i = 290 on, j is the last pose and the pair is dropped.
  EXPECT_EQ(e.rpe_translation_m.count, gt.size() - 11);
  EXPECT_NEAR(e.rpe_translation_m.rmse, kTranslation.norm(), 1e-9);
  EXPECT_NEAR(e.rpe_translation_m.min, kTranslation.norm(), 1e-9);
  EXPECT_NEAR(e.rpe_rotation_deg.rmse, kAngle * 180.0 / std::numbers::pi, 1e-7);
  EXPECT_NEAR(e.rpe_rotation_deg.min, kAngle * 180.0 / std::numbers::pi, 1e-7);
  for (const RelativeError& r : e.rpe_errors)
    EXPECT_NEAR(r.est_stamp_j - r.est_stamp_i, 1.0, 1e-9);

  // The construction tells the composition orders apart: the TUM script's (P_i^-1 P_j)(Q_i^-1 Q_j)^-1 gives a
  // translation error differing by far more than the tolerance above, so a swapped order cannot pass.
  const SE3 gt_motion = gt[100].T_world_camera.inverse() * gt[110].T_world_camera;
  const SE3 script_order = gt_motion * C * gt_motion.inverse();
  EXPECT_GT(std::abs(script_order.translation().norm() - kTranslation.norm()), 1e-4);
}

TEST(EvaluationRpe, ScalesEstimatedMotionBySim3Scale) {
  const Trajectory gt = sampled(0.0, 10.0);
  Trajectory est = gt;
  for (StampedPose& p : est)
    p.T_world_camera = SE3(p.T_world_camera.rotation(), 0.5 * p.T_world_camera.translation());
  const auto unscaled = relativePoseErrors(gt, est, EvaluationOptions{});
  const auto rescaled = relativePoseErrors(gt, est, EvaluationOptions{}, 2.0);
  ASSERT_FALSE(rescaled.empty());
  ASSERT_EQ(unscaled.size(), rescaled.size());
  for (std::size_t k = 0; k < rescaled.size(); ++k) {
    EXPECT_LT(rescaled[k].translation_m, 1e-9);
    EXPECT_GT(unscaled[k].translation_m, 0.05);
  }
}

// Estimate at 10 Hz over [0, 5] and [8, 15] (a 3 s tracking gap). Pairs with i in [0, 4.0] span 1 s;
// i in (4.0, 5.0) pair with 5.0, the nearest pose to t_i + 1; i = 5.0 would pair with itself and is dropped;
// i in [8, 13.9] span 1 s; from i = 14.0 on, j is the last pose and the pair is dropped: 41 + 9 + 60 pairs.
TEST(EvaluationRpe, PairingAtGapsEndsAndMissingGroundTruth) {
  Trajectory est = sampled(0.0, 5.0);
  const Trajectory after_gap = sampled(8.0, 15.0);
  est.insert(est.end(), after_gap.begin(), after_gap.end());
  const Trajectory gt = sampled(0.0, 15.0);

  const auto errors = relativePoseErrors(gt, est, EvaluationOptions{});
  EXPECT_EQ(errors.size(), 110u);
  for (const RelativeError& r : errors) {
    EXPECT_GT(r.est_stamp_j, r.est_stamp_i);
    EXPECT_LT(r.translation_m, 1e-9);
  }

  // Without ground truth over (10.0, 11.0), the 9 pairs starting and the 9 ending there are skipped.
  Trajectory gt_with_hole;
  for (const StampedPose& p : gt)
    if (p.stamp < 10.05 || p.stamp > 10.95) gt_with_hole.push_back(p);
  const auto with_hole = relativePoseErrors(gt_with_hole, est, EvaluationOptions{});
  EXPECT_EQ(with_hole.size(), 110u - 18u);
  for (const RelativeError& r : with_hole) {
    EXPECT_LE(std::abs(r.gt_stamp_i - r.est_stamp_i), 0.02);
    EXPECT_LE(std::abs(r.gt_stamp_j - r.est_stamp_j), 0.02);
  }
}

TEST(EvaluationRpe, EstimateShorterThanDeltaHasNoPairs) {
  const Trajectory gt = sampled(0.0, 0.5);
  const TrajectoryEvaluation e = evaluateTrajectory(gt, gt, EvaluationOptions{});
  EXPECT_EQ(e.rpe_translation_m.count, 0u);
  EXPECT_TRUE(std::isnan(e.rpe_translation_m.rmse));
  EXPECT_TRUE(toJson(e)["rpe_trans_rmse_m"].is_null());
  EXPECT_LT(e.ate_m.rmse, 1e-9);
}

}  // namespace
}  // namespace modslam
