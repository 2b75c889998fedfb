#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "core/camera/calibration.hpp"
#include "core/camera/pinhole_camera.hpp"
#include "core/camera/stereo_rectifier.hpp"

namespace modslam {
namespace {

// EuRoC cam0, a real lens with strong barrel distortion.
PinholeCamera eurocCam0() {
  return PinholeCamera(752, 480, 458.654, 457.296, 367.215, 248.375,
                       RadTanDistortion{-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05, 0});
}

TEST(PinholeCamera, ProjectUnprojectRoundTrip) {
  const PinholeCamera cam(640, 480, 525, 525, 319.5, 239.5);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0, 639), v(0, 479), d(0.3, 8.0);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector2d px(u(rng), v(rng));
    const double depth = d(rng);
    const Eigen::Vector3d p = cam.unproject(px, depth);
    EXPECT_NEAR(p.z(), depth, 1e-12);
    const auto back = cam.project(p);
    ASSERT_TRUE(back.has_value());
    EXPECT_LT((*back - px).norm(), 1e-9);
  }
  EXPECT_FALSE(cam.project(Eigen::Vector3d(0, 0, -1)).has_value());
  EXPECT_FALSE(cam.project(Eigen::Vector3d(1, 1, 0)).has_value());
}

TEST(PinholeCamera, DistortionRoundTripOverTheImage) {
  const PinholeCamera cam = eurocCam0();
  double worst = 0;
  for (double v = 0; v < 480; v += 12)
    for (double u = 0; u < 752; u += 12) {
      const Eigen::Vector2d raw(u, v);
      const Eigen::Vector2d ideal = cam.undistort(raw);
      worst = std::max(worst, (cam.distort(ideal) - raw).norm());
    }
  EXPECT_LT(worst, 1e-3);  // pixels, to the image corners of a strongly distorted lens
}

TEST(PinholeCamera, UndistortAgreesWithOpenCvModel) {
  // A point at the image corner must move noticeably, the centre must not.
  const PinholeCamera cam = eurocCam0();
  EXPECT_LT((cam.undistort({367.215, 248.375}) - Eigen::Vector2d(367.215, 248.375)).norm(), 1e-9);
  EXPECT_GT((cam.undistort({5, 5}) - Eigen::Vector2d(5, 5)).norm(), 20.0);
}

TEST(PinholeCamera, RejectsInvalidIntrinsics) {
  EXPECT_THROW(PinholeCamera(0, 480, 525, 525, 320, 240), std::invalid_argument);
  EXPECT_THROW(PinholeCamera(640, 480, -1, 525, 320, 240), std::invalid_argument);
}

TEST(StereoRectifier, RectifiedPairHasRowAlignedProjections) {
  StereoRig rig;
  rig.left = eurocCam0();
  rig.right = PinholeCamera(752, 480, 457.587, 456.134, 379.999, 255.238,
                            RadTanDistortion{-0.28368365, 0.07451284, -0.00010473, -3.55590700e-05, 0});
  // A slightly rotated rig, baseline 11 cm to the right.
  rig.T_left_right = SE3(so3Exp(Eigen::Vector3d(0.002, -0.01, 0.003)), Eigen::Vector3d(0.11, 0.001, -0.0005));
  const StereoRectifier rectifier(rig);
  const StereoCamera& rect = rectifier.rectifiedCamera();
  EXPECT_NEAR(rect.baseline, rig.T_left_right.translation().norm(), 1e-3);
  // A 3-D point projects to the same row in both rectified images, with disparity bf / z.
  const Eigen::Matrix3d r_left = rectifier.leftRectificationRotation();
  for (const Eigen::Vector3d& p_left : {Eigen::Vector3d(0.3, -0.2, 2.0), Eigen::Vector3d(-0.5, 0.4, 4.0)}) {
    const Eigen::Vector3d p_rect = r_left * p_left;
    const Eigen::Vector3d p_rect_right = p_rect - Eigen::Vector3d(rect.baseline, 0, 0);
    const auto l = rect.camera.project(p_rect);
    const auto r = rect.camera.project(p_rect_right);
    ASSERT_TRUE(l && r);
    EXPECT_NEAR(l->y(), r->y(), 1e-9);
    EXPECT_NEAR(l->x() - r->x(), rect.bf() / p_rect.z(), 1e-9);
  }
}

TEST(Calibration, SaveLoadRoundTrip) {
  const auto dir = std::filesystem::temp_directory_path() / "modslam_calibration_test";
  std::filesystem::create_directories(dir);
  const RgbdCamera rgbd{PinholeCamera(640, 480, 585, 585, 320, 240), 1000.0, 0.075};
  saveCalibration(rgbd, dir / "rgbd.yaml");
  const auto loaded = std::get<RgbdCamera>(loadCalibration(dir / "rgbd.yaml"));
  EXPECT_DOUBLE_EQ(loaded.camera.fx(), 585);
  EXPECT_DOUBLE_EQ(loaded.depth_scale, 1000.0);
  EXPECT_DOUBLE_EQ(loaded.baseline, 0.075);

  StereoCalibration stereo{{eurocCam0(), eurocCam0(), SE3(Eigen::Quaterniond::Identity(), {0.11, 0, 0})},
                           false};
  saveCalibration(stereo, dir / "stereo.yaml");
  const auto s = std::get<StereoCalibration>(loadCalibration(dir / "stereo.yaml"));
  EXPECT_FALSE(s.rectified);
  EXPECT_NEAR(s.rig.left.distortion().k1, -0.28340811, 1e-12);
  EXPECT_NEAR(s.rig.T_left_right.translation().x(), 0.11, 1e-12);
  std::filesystem::remove_all(dir);
}

TEST(Calibration, UnregisteredDepthCameraRoundTripsAndParses) {
  const auto dir = std::filesystem::temp_directory_path() / "modslam_calibration_depth";
  std::filesystem::create_directories(dir);
  const RgbdCamera rgbd{PinholeCamera(640, 480, 525, 525, 320, 240), 1000.0, 0.08,
                        DepthSensor{PinholeCamera(320, 240, 290, 291, 160, 120),
                                    SE3(Eigen::Quaterniond::Identity(), {0.025, -0.001, 0.002})}};
  saveCalibration(rgbd, dir / "rgbd.yaml");
  const auto loaded = std::get<RgbdCamera>(loadCalibration(dir / "rgbd.yaml"));
  ASSERT_TRUE(loaded.unregistered_depth);
  EXPECT_EQ(loaded.unregistered_depth->camera.width(), 320);
  EXPECT_DOUBLE_EQ(loaded.unregistered_depth->camera.fy(), 291);
  EXPECT_NEAR(loaded.unregistered_depth->T_color_depth.translation().x(), 0.025, 1e-12);

  // The shipped 7-Scenes file: colour 525, depth 585 at the colour size, identity extrinsics.
  const auto seven = std::get<RgbdCamera>(
      loadCalibration(std::filesystem::path(MODSLAM_SOURCE_DIR) / "bringup/calibration/7scenes.yaml"));
  EXPECT_DOUBLE_EQ(seven.camera.fx(), 525);
  ASSERT_TRUE(seven.unregistered_depth);
  EXPECT_DOUBLE_EQ(seven.unregistered_depth->camera.fx(), 585);
  EXPECT_EQ(seven.unregistered_depth->camera.width(), 640);
  EXPECT_NEAR(seven.unregistered_depth->T_color_depth.translation().norm(), 0, 1e-12);

  {
    std::ofstream f(dir / "bad.yaml");
    f << "type: rgbd\nwidth: 640\nheight: 480\nfx: 500\nfy: 500\ncx: 320\ncy: 240\ndepth_scale: 1000\n"
         "depth_camera: {fx: 585, fy: 585, cx: 320, cy: 240, T_color_depth: [1, 0, 0]}\n";
  }
  try {
    loadCalibration(dir / "bad.yaml");
    FAIL() << "a 3-value T_color_depth was accepted";
  } catch (const CalibrationError& e) {
    EXPECT_NE(std::string(e.what()).find("depth_camera.T_color_depth"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

TEST(Calibration, ErrorsNameFileAndKey) {
  const auto dir = std::filesystem::temp_directory_path() / "modslam_calibration_errors";
  std::filesystem::create_directories(dir);
  const auto path = dir / "bad.yaml";
  {
    std::ofstream f(path);
    f << "type: rgbd\nwidth: 640\nheight: 480\nfx: 500\nfy: 500\ncx: 320\n";
  }
  try {
    loadCalibration(path);
    FAIL() << "missing cy accepted";
  } catch (const CalibrationError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.yaml"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("'cy'"), std::string::npos);
  }
  EXPECT_THROW(loadCalibration(dir / "missing.yaml"), CalibrationError);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace modslam
