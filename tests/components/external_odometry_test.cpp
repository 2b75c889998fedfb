// external_odometry as an X odometry component: the source's pose at the frame's stamp passed through
// (interpolated), carried onto the tracked camera of a rectified rig with its covariance, a default
// covariance when the source gives none, the stream's reason when no measurement is near, and its
// parameters.
#include "components/odometry/external_odometry.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "components/component_catalogue.hpp"
#include "core/composition/component_registry.hpp"

namespace modslam {
namespace {

SlotConfig slot(const std::string& parameters) {
  return SlotConfig{"odometry.estimator", "external_odometry",
                    Parameters(YAML::Load(parameters), "odometry.estimator")};
}

OdometryMeasurement measurement(double stamp, const SE3& pose, bool with_covariance) {
  OdometryMeasurement m;
  m.stamp = stamp;
  m.T_odom_camera.pose = pose;
  if (with_covariance) {
    Vector6d variances;
    variances << 1e-4, 2e-4, 3e-4, 1e-6, 2e-6, 3e-6;
    m.T_odom_camera.covariance = variances.asDiagonal();
    m.T_odom_camera.covariance_known = true;
  }
  return m;
}

OdometryInput inputAt(double stamp, const OdometryStream& stream) {
  OdometryInput input;
  input.stamp = stamp;
  input.external_odometry = &stream;
  return input;
}

TEST(ExternalOdometry, PassesTheSourcesPoseAndCovarianceAtTheFramesStampThrough) {
  OdometryStream stream;
  const SE3 first(so3Exp(Eigen::Vector3d(0, 0.1, 0)), Eigen::Vector3d(1, 0, 0));
  const SE3 second(so3Exp(Eigen::Vector3d(0, 0.2, 0)), Eigen::Vector3d(1.2, 0, 0.1));
  stream.add(measurement(0.0, first, true));
  stream.add(measurement(0.1, second, true));
  stream.close();
  ExternalOdometry odometry{ExternalOdometry::Options{}};
  const SamplePoseEstimate exact = odometry.estimate(inputAt(0.1, stream));
  ASSERT_TRUE(exact.valid) << exact.failure_reason;
  EXPECT_NEAR((exact.T_world_camera.pose.inverse() * second).log().norm(), 0, 1e-12);
  EXPECT_TRUE(exact.T_world_camera.covariance_known);
  EXPECT_DOUBLE_EQ(exact.T_world_camera.covariance(2, 2), 3e-4);
  const SamplePoseEstimate halfway = odometry.estimate(inputAt(0.05, stream));
  ASSERT_TRUE(halfway.valid);
  EXPECT_NEAR(halfway.T_world_camera.pose.rotationAngle(), 0.15, 1e-9);
  EXPECT_EQ(halfway.inliers, 0u);
}

TEST(ExternalOdometry, MovesTheCalibratedCamerasOdometryOntoTheTrackedCamera) {
  // A raw stereo rig tracks its rectified left camera, a few degrees from the calibrated one.
  const SE3 T_calibrated_tracked(so3Exp(Eigen::Vector3d(0.02, -0.03, 0.01)), Eigen::Vector3d::Zero());
  const SE3 T_odom_calibrated(so3Exp(Eigen::Vector3d(0, 0.5, 0)), Eigen::Vector3d(2, 0, 1));
  OdometryStream stream;
  stream.add(measurement(1.0, T_odom_calibrated, true));
  stream.close();
  ExternalOdometry odometry{ExternalOdometry::Options{}};
  OdometryInput input = inputAt(1.0, stream);
  input.T_calibrated_tracked = T_calibrated_tracked;
  const SamplePoseEstimate estimate = odometry.estimate(input);
  ASSERT_TRUE(estimate.valid);
  EXPECT_NEAR(
      (estimate.T_world_camera.pose.inverse() * T_odom_calibrated * T_calibrated_tracked).log().norm(), 0,
      1e-12);
  // The same uncertainty seen from the tracked camera: a perturbation of the calibrated camera, d, is
  // Ad(T_tracked_calibrated) d of the tracked one, so both have the same Mahalanobis length.
  Vector6d d;
  d << 0.01, -0.02, 0.005, 0.001, 0.002, -0.001;
  const Matrix6d& calibrated = measurement(1.0, T_odom_calibrated, true).T_odom_camera.covariance;
  const Vector6d d_tracked = T_calibrated_tracked.inverse().adjoint() * d;
  EXPECT_NEAR(d.dot(calibrated.inverse() * d),
              d_tracked.dot(estimate.T_world_camera.covariance.inverse() * d_tracked), 1e-6);
}

TEST(ExternalOdometry, ASourceWithoutCovarianceGetsTheConfiguredOne) {
  OdometryStream stream;
  stream.add(measurement(0.0, SE3(), false));
  stream.close();
  const auto odometry = builtinComponents().create<OdometryComponent>(
      slot("{translation_sigma_m: 0.05, rotation_sigma_deg: 2}"));
  const SamplePoseEstimate estimate = odometry->estimate(inputAt(0.0, stream));
  ASSERT_TRUE(estimate.valid);
  EXPECT_FALSE(estimate.T_world_camera.covariance_known);
  EXPECT_NEAR(estimate.T_world_camera.covariance(1, 1), 0.0025, 1e-15);
  EXPECT_NEAR(estimate.T_world_camera.covariance(4, 4), std::pow(2 * M_PI / 180, 2), 1e-15);
  EXPECT_DOUBLE_EQ(estimate.T_world_camera.covariance(0, 1), 0);
}

TEST(ExternalOdometry, NoMeasurementNearTheStampIsAnInvalidEstimateWithTheReason) {
  OdometryStream stream;
  stream.add(measurement(0.0, SE3(), true));
  stream.close();
  const auto odometry = builtinComponents().create<OdometryComponent>(slot("{max_stamp_gap_s: 0.02}"));
  const SamplePoseEstimate estimate = odometry->estimate(inputAt(0.5, stream));
  EXPECT_FALSE(estimate.valid);
  EXPECT_EQ(estimate.failure_reason, "no external odometry within 20 ms of the frame (nearest 500 ms away)");
  OdometryInput without_source = inputAt(0.0, stream);
  without_source.external_odometry = nullptr;
  EXPECT_THROW(odometry->estimate(without_source), std::invalid_argument);
}

TEST(ExternalOdometry, RefusesParametersOutsideTheirRangeNamingTheKey) {
  for (const char* parameters : {"{max_stamp_gap_s: 0}", "{wait_ms: -1}", "{translation_sigma_m: -0.1}",
                                 "{rotation_sigma_deg: 0}", "{max_gap: 0.1}"}) {
    SCOPED_TRACE(parameters);
    try {
      builtinComponents().create<OdometryComponent>(slot(parameters));
      ADD_FAILURE() << "accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("odometry.estimator."), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace modslam
