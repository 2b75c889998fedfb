#include "services/synthetic/synthetic_trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "services/synthetic/textured_room_scene.hpp"

namespace modslam::synthetic {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr TrajectoryKind kAllKinds[] = {TrajectoryKind::kLoop, TrajectoryKind::kLine,
                                        TrajectoryKind::kFigure8, TrajectoryKind::kShake};

const TexturedRoomScene& scene() {
  static const TexturedRoomScene instance(1);
  return instance;
}

TEST(SyntheticTrajectory, StampsStartAtZeroAndStepByTheFramePeriod) {
  for (const TrajectoryKind kind : kAllKinds) {
    const Trajectory trajectory = makeSyntheticTrajectory(kind, 50, 20.0);
    ASSERT_EQ(trajectory.size(), 50u);
    for (std::size_t i = 0; i < trajectory.size(); ++i)
      EXPECT_DOUBLE_EQ(trajectory[i].stamp, i / 20.0);
  }
}

TEST(SyntheticTrajectory, EveryKindMovesSmoothlyAtHandheldSpeeds) {
  constexpr double kFps = 30.0;
  for (const TrajectoryKind kind : kAllKinds) {
    const Trajectory trajectory = makeSyntheticTrajectory(kind, 600, kFps);
    const std::string name = trajectoryKindName(kind);
    double max_speed = 0, max_rate = 0, max_acceleration = 0;
    for (std::size_t i = 1; i < trajectory.size(); ++i) {
      const SE3 step = trajectory[i - 1].T_world_camera.inverse() * trajectory[i].T_world_camera;
      max_speed = std::max(max_speed, step.translation().norm() * kFps);
      max_rate = std::max(max_rate, step.rotationAngle() * kFps * 180.0 / kPi);
      if (i >= 2) {
        const Eigen::Vector3d acceleration = (trajectory[i].T_world_camera.translation() -
                                              2.0 * trajectory[i - 1].T_world_camera.translation() +
                                              trajectory[i - 2].T_world_camera.translation()) *
                                             kFps * kFps;
        max_acceleration = std::max(max_acceleration, acceleration.norm());
      }
    }
    EXPECT_LT(max_speed, 0.6) << name;
    EXPECT_LT(max_rate, 60.0) << name;
    EXPECT_LT(max_acceleration, 2.0) << name << ": not smooth";
    EXPECT_GT(max_speed, 0.05) << name << ": does not move";
  }
}

TEST(SyntheticTrajectory, EveryPoseStaysClearOfWallsAndObjects) {
  for (const TrajectoryKind kind : kAllKinds) {
    for (const StampedPose& pose : makeSyntheticTrajectory(kind, 600, 30.0))
      ASSERT_GT(scene().clearance(pose.T_world_camera.translation()), 0.8)
          << trajectoryKindName(kind) << " at " << pose.stamp << " s";
  }
}

TEST(SyntheticTrajectory, CameraStaysRoughlyLevelLookingAtWalls) {
  for (const TrajectoryKind kind : kAllKinds) {
    for (const StampedPose& pose : makeSyntheticTrajectory(kind, 600, 30.0)) {
      const Eigen::Matrix3d r = pose.T_world_camera.rotationMatrix();
      // Optical axis within 15 degrees of horizontal, image y axis pointing down the world z axis.
      ASSERT_LT(std::abs(r(2, 2)), std::sin(15.0 * kPi / 180.0)) << trajectoryKindName(kind);
      ASSERT_LT(r(2, 1), -0.95) << trajectoryKindName(kind);
    }
  }
}

TEST(SyntheticTrajectory, LoopReturnsToItsStartingPose) {
  const Trajectory loop = makeSyntheticTrajectory(TrajectoryKind::kLoop, 600, 30.0);
  const SE3 error = loop.front().T_world_camera.inverse() * loop.back().T_world_camera;
  EXPECT_LT(error.translation().norm(), 0.02);
  EXPECT_LT(error.rotationAngle(), 1.0 * kPi / 180.0);
  // The last 5% of the frames look at what the first frames saw, from nearby.
  for (std::size_t i = 570; i < loop.size(); ++i) {
    const SE3 offset = loop.front().T_world_camera.inverse() * loop[i].T_world_camera;
    EXPECT_LT(offset.translation().norm(), 0.5) << "frame " << i;
    EXPECT_LT(offset.rotationAngle(), 25.0 * kPi / 180.0) << "frame " << i;
  }
  // The middle of the loop is far away, so a revisit at the end is a genuine loop closure.
  const SE3 half = loop.front().T_world_camera.inverse() * loop[300].T_world_camera;
  EXPECT_GT(half.translation().norm(), 2.0);
  EXPECT_GT(pathLength(loop), 6.0);
}

TEST(SyntheticTrajectory, LineNeverRevisitsAPlace) {
  const Trajectory line = makeSyntheticTrajectory(TrajectoryKind::kLine, 600, 30.0);
  const Eigen::Vector3d start = line.front().T_world_camera.translation();
  const Eigen::Vector3d direction = (line.back().T_world_camera.translation() - start).normalized();
  double previous = -1;
  for (const StampedPose& pose : line) {
    const double along = (pose.T_world_camera.translation() - start).dot(direction);
    EXPECT_GT(along, previous);
    previous = along;
  }
  EXPECT_GT(pathLength(line), 3.0);
}

TEST(SyntheticTrajectory, Figure8CrossesItselfAndTurns) {
  const Trajectory figure8 = makeSyntheticTrajectory(TrajectoryKind::kFigure8, 600, 30.0);
  const Eigen::Vector3d start = figure8.front().T_world_camera.translation();
  // Half way round it passes the start point again, heading another way.
  EXPECT_LT((figure8[300].T_world_camera.translation() - start).norm(), 0.05);
  EXPECT_GT((figure8.front().T_world_camera.inverse() * figure8[300].T_world_camera).rotationAngle(),
            60.0 * kPi / 180.0);
}

TEST(SyntheticTrajectory, ShakeHoversWithoutDrift) {
  const Trajectory shake = makeSyntheticTrajectory(TrajectoryKind::kShake, 1800, 30.0);
  Eigen::Vector3d first_half = Eigen::Vector3d::Zero(), second_half = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < shake.size(); ++i) {
    const SE3 offset = shake.front().T_world_camera.inverse() * shake[i].T_world_camera;
    EXPECT_LT(offset.translation().norm(), 0.12);
    EXPECT_LT(offset.rotationAngle(), 12.0 * kPi / 180.0);
    (i < shake.size() / 2 ? first_half : second_half) += shake[i].T_world_camera.translation();
  }
  EXPECT_LT((first_half - second_half).norm() / (shake.size() / 2), 0.02);
}

TEST(SyntheticTrajectory, NamesRoundTripAndBadArgumentsThrow) {
  for (const TrajectoryKind kind : kAllKinds)
    EXPECT_EQ(parseTrajectoryKind(trajectoryKindName(kind)), kind);
  EXPECT_THROW(parseTrajectoryKind("circle"), std::invalid_argument);
  EXPECT_THROW(makeSyntheticTrajectory(TrajectoryKind::kLoop, 1, 30.0), std::invalid_argument);
  EXPECT_THROW(makeSyntheticTrajectory(TrajectoryKind::kLoop, 10, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace modslam::synthetic

namespace modslam::synthetic {
namespace {

// A long sequence flies the closed path again and again: the same place every lap, at one lap's speeds.
TEST(SyntheticTrajectory, LapsRepeatTheClosedPathAtOneLapsSpeed) {
  const Trajectory one = makeSyntheticTrajectory(TrajectoryKind::kLoop, 601, 30.0);
  const Trajectory three = makeSyntheticTrajectory(TrajectoryKind::kLoop, 1801, 30.0, 3);
  ASSERT_EQ(three.size(), 1801u);
  for (const int i : {0, 150, 300, 450, 600}) {
    for (const int lap : {0, 1, 2}) {
      const SE3& a = one[i].T_world_camera;
      const SE3& b = three[lap * 600 + i].T_world_camera;
      EXPECT_LT((a.translation() - b.translation()).norm(), 1e-9) << "frame " << i << " lap " << lap;
      EXPECT_LT(a.rotation().angularDistance(b.rotation()), 1e-9) << "frame " << i << " lap " << lap;
    }
  }
  EXPECT_DOUBLE_EQ(three.back().stamp, 1800 / 30.0);
  EXPECT_THROW(makeSyntheticTrajectory(TrajectoryKind::kLine, 100, 30.0, 2), std::invalid_argument);
  EXPECT_THROW(makeSyntheticTrajectory(TrajectoryKind::kLoop, 100, 30.0, 0), std::invalid_argument);
}

// A dwell holds the camera at the start for that long every lap, then flies the whole lap in what is left.
TEST(SyntheticTrajectory, ADwellHoldsTheStartPoseAtEveryLap) {
  const Trajectory one = makeSyntheticTrajectory(TrajectoryKind::kLoop, 601, 30.0);
  // Two laps of 20 s, each starting with 5 s (150 frames) still; the path then takes 450 frames.
  const Trajectory dwelling = makeSyntheticTrajectory(TrajectoryKind::kLoop, 1201, 30.0, 2, 5.0);
  const auto same = [](const SE3& a, const SE3& b) {
    return (a.translation() - b.translation()).norm() < 1e-9 &&
           a.rotation().angularDistance(b.rotation()) < 1e-9;
  };
  for (const int lap : {0, 1}) {
    for (int i = 0; i <= 150; ++i)
      EXPECT_TRUE(same(dwelling[lap * 600 + i].T_world_camera, one[0].T_world_camera)) << lap << " " << i;
    EXPECT_FALSE(same(dwelling[lap * 600 + 155].T_world_camera, one[0].T_world_camera));
    // Half-way through the moving part is half-way round the path.
    EXPECT_TRUE(same(dwelling[lap * 600 + 150 + 225].T_world_camera, one[300].T_world_camera)) << lap;
  }
  EXPECT_TRUE(same(dwelling.back().T_world_camera, one[0].T_world_camera));
  EXPECT_THROW(makeSyntheticTrajectory(TrajectoryKind::kLoop, 1201, 30.0, 2, 10.0), std::invalid_argument);
  EXPECT_THROW(makeSyntheticTrajectory(TrajectoryKind::kLoop, 1201, 30.0, 2, -1.0), std::invalid_argument);
  EXPECT_THROW(makeSyntheticTrajectory(TrajectoryKind::kLine, 1201, 30.0, 1, 1.0), std::invalid_argument);
}

}  // namespace
}  // namespace modslam::synthetic
