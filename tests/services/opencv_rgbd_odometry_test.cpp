// The OpenCV RGB-D odometry baseline on the synthetic loop: the direction of OpenCV's Rt checked against
// ground truth, each kind's chained trajectory accurate over 40 frames with one timing per frame, the
// unregistered-depth paths (registration for kRgbd, the depth camera's frame for the ICP kinds) equal to
// the registered ones when the depth camera is the colour camera, and a stereo dataset refused.
#include "services/baselines/opencv_rgbd_odometry.hpp"

#include <memory>
#include <ostream>
#include <stdexcept>
#include <string>
#include <variant>

#include <gtest/gtest.h>

#include "services/evaluation/trajectory_evaluation.hpp"
#include "tests/support/synthetic_sequences.hpp"

namespace modslam {
namespace {

constexpr OdometryBaselineKind kKinds[] = {OdometryBaselineKind::kRgbd, OdometryBaselineKind::kIcp,
                                           OdometryBaselineKind::kFastIcp};

// The 45-frame prefix other service tests use, so the sequence is rendered once per build tree.
std::unique_ptr<Dataset> loopPrefix() {
  return openDataset(testing::cachedSyntheticSequence("loop", 600, false, 1.0, 45));
}

RgbdFrame rgbdFrame(const Dataset& dataset, std::size_t index) {
  return std::get<RgbdFrame>(dataset.load(index));
}

TEST(OpenCvRgbdOdometry, NamesEachKind) {
  EXPECT_EQ(odometryBaselineName(OdometryBaselineKind::kRgbd), "opencv_rgbd_odometry");
  EXPECT_EQ(odometryBaselineName(OdometryBaselineKind::kIcp), "opencv_icp_odometry");
  EXPECT_EQ(odometryBaselineName(OdometryBaselineKind::kFastIcp), "opencv_fast_icp_odometry");
}

// OpenCV documents p_dst = Rt p_src for compute(src, dst); the baseline turns that into T_previous_current.
// Frames 0 and 2 of the loop are 2.3 cm and 1.2 degrees apart (4 frames apart RgbdOdometry no longer
// converges, and ICPOdometry slides along the camera's y axis, which the room's walls leave unconstrained,
// from 3 frames on): the estimate must match the true motion and not its inverse.
TEST(OpenCvRgbdOdometry, MotionHasTheDirectionOfTheGroundTruth) {
  const auto dataset = loopPrefix();
  const Trajectory& truth = dataset->groundTruth();
  const SE3 T_0_2 = truth[0].T_world_camera.inverse() * truth[2].T_world_camera;
  ASSERT_GT(T_0_2.translation().norm(), 0.02);
  for (const OdometryBaselineKind kind : kKinds) {
    SCOPED_TRACE(odometryBaselineName(kind));
    OpenCvRgbdOdometry odometry(std::get<RgbdCamera>(dataset->calibration()), kind);
    const auto first = odometry.track(rgbdFrame(*dataset, 0));
    EXPECT_TRUE(first.first);
    EXPECT_FALSE(first.estimated);
    const auto step = odometry.track(rgbdFrame(*dataset, 2));
    ASSERT_TRUE(step.estimated);
    EXPECT_FALSE(step.first);
    const Eigen::Vector3d& t = T_0_2.translation();
    const Eigen::Vector3d& estimated = step.T_previous_current.translation();
    const SE3 error = T_0_2.inverse() * step.T_previous_current;
    EXPECT_LT(error.translation().norm(), 0.5 * t.norm());
    EXPECT_GT(estimated.dot(t), 0.9 * estimated.norm() * t.norm());
    EXPECT_LT(error.rotationAngle(), 0.25 * T_0_2.rotationAngle());
    const SE3 inverse_error = T_0_2 * step.T_previous_current;  // what reading Rt the other way would leave
    EXPECT_GT(inverse_error.translation().norm(), 1.5 * t.norm());
    EXPECT_GT(inverse_error.rotationAngle(), 1.5 * T_0_2.rotationAngle());
  }
}

// 40 frames chained, one kind per test case. ATE bounds are about 4x what each kind measured (0.67 cm,
// 4.2 cm and 17.9 cm): the ICP kinds drift along the camera's y axis, which the room's walls leave nearly
// unconstrained for geometry alone (FastICPOdometry by about 1 cm per frame), while RgbdOdometry has the
// texture too.
struct TrackingCase {
  OdometryBaselineKind kind;
  double max_ate_m;
};

void PrintTo(const TrackingCase& c, std::ostream* os) {
  *os << odometryBaselineName(c.kind) << ", ATE < " << c.max_ate_m << " m";
}

class OpenCvRgbdOdometryTracking : public ::testing::TestWithParam<TrackingCase> {};

TEST_P(OpenCvRgbdOdometryTracking, TracksTheLoopPrefix) {
  const auto dataset = loopPrefix();
  constexpr std::size_t kFrames = 40;
  const TrackingCase c = GetParam();
  const OdometryBaselineRun run = runOdometryBaseline(*dataset, c.kind, kFrames);
  EXPECT_EQ(run.kind, c.kind);
  EXPECT_EQ(run.frames, kFrames);
  EXPECT_EQ(run.failures, 0u);
  EXPECT_EQ(run.trajectory.size(), run.frames - run.failures);
  EXPECT_EQ(run.frame_ms.size(), run.frames);
  for (const double ms : run.frame_ms)
    EXPECT_GT(ms, 0.0);
  EXPECT_GT(run.cpu_seconds, 0.0);
  ASSERT_FALSE(run.trajectory.empty());
  EXPECT_DOUBLE_EQ(run.trajectory.front().stamp, dataset->stamp(0));
  EXPECT_TRUE(run.trajectory.front().T_world_camera.translation().isZero());
  EXPECT_EQ(run.trajectory.front().T_world_camera.rotationAngle(), 0.0);
  const auto evaluation = evaluateTrajectory(dataset->groundTruth(), run.trajectory, EvaluationOptions{});
  EXPECT_EQ(evaluation.matched_poses, run.trajectory.size());
  EXPECT_LT(evaluation.ate_m.rmse, c.max_ate_m) << "ATE RMSE " << evaluation.ate_m.rmse << " m";
}

INSTANTIATE_TEST_SUITE_P(Kinds, OpenCvRgbdOdometryTracking,
                         ::testing::Values(TrackingCase{OdometryBaselineKind::kRgbd, 0.03},
                                           TrackingCase{OdometryBaselineKind::kIcp, 0.15},
                                           TrackingCase{OdometryBaselineKind::kFastIcp, 0.7}),
                         [](const ::testing::TestParamInfo<TrackingCase>& info) {
                           return odometryBaselineName(info.param.kind);
                         });

// A depth camera equal to the colour camera, declared unregistered: registerDepth must put every depth pixel
// back where it was (it rounds to the nearest pixel), and the ICP kinds' conjugation must be identity.
TEST(OpenCvRgbdOdometry, UnregisteredDepthPathsMatchTheRegisteredOnesForACoincidentDepthCamera) {
  const auto dataset = loopPrefix();
  const RgbdCamera registered = std::get<RgbdCamera>(dataset->calibration());
  RgbdCamera unregistered = registered;
  unregistered.unregistered_depth = DepthSensor{registered.camera, SE3()};
  for (const OdometryBaselineKind kind : kKinds) {
    SCOPED_TRACE(odometryBaselineName(kind));
    OpenCvRgbdOdometry a(registered, kind);
    OpenCvRgbdOdometry b(unregistered, kind);
    a.track(rgbdFrame(*dataset, 0));
    b.track(rgbdFrame(*dataset, 0));
    const auto step_a = a.track(rgbdFrame(*dataset, 2));
    const auto step_b = b.track(rgbdFrame(*dataset, 2));
    ASSERT_TRUE(step_a.estimated);
    ASSERT_TRUE(step_b.estimated);
    const SE3 difference = step_a.T_previous_current.inverse() * step_b.T_previous_current;
    EXPECT_LT(difference.translation().norm(), 1e-6);
    EXPECT_LT(difference.rotationAngle(), 1e-6);
  }
}

// Frames 1 and 2 without depth: no estimate for them nor for frame 3 (compared with frame 2), and the
// chain resumes at frame 4. Nothing throws.
TEST(OpenCvRgbdOdometry, FramesWithoutDepthFailWithoutThrowing) {
  const auto dataset = loopPrefix();
  for (const OdometryBaselineKind kind : kKinds) {
    SCOPED_TRACE(odometryBaselineName(kind));
    OpenCvRgbdOdometry odometry(std::get<RgbdCamera>(dataset->calibration()), kind);
    for (std::size_t i = 0; i < 5; ++i) {
      RgbdFrame frame = rgbdFrame(*dataset, i);
      if (i == 1 || i == 2) frame.depth.setTo(cv::Scalar::all(0));
      OpenCvRgbdOdometry::Step step;
      ASSERT_NO_THROW(step = odometry.track(frame)) << "frame " << i;
      EXPECT_EQ(step.estimated, i == 4) << "frame " << i;
      if (!step.estimated) {
        EXPECT_TRUE(step.T_previous_current.translation().isZero());
      }
    }
  }
}

TEST(OpenCvRgbdOdometry, StereoDatasetIsRefused) {
  const auto dataset = openDataset(testing::cachedSyntheticSequence("loop", 600, true, 1.0, 8));
  for (const OdometryBaselineKind kind : kKinds) {
    try {
      runOdometryBaseline(*dataset, kind, 3);
      ADD_FAILURE() << "no exception for " << odometryBaselineName(kind);
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("stereo"), std::string::npos) << e.what();
    }
  }
}

TEST(OpenCvRgbdOdometry, WrongSizedFrameIsRejected) {
  const auto dataset = loopPrefix();
  OpenCvRgbdOdometry odometry(std::get<RgbdCamera>(dataset->calibration()), OdometryBaselineKind::kRgbd);
  RgbdFrame frame = rgbdFrame(*dataset, 0);
  frame.depth = cv::Mat(240, 320, CV_16UC1, cv::Scalar(1000));
  EXPECT_THROW(odometry.track(frame), std::invalid_argument);
}

}  // namespace
}  // namespace modslam
