// The recorded external odometry file (services/datasets/odometry_file.hpp), the Odometry message it
// becomes on modslam/external_odometry, and the simulated drifting odometry modslam_synth writes.
#include "services/datasets/odometry_file.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "services/datasets/dataset.hpp"
#include "services/dds/sensor_messages.hpp"
#include "services/synthetic/drifting_odometry.hpp"
#include "services/synthetic/synthetic_trajectory.hpp"

namespace modslam {
namespace {

namespace fs = std::filesystem;

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("modslam_odometry_file_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir / name;
}

void writeText(const fs::path& path, const std::string& text) {
  std::ofstream(path) << text;
}

std::string errorOf(const fs::path& path) {
  try {
    readOdometryFile(path);
  } catch (const DatasetError& e) {
    return e.what();
  }
  return "no error";
}

TEST(OdometryFile, ReadsWhatItWroteWithAndWithoutCovariance) {
  std::vector<OdometryMeasurement> written(2);
  written[0].stamp = 1.5;
  written[0].T_odom_camera.pose = SE3(so3Exp(Eigen::Vector3d(0.1, 0.2, 0.3)), Eigen::Vector3d(1, 2, 3));
  written[1].stamp = 1.6;
  written[1].T_odom_camera.covariance_known = true;
  written[1].T_odom_camera.covariance = Matrix6d::Identity() * 1e-4;
  written[1].T_odom_camera.covariance(0, 3) = written[1].T_odom_camera.covariance(3, 0) = 1e-5;
  const fs::path path = scratch("roundtrip.txt");
  writeOdometryFile(written, path);
  const std::vector<OdometryMeasurement> read = readOdometryFile(path);
  ASSERT_EQ(read.size(), 2u);
  EXPECT_DOUBLE_EQ(read[0].stamp, 1.5);
  EXPECT_NEAR((read[0].T_odom_camera.pose.inverse() * written[0].T_odom_camera.pose).log().norm(), 0, 1e-8);
  EXPECT_FALSE(read[0].T_odom_camera.covariance_known);
  EXPECT_TRUE(read[1].T_odom_camera.covariance_known);
  EXPECT_TRUE(read[1].T_odom_camera.covariance.isApprox(written[1].T_odom_camera.covariance, 1e-8));
}

TEST(OdometryFile, AMalformedLineIsAnErrorNamingTheFileAndLine) {
  const fs::path path = scratch("bad.txt");
  writeText(path, "# comment\n1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 0\n");
  EXPECT_EQ(errorOf(path), path.string() +
                               ":3: expected 8 fields (stamp tx ty tz qx qy qz qw) or 44 (and a 6x6 "
                               "covariance), got 7");
  writeText(path, "1.0 0 0 0 0 0 0 1\n0.5 0 0 0 0 0 0 1\n");
  EXPECT_NE(errorOf(path).find(":2: stamp"), std::string::npos) << errorOf(path);
  writeText(path, "1.0 0 0 nan 0 0 0 1\n");
  EXPECT_NE(errorOf(path).find(":1: 'nan' is not a finite number"), std::string::npos) << errorOf(path);
  writeText(path, "1.0 0 0 0 0 0 0 0\n");
  EXPECT_NE(errorOf(path).find(":1: zero quaternion"), std::string::npos);
  std::string asymmetric = "1.0 0 0 0 0 0 0 1";
  for (int i = 0; i < 36; ++i)
    asymmetric += i == 1 ? " 0.5" : (i % 7 == 0 ? " 1" : " 0");
  writeText(path, asymmetric + "\n");
  EXPECT_NE(errorOf(path).find(":1: the covariance is not symmetric"), std::string::npos);
  std::string indefinite = "1.0 0 0 0 0 0 0 1";
  for (int i = 0; i < 36; ++i)
    indefinite += i == 0 ? " -1" : (i % 7 == 0 ? " 1" : " 0");
  writeText(path, indefinite + "\n");
  EXPECT_NE(errorOf(path).find(":1: the covariance is not positive semi-definite"), std::string::npos);
  EXPECT_NE(errorOf(scratch("missing.txt")).find("missing"), std::string::npos)
      << errorOf(scratch("missing.txt"));
}

TEST(OdometryMessage, RoundTripsAndRejectsWhatALiveSourceCanGetWrong) {
  OdometryMeasurement m;
  m.stamp = 12.345678;
  m.T_odom_camera.pose = SE3(so3Exp(Eigen::Vector3d(0.3, 0, 0)), Eigen::Vector3d(0, 1, 0));
  m.T_odom_camera.covariance_known = true;
  m.T_odom_camera.covariance = 2e-3 * Matrix6d::Identity();
  msg::Odometry message = dds::encodeOdometryMeasurement(m, "wheel_odom");
  EXPECT_EQ(message.frame_id(), "wheel_odom");
  const auto decoded = dds::decodeOdometryMeasurement(message);
  ASSERT_TRUE(std::holds_alternative<OdometryMeasurement>(decoded));
  const OdometryMeasurement& back = std::get<OdometryMeasurement>(decoded);
  EXPECT_NEAR(back.stamp, m.stamp, 1e-9);
  EXPECT_NEAR((back.T_odom_camera.pose.inverse() * m.T_odom_camera.pose).log().norm(), 0, 1e-12);
  EXPECT_EQ(back.T_odom_camera.covariance, m.T_odom_camera.covariance);

  const auto reason = [](const msg::Odometry& bad) {
    const auto result = dds::decodeOdometryMeasurement(bad);
    return std::holds_alternative<dds::MessageRejection>(result)
               ? std::get<dds::MessageRejection>(result).reason + ": " +
                     std::get<dds::MessageRejection>(result).detail
               : std::string("accepted");
  };
  msg::Odometry bad = message;
  bad.pose().pose().rotation().w(0);
  bad.pose().pose().rotation().x(0);
  EXPECT_EQ(reason(bad), "bad_odometry: pose is not finite or its quaternion is zero");
  bad = message;
  bad.pose().pose().translation().y(NAN);
  EXPECT_EQ(reason(bad), "bad_odometry: pose is not finite or its quaternion is zero");
  bad = message;
  bad.pose().covariance()[1] = 1;
  EXPECT_EQ(reason(bad), "bad_odometry: covariance is not finite and symmetric");
  bad = message;
  bad.stamp().nanosec(1000000000u);
  EXPECT_EQ(reason(bad).substr(0, 13), "bad_odometry:");
  // An unknown covariance is not read (a source may leave it zero or garbage).
  bad = message;
  bad.pose().covariance_known(false);
  bad.pose().covariance()[1] = NAN;
  EXPECT_EQ(reason(bad), "accepted");
}

TEST(DriftingOdometry, DriftsAsConfiguredAndIsReproducible) {
  const Trajectory truth = synthetic::makeSyntheticTrajectory(synthetic::TrajectoryKind::kLoop, 600, 30.0);
  synthetic::OdometryDrift drift;
  const auto odometry = synthetic::simulateDriftingOdometry(truth, drift);
  ASSERT_EQ(odometry.size(), truth.size());
  EXPECT_TRUE(odometry.front().T_odom_camera.pose.log().isZero());
  double path = 0;
  for (std::size_t k = 1; k < truth.size(); ++k)
    path += (truth[k - 1].T_world_camera.inverse() * truth[k].T_world_camera).translation().norm();
  // The heading drifts by turn_deg_per_metre over the path (the white noise adds a little).
  const SE3 truth_motion = truth.front().T_world_camera.inverse() * truth.back().T_world_camera;
  const SE3 error = truth_motion.inverse() * odometry.back().T_odom_camera.pose;
  EXPECT_NEAR(error.rotationAngle() * 180 / M_PI, drift.turn_deg_per_metre * path,
              0.2 * drift.turn_deg_per_metre * path);
  for (std::size_t k = 1; k < odometry.size(); ++k) {
    ASSERT_EQ(odometry[k].stamp, truth[k].stamp);
    ASSERT_TRUE(odometry[k].T_odom_camera.covariance_known);
  }
  const auto again = synthetic::simulateDriftingOdometry(truth, drift);
  EXPECT_EQ(again.back().T_odom_camera.pose.translation(), odometry.back().T_odom_camera.pose.translation());
  drift.seed = 2;
  EXPECT_NE(synthetic::simulateDriftingOdometry(truth, drift).back().T_odom_camera.pose.translation(),
            odometry.back().T_odom_camera.pose.translation());
  drift.turn_deg_per_metre = 0;
  drift.scale_error = 0;
  drift.translation_noise = 0;
  drift.rotation_noise_deg_per_metre = 0;
  // Without drift, only the floor noise remains: the truth's motion within a millimetre.
  const auto exact = synthetic::simulateDriftingOdometry(truth, drift);
  EXPECT_LT((truth_motion.inverse() * exact.back().T_odom_camera.pose).translation().norm(), 0.01);
}

}  // namespace
}  // namespace modslam
