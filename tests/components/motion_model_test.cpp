#include "components/tracking/motion_model.hpp"

#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace modslam {
namespace {

constexpr double kTolerance = 1e-9;

double difference(const SE3& a, const SE3& b) {
  return (a.matrix() - b.matrix()).cwiseAbs().maxCoeff();
}

MotionPredictionInput twoPoses(const SE3& before, double t_before, const SE3& last, double t_last,
                               double stamp) {
  MotionPredictionInput in;
  in.before_previous = StampedPose{t_before, before};
  in.previous = StampedPose{t_last, last};
  in.stamp = stamp;
  return in;
}

// Inter-frame steps with rotations from almost none to large, expressed in the previous camera frame.
std::vector<SE3> steps() {
  return {
      SE3(so3Exp(Eigen::Vector3d(0.0, 0.0, 0.0)), Eigen::Vector3d(0.03, -0.01, 0.05)),
      SE3(so3Exp(Eigen::Vector3d(0.01, -0.02, 0.005)), Eigen::Vector3d(0.02, 0.0, -0.04)),
      SE3(so3Exp(Eigen::Vector3d(-0.2, 0.3, 0.1)), Eigen::Vector3d(-0.1, 0.2, 0.3)),
      SE3(so3Exp(Eigen::Vector3d(0.0, 1.2, -0.4)), Eigen::Vector3d(0.5, -0.3, 0.0)),
  };
}

const SE3 kStart(so3Exp(Eigen::Vector3d(0.3, -0.7, 1.1)), Eigen::Vector3d(1.5, -2.0, 0.7));

TEST(MotionModel, ConstantVelocityReproducesTheNextPose) {
  MotionModel model;
  for (const SE3& step : steps()) {
    // Three frames 1/30 s apart moving by the same step: the third is predicted from the first two.
    const SE3 t0 = kStart;
    const SE3 t1 = t0 * step;
    const SE3 t2 = t1 * step;
    const auto estimate = model.estimate(twoPoses(t0, 10.0, t1, 10.0 + 1.0 / 30, 10.0 + 2.0 / 30));
    ASSERT_TRUE(estimate.valid) << estimate.failure_reason;
    EXPECT_LT(difference(estimate.T_world_camera.pose, t2), kTolerance);
    EXPECT_TRUE(estimate.failure_reason.empty());
  }
}

TEST(MotionModel, DoubledGapDoublesTheMotion) {
  MotionModel model;
  for (const SE3& step : steps()) {
    const SE3 t0 = kStart;
    const SE3 t1 = t0 * step;
    // A dropped frame: twice the time step, twice the step (exp(2 xi) = exp(xi) exp(xi)).
    const auto doubled = model.estimate(twoPoses(t0, 0.0, t1, 0.1, 0.3));
    ASSERT_TRUE(doubled.valid) << doubled.failure_reason;
    EXPECT_LT(difference(doubled.T_world_camera.pose, t1 * step * step), kTolerance);

    // Half the time step: half the twist, which applied twice gives the step again.
    const auto half = model.estimate(twoPoses(t0, 0.0, t1, 0.1, 0.15));
    ASSERT_TRUE(half.valid);
    const SE3 half_step = t1.inverse() * half.T_world_camera.pose;
    EXPECT_LT(difference(half_step * half_step, step), kTolerance);
    EXPECT_NEAR(half_step.rotationAngle(), 0.5 * step.rotationAngle(), kTolerance);

    // The same time step as before: no motion is dropped or added.
    const auto same = model.estimate(twoPoses(t0, 0.0, t1, 0.1, 0.2));
    EXPECT_LT(difference(same.T_world_camera.pose, t1 * step), kTolerance);
  }
}

TEST(MotionModel, NoPreviousPoseIsInvalidWithAReason) {
  MotionModel model;
  MotionPredictionInput in;
  in.stamp = 5.0;
  auto estimate = model.estimate(in);
  EXPECT_FALSE(estimate.valid);
  EXPECT_FALSE(estimate.failure_reason.empty());

  // A pose two frames back alone is not enough either.
  in.before_previous = StampedPose{4.9, kStart};
  estimate = model.estimate(in);
  EXPECT_FALSE(estimate.valid);
  EXPECT_FALSE(estimate.failure_reason.empty());
}

TEST(MotionModel, GapBeyondMaxGapIsInvalid) {
  MotionModel model(0.5);
  const SE3 t1 = kStart * steps()[2];
  auto estimate = model.estimate(twoPoses(kStart, 1.0, t1, 1.1, 1.65));
  EXPECT_FALSE(estimate.valid);
  EXPECT_NE(estimate.failure_reason.find("gap"), std::string::npos) << estimate.failure_reason;

  // Within the gap, and exactly at it, there is a prediction.
  EXPECT_TRUE(model.estimate(twoPoses(kStart, 1.0, t1, 1.1, 1.5)).valid);
  EXPECT_TRUE(model.estimate(twoPoses(kStart, 0.9, t1, 1.0, 1.5)).valid);

  // A stamp before the last pose is no prediction either.
  estimate = model.estimate(twoPoses(kStart, 1.0, t1, 1.1, 1.05));
  EXPECT_FALSE(estimate.valid);
  EXPECT_FALSE(estimate.failure_reason.empty());

  // Only one previous pose but too old: invalid as well.
  MotionPredictionInput single;
  single.previous = StampedPose{1.0, kStart};
  single.stamp = 2.0;
  EXPECT_FALSE(model.estimate(single).valid);
}

TEST(MotionModel, OnlyOnePreviousPoseGivesNoPrediction) {
  MotionModel model;
  MotionPredictionInput in;
  in.previous = StampedPose{3.0, kStart};
  in.stamp = 3.5;
  const auto estimate = model.estimate(in);
  EXPECT_FALSE(estimate.valid);
  EXPECT_EQ(estimate.failure_reason, "no velocity yet (one previous pose)");

  // Two previous poses with the same stamp give no velocity either.
  const auto same_stamp = model.estimate(twoPoses(kStart * steps()[3], 3.0, kStart, 3.0, 3.5));
  EXPECT_FALSE(same_stamp.valid);
}

TEST(MotionModel, ParametersAreReadAndBadValuesRejectedNamingTheKey) {
  for (const char* yaml : {"{max_gap_s: 0}", "{max_gap_s: -1.5}"}) {
    Parameters parameters(YAML::Load(yaml), "tracking.motion_model");
    try {
      MotionModel model(parameters);
      ADD_FAILURE() << yaml << " was accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("tracking.motion_model.max_gap_s"), std::string::npos) << e.what();
    }
  }
  Parameters parameters(YAML::Load("{max_gap_s: 0.2}"), "tracking.motion_model");
  MotionModel model(parameters);
  parameters.finish();
  const SE3 t1 = kStart * steps()[1];
  EXPECT_TRUE(model.estimate(twoPoses(kStart, 0.0, t1, 0.1, 0.25)).valid);
  EXPECT_FALSE(model.estimate(twoPoses(kStart, 0.0, t1, 0.1, 0.35)).valid);
}

}  // namespace
}  // namespace modslam
