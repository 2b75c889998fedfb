#include "core/sensor/odometry_stream.hpp"

#include <chrono>
#include <cmath>
#include <thread>

#include <gtest/gtest.h>

namespace modslam {
namespace {

using std::chrono::milliseconds;

OdometryMeasurement at(double stamp, const Eigen::Vector3d& translation, double yaw = 0) {
  OdometryMeasurement m;
  m.stamp = stamp;
  m.T_odom_camera.pose =
      SE3(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY())), translation);
  return m;
}

TEST(OdometryStream, InterpolatesBetweenTheMeasurementsAroundTheStamp) {
  OdometryStream stream;
  OdometryMeasurement later = at(1.1, {1, 0, 0}, 0.2);
  later.T_odom_camera.covariance = 4 * Matrix6d::Identity();
  later.T_odom_camera.covariance_known = true;
  ASSERT_TRUE(stream.add(at(1.0, {0, 0, 0})));
  ASSERT_TRUE(stream.add(later));
  stream.close();
  const auto lookup = stream.at(1.075, 0.1, milliseconds(0));
  ASSERT_TRUE(lookup.T_odom_camera) << lookup.failure_reason;
  // Three quarters of the way: the relative motion's logarithm scaled (a screw motion, not a straight
  // line), so the rotation is exactly three quarters and the pose lies on the geodesic.
  const SE3 expected =
      at(1.0, {0, 0, 0}).T_odom_camera.pose * SE3::exp(0.75 * later.T_odom_camera.pose.log());
  EXPECT_NEAR((lookup.T_odom_camera->pose.inverse() * expected).log().norm(), 0, 1e-12);
  EXPECT_NEAR(lookup.T_odom_camera->pose.rotationAngle(), 0.15, 1e-12);
  // The nearer measurement's covariance.
  EXPECT_TRUE(lookup.T_odom_camera->covariance_known);
  EXPECT_DOUBLE_EQ(lookup.T_odom_camera->covariance(0, 0), 4);
}

TEST(OdometryStream, HoldsTheNearestMeasurementWithinTheGapAndSaysHowFarItIsOtherwise) {
  OdometryStream stream;
  stream.add(at(1.0, {1, 2, 3}));
  stream.add(at(2.0, {4, 5, 6}));
  stream.close();
  // Measurements on both sides, but one of them too far: the near one, held.
  const auto near_first = stream.at(1.05, 0.1, milliseconds(0));
  ASSERT_TRUE(near_first.T_odom_camera);
  EXPECT_EQ(near_first.T_odom_camera->pose.translation(), Eigen::Vector3d(1, 2, 3));
  const auto after_last = stream.at(2.08, 0.1, milliseconds(0));
  ASSERT_TRUE(after_last.T_odom_camera);
  EXPECT_EQ(after_last.T_odom_camera->pose.translation(), Eigen::Vector3d(4, 5, 6));
  const auto between = stream.at(1.5, 0.1, milliseconds(0));
  EXPECT_FALSE(between.T_odom_camera);
  EXPECT_EQ(between.failure_reason, "no external odometry within 100 ms of the frame (nearest 500 ms away)");
  EXPECT_EQ(OdometryStream().at(0, 1, milliseconds(0)).failure_reason, "no external odometry received");
}

TEST(OdometryStream, RefusesStampsThatDoNotIncreaseAndNonFinitePoses) {
  OdometryStream stream;
  EXPECT_TRUE(stream.add(at(1.0, {0, 0, 0})));
  EXPECT_FALSE(stream.add(at(1.0, {0, 0, 0})));
  EXPECT_FALSE(stream.add(at(0.5, {0, 0, 0})));
  EXPECT_FALSE(stream.add(at(2.0, {NAN, 0, 0})));
  OdometryMeasurement bad_covariance = at(3.0, {0, 0, 0});
  bad_covariance.T_odom_camera.covariance_known = true;
  bad_covariance.T_odom_camera.covariance(2, 2) = INFINITY;
  EXPECT_FALSE(stream.add(bad_covariance));
  EXPECT_EQ(stream.accepted(), 1u);
  EXPECT_EQ(stream.rejected(), 4u);
}

TEST(OdometryStream, KeepsTheNewestMeasurementsUpToItsCapacity) {
  OdometryStream stream(3);
  for (int i = 0; i < 10; ++i)
    stream.add(at(i, {double(i), 0, 0}));
  stream.close();
  EXPECT_EQ(stream.size(), 3u);
  EXPECT_FALSE(stream.at(6.0, 0.5, milliseconds(0)).T_odom_camera);
  EXPECT_TRUE(stream.at(7.0, 0.5, milliseconds(0)).T_odom_camera);
}

TEST(OdometryStream, ALookupWaitsForAMeasurementAtOrAfterItsStampWhileOpen) {
  OdometryStream stream;
  stream.add(at(1.0, {0, 0, 0}));
  std::thread late_source([&] {
    std::this_thread::sleep_for(milliseconds(50));
    stream.add(at(1.1, {1, 0, 0}));
  });
  // Without waiting, only the held pose at 1.0; waiting, the interpolated one.
  const auto lookup = stream.at(1.05, 0.1, milliseconds(5000));
  late_source.join();
  ASSERT_TRUE(lookup.T_odom_camera);
  EXPECT_NEAR(lookup.T_odom_camera->pose.translation().x(), 0.5, 1e-12);
  // A closed stream does not make a lookup wait.
  stream.close();
  const auto start = std::chrono::steady_clock::now();
  EXPECT_TRUE(stream.at(1.15, 0.1, milliseconds(5000)).T_odom_camera);
  EXPECT_LT(std::chrono::steady_clock::now() - start, milliseconds(1000));
}

TEST(OdometryStream, ASourceThatStartsAgainFromEarlierStampsBeginsANewStream) {
  OdometryStream stream;
  stream.add(at(10.0, {0, 0, 0}));
  stream.add(at(11.0, {0, 0, 0}));
  EXPECT_FALSE(stream.restartIfBefore(10.5, 1.0));  // a late sample, not a restart
  EXPECT_EQ(stream.size(), 2u);
  EXPECT_TRUE(stream.restartIfBefore(1.0, 1.0));
  EXPECT_EQ(stream.size(), 0u);
  EXPECT_TRUE(stream.add(at(1.0, {0, 0, 0})));
}

}  // namespace
}  // namespace modslam
