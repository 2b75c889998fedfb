// The OpenCV RGB-D odometry baseline (the opencv_rgbd_odometry component) on the synthetic loop: the
// direction of OpenCV's Rt checked against ground truth, each kind's chained trajectory accurate over 40
// frames with one timing per frame, the unregistered-depth paths (registration for the image kinds, the
// depth camera's frame for the ICP kinds) equal to the registered ones when the depth camera is the colour
// camera, and a stereo dataset refused.
#include "services/baselines/opencv_rgbd_odometry.hpp"

#include <memory>
#include <ostream>
#include <stdexcept>
#include <string>
#include <variant>

#include <gtest/gtest.h>
#include <opencv2/core/utility.hpp>

#include "services/evaluation/trajectory_evaluation.hpp"
#include "tests/support/synthetic_sequences.hpp"

namespace modslam {
namespace {

constexpr OdometryBaselineKind kKinds[] = {OdometryBaselineKind::kRgbd, OdometryBaselineKind::kIcp,
                                           OdometryBaselineKind::kRgbdIcp, OdometryBaselineKind::kFastIcp};

// The 45-frame prefix other service tests use, so the sequence is rendered once per build tree.
std::unique_ptr<Dataset> loopPrefix() {
  return openDataset(testing::cachedSyntheticSequence("loop", 600, false, 1.0, 45));
}

RgbdFrame rgbdFrame(const Dataset& dataset, std::size_t index) {
  return std::get<RgbdFrame>(dataset.load(index));
}

std::unique_ptr<OpenCvRgbdOdometry> odometryOf(OdometryBaselineKind kind) {
  OpenCvRgbdOdometry::Options options;
  options.method = kind;
  return std::make_unique<OpenCvRgbdOdometry>(options);
}

SamplePoseEstimate track(OpenCvRgbdOdometry& odometry, const RgbdCamera& camera, const RgbdFrame& frame) {
  const SensorFrame sensor = frame;
  OdometryInput input;
  input.frame = &sensor;
  input.camera = camera.camera;
  input.bf = camera.bf();
  input.stamp = frame.stamp;
  input.rgbd_camera = &camera;
  return odometry.estimate(input);
}

TEST(OpenCvRgbdOdometry, NamesEachKind) {
  EXPECT_EQ(odometryBaselineName(OdometryBaselineKind::kRgbd), "opencv_rgbd_odometry");
  EXPECT_EQ(odometryBaselineName(OdometryBaselineKind::kIcp), "opencv_icp_odometry");
  EXPECT_EQ(odometryBaselineName(OdometryBaselineKind::kRgbdIcp), "opencv_rgbd_icp_odometry");
  EXPECT_EQ(odometryBaselineName(OdometryBaselineKind::kFastIcp), "opencv_fast_icp_odometry");
}

// OpenCV documents p_dst = Rt p_src for compute(src, dst); the component turns that into T_previous_current,
// which is frame 2's odometry pose when frame 0 starts the odometry.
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
    const auto odometry = odometryOf(kind);
    const RgbdCamera& camera = std::get<RgbdCamera>(dataset->calibration());
    const auto first = track(*odometry, camera, rgbdFrame(*dataset, 0));
    ASSERT_TRUE(first.valid) << first.failure_reason;
    EXPECT_TRUE(first.T_world_camera.pose.translation().isZero());
    EXPECT_EQ(first.T_world_camera.pose.rotationAngle(), 0.0);
    const auto step = track(*odometry, camera, rgbdFrame(*dataset, 2));
    ASSERT_TRUE(step.valid) << step.failure_reason;
    const SE3& T_previous_current = step.T_world_camera.pose;
    const Eigen::Vector3d& t = T_0_2.translation();
    const Eigen::Vector3d& estimated = T_previous_current.translation();
    const SE3 error = T_0_2.inverse() * T_previous_current;
    EXPECT_LT(error.translation().norm(), 0.5 * t.norm());
    EXPECT_GT(estimated.dot(t), 0.9 * estimated.norm() * t.norm());
    EXPECT_LT(error.rotationAngle(), 0.25 * T_0_2.rotationAngle());
    const SE3 inverse_error = T_0_2 * T_previous_current;  // what reading Rt the other way would leave
    EXPECT_GT(inverse_error.translation().norm(), 1.5 * t.norm());
    EXPECT_GT(inverse_error.rotationAngle(), 1.5 * T_0_2.rotationAngle());
  }
}

// 40 frames chained, one kind per test case. ATE bounds are about 4x what each kind measured (0.67 cm,
// 4.2 cm, 0.63 cm and 17.9 cm): the ICP kinds drift along the camera's y axis, which the room's walls leave
// nearly unconstrained for geometry alone (FastICPOdometry by about 1 cm per frame), while RgbdOdometry and
// RgbdICPOdometry have the texture too.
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
                                           TrackingCase{OdometryBaselineKind::kRgbdIcp, 0.03},
                                           TrackingCase{OdometryBaselineKind::kFastIcp, 0.7}),
                         [](const ::testing::TestParamInfo<TrackingCase>& info) {
                           return odometryBaselineName(info.param.kind);
                         });

// A depth camera equal to the colour camera, declared unregistered: registerDepth must put every depth pixel
// back where it was (it rounds to the nearest pixel), and the ICP kinds' conjugation must be identity.
TEST(OpenCvRgbdOdometry, UnregisteredDepthPathsMatchTheRegisteredOnesForACoincidentDepthCamera) {
  // OpenCV's parallel reductions add up in an order that depends on its threads' timing, so two identical
  // computations differ in the last bits on a loaded machine; one thread makes them comparable at 1e-6.
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  const struct Restore {
    int threads;
    ~Restore() { cv::setNumThreads(threads); }
  } restore{threads};
  const auto dataset = loopPrefix();
  const RgbdCamera registered = std::get<RgbdCamera>(dataset->calibration());
  RgbdCamera unregistered = registered;
  unregistered.unregistered_depth = DepthSensor{registered.camera, SE3()};
  for (const OdometryBaselineKind kind : kKinds) {
    SCOPED_TRACE(odometryBaselineName(kind));
    const auto a = odometryOf(kind);
    const auto b = odometryOf(kind);
    track(*a, registered, rgbdFrame(*dataset, 0));
    track(*b, unregistered, rgbdFrame(*dataset, 0));
    const auto step_a = track(*a, registered, rgbdFrame(*dataset, 2));
    const auto step_b = track(*b, unregistered, rgbdFrame(*dataset, 2));
    ASSERT_TRUE(step_a.valid) << step_a.failure_reason;
    ASSERT_TRUE(step_b.valid) << step_b.failure_reason;
    const SE3 difference = step_a.T_world_camera.pose.inverse() * step_b.T_world_camera.pose;
    EXPECT_LT(difference.translation().norm(), 1e-6);
    EXPECT_LT(difference.rotationAngle(), 1e-6);
  }
}

// Frames 1 and 2 without depth: no estimate for them nor for frame 3 (compared with frame 2), and the
// chain resumes at frame 4 from frame 0's pose, held. Nothing throws.
TEST(OpenCvRgbdOdometry, FramesWithoutDepthFailWithoutThrowing) {
  const auto dataset = loopPrefix();
  const RgbdCamera& camera = std::get<RgbdCamera>(dataset->calibration());
  const Trajectory& truth = dataset->groundTruth();
  for (const OdometryBaselineKind kind : kKinds) {
    SCOPED_TRACE(odometryBaselineName(kind));
    const auto odometry = odometryOf(kind);
    for (std::size_t i = 0; i < 5; ++i) {
      RgbdFrame frame = rgbdFrame(*dataset, i);
      if (i == 1 || i == 2) frame.depth.setTo(cv::Scalar::all(0));
      SamplePoseEstimate estimate;
      ASSERT_NO_THROW(estimate = track(*odometry, camera, frame)) << "frame " << i;
      EXPECT_EQ(estimate.valid, i == 0 || i == 4) << "frame " << i;
      if (i == 4 && estimate.valid) {
        // Only the step from frame 3 was measured: the pose is that step, not the motion from frame 0.
        const SE3 T_3_4 = truth[3].T_world_camera.inverse() * truth[4].T_world_camera;
        const SE3 T_0_4 = truth[0].T_world_camera.inverse() * truth[4].T_world_camera;
        const SE3& estimated = estimate.T_world_camera.pose;
        EXPECT_LT((T_3_4.inverse() * estimated).translation().norm(),
                  (T_0_4.inverse() * estimated).translation().norm());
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
  const auto odometry = odometryOf(OdometryBaselineKind::kRgbd);
  RgbdFrame frame = rgbdFrame(*dataset, 0);
  frame.depth = cv::Mat(240, 320, CV_16UC1, cv::Scalar(1000));
  EXPECT_THROW(track(*odometry, std::get<RgbdCamera>(dataset->calibration()), frame), std::invalid_argument);
}

}  // namespace
}  // namespace modslam
