#include <cstdint>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "core/camera/calibration.hpp"
#include "services/datasets/dataset.hpp"
#include "services/datasets/kitti_dataset.hpp"
#include "tests/services/dataset_test_support.hpp"

namespace modslam {
namespace {

using dataset_test::contains;
using dataset_test::datasetError;
using dataset_test::TempDirectory;
using dataset_test::writeImage;
using dataset_test::writeText;

// KITTI odometry sequence 00's projection matrices, 0.54 m baseline.
const char* kCalib =
    "P0: 7.188560000000e+02 0.000000000000e+00 6.071928000000e+02 0.000000000000e+00 0.000000000000e+00 "
    "7.188560000000e+02 1.852157000000e+02 0.000000000000e+00 0.000000000000e+00 0.000000000000e+00 "
    "1.000000000000e+00 0.000000000000e+00\n"
    "P1: 7.188560000000e+02 0.000000000000e+00 6.071928000000e+02 -3.861448000000e+02 0.000000000000e+00 "
    "7.188560000000e+02 1.852157000000e+02 0.000000000000e+00 0.000000000000e+00 0.000000000000e+00 "
    "1.000000000000e+00 0.000000000000e+00\n"
    "P2: 7.188560000000e+02 0.000000000000e+00 6.071928000000e+02 4.538225000000e+01 0.000000000000e+00 "
    "7.188560000000e+02 1.852157000000e+02 -1.130887000000e-01 0.000000000000e+00 0.000000000000e+00 "
    "1.000000000000e+00 3.779761000000e-03\n"
    "P3: 7.188560000000e+02 0.000000000000e+00 6.071928000000e+02 -3.372877000000e+02 0.000000000000e+00 "
    "7.188560000000e+02 1.852157000000e+02 2.369057000000e+00 0.000000000000e+00 0.000000000000e+00 "
    "1.000000000000e+00 4.915215000000e-03\n"
    "Tr: 4.276802385584e-04 -9.999672484946e-01 -8.084491683471e-03 -1.198459927713e-02 "
    "-7.210626507497e-03 8.081198471645e-03 -9.999413164504e-01 -5.403984729748e-02 9.999738645903e-01 "
    "4.859485810390e-04 -7.206933692422e-03 -2.921968648686e-01\n";

const char* kPoses =
    "1.000000e+00 0.000000e+00 0.000000e+00 0.000000e+00 0.000000e+00 1.000000e+00 0.000000e+00 0.000000e+00 "
    "0.000000e+00 0.000000e+00 1.000000e+00 0.000000e+00\n"
    "1.000000e+00 0.000000e+00 0.000000e+00 -1.0e-02 0.000000e+00 1.000000e+00 0.000000e+00 0.000000e+00 "
    "0.000000e+00 0.000000e+00 1.000000e+00 8.0e-01\n"
    "0.0e+00 -1.0e+00 0.0e+00 0.0e+00 1.0e+00 0.0e+00 0.0e+00 0.0e+00 0.0e+00 0.0e+00 1.0e+00 1.6e+00\n";

// The official layout: <dir>/sequences/07 with the poses in <dir>/poses/07.txt. Three 16x12 frames, the
// left image k grey 10 + k, the right 100 + k.
std::filesystem::path writeKittiSequence(const std::filesystem::path& dir) {
  const auto root = dir / "sequences" / "07";
  for (int k = 0; k < 3; ++k) {
    const std::string name = "00000" + std::to_string(k) + ".png";
    writeImage(root / "image_0" / name, cv::Mat(12, 16, CV_8UC1, cv::Scalar(10 + k)));
    writeImage(root / "image_1" / name, cv::Mat(12, 16, CV_8UC1, cv::Scalar(100 + k)));
  }
  writeText(root / "times.txt", "0.000000e+00\n1.036781e-01\n2.073623e-01\n");
  writeText(root / "calib.txt", kCalib);
  writeText(dir / "poses" / "07.txt", kPoses);
  return root;
}

const StereoFrame& stereoFrame(const SensorFrame& frame) {
  return std::get<StereoFrame>(frame);
}

TEST(DatasetKitti, ReadsOfficialLayout) {
  TempDirectory dir;
  const auto root = writeKittiSequence(dir.path());
  const KittiDataset dataset(root);
  EXPECT_EQ(dataset.kind(), "kitti");
  ASSERT_EQ(dataset.size(), 3u);
  EXPECT_DOUBLE_EQ(dataset.stamp(0), 0.0);
  EXPECT_DOUBLE_EQ(dataset.stamp(2), 0.2073623);
  EXPECT_EQ(dataset.imagePath("image_1", 2), root / "image_1" / "000002.png");

  const StereoFrame frame = stereoFrame(dataset.load(1));
  EXPECT_EQ(frame.sequence, 1u);
  EXPECT_DOUBLE_EQ(frame.stamp, 0.1036781);
  EXPECT_EQ(frame.left.type(), CV_8UC1);
  EXPECT_EQ(frame.left.size(), cv::Size(16, 12));
  EXPECT_EQ(frame.left.at<std::uint8_t>(2, 2), 11);
  EXPECT_EQ(frame.right.at<std::uint8_t>(2, 2), 101);

  const StereoCalibration& stereo = std::get<StereoCalibration>(dataset.calibration());
  EXPECT_TRUE(stereo.rectified);
  EXPECT_EQ(stereo.rig.left.width(), 16);
  EXPECT_EQ(stereo.rig.left.height(), 12);
  EXPECT_DOUBLE_EQ(stereo.rig.left.fx(), 718.856);
  EXPECT_DOUBLE_EQ(stereo.rig.left.fy(), 718.856);
  EXPECT_DOUBLE_EQ(stereo.rig.left.cx(), 607.1928);
  EXPECT_DOUBLE_EQ(stereo.rig.left.cy(), 185.2157);
  EXPECT_TRUE(stereo.rig.left.distortion().isZero());
  EXPECT_NEAR(stereo.rig.T_left_right.translation().x(), 386.1448 / 718.856, 1e-12);
  EXPECT_NEAR(stereo.rig.T_left_right.translation().x(), 0.537, 1e-3);
  EXPECT_NEAR(stereo.rig.T_left_right.rotationAngle(), 0, 1e-12);
  EXPECT_NEAR(rectifiedStereoCamera(stereo).baseline, 0.537, 1e-3);

  const Trajectory& truth = dataset.groundTruth();
  ASSERT_EQ(truth.size(), 3u);
  EXPECT_DOUBLE_EQ(truth[1].stamp, 0.1036781);
  EXPECT_NEAR((truth[1].T_world_camera.translation() - Eigen::Vector3d(-0.01, 0, 0.8)).norm(), 0, 1e-12);
  EXPECT_NEAR(truth[2].T_world_camera.rotationAngle(), M_PI / 2, 1e-9);
  // Row-major 3x4: the first row is (0 -1 0), so the camera's y axis maps to world -x.
  EXPECT_NEAR(
      (truth[2].T_world_camera.rotationMatrix() * Eigen::Vector3d::UnitY() + Eigen::Vector3d::UnitX()).norm(),
      0, 1e-9);

  EXPECT_EQ(openDataset(root)->kind(), "kitti");
}

TEST(DatasetKitti, PrefersPosesTxtInTheSequence) {
  TempDirectory dir;
  const auto root = writeKittiSequence(dir.path());
  writeText(root / "poses.txt", std::string(kPoses).substr(0, std::string(kPoses).find('\n') + 1) +
                                    "1 0 0 5 0 1 0 0 0 0 1 0\n1 0 0 6 0 1 0 0 0 0 1 0\n");
  const KittiDataset dataset(root);
  ASSERT_EQ(dataset.groundTruth().size(), 3u);
  EXPECT_DOUBLE_EQ(dataset.groundTruth()[2].T_world_camera.translation().x(), 6);
}

TEST(DatasetKitti, WithoutPosesGroundTruthIsEmpty) {
  TempDirectory dir;
  const auto root = writeKittiSequence(dir.path());
  std::filesystem::remove(dir.path() / "poses" / "07.txt");
  EXPECT_TRUE(KittiDataset(root).groundTruth().empty());
}

TEST(DatasetKitti, PoseCountMustMatchTheFrames) {
  TempDirectory dir;
  const auto root = writeKittiSequence(dir.path());
  writeText(root / "times.txt", "0.0\n0.1\n");
  const std::string message = datasetError([&] { KittiDataset dataset(root); });
  EXPECT_TRUE(contains(message, (dir.path() / "poses" / "07.txt").string() + ":3: more poses")) << message;
}

TEST(DatasetKitti, BadLinesNameFileAndLine) {
  TempDirectory dir;
  const auto root = writeKittiSequence(dir.path());
  writeText(root / "calib.txt",
            std::string(kCalib).substr(0, std::string(kCalib).find('\n') + 1) + "P1: 1 2 3\n");
  const std::string calib = datasetError([&] { KittiDataset dataset(root); });
  EXPECT_TRUE(contains(calib, (root / "calib.txt").string() + ":2: expected 'P1: 12 values'")) << calib;

  writeText(root / "times.txt", "0.0\n0.2\n0.1\n");
  const std::string times = datasetError([&] { KittiDataset dataset(root); });
  EXPECT_TRUE(contains(times, (root / "times.txt").string() + ":3:")) << times;
  EXPECT_TRUE(contains(times, "does not increase")) << times;
}

TEST(DatasetKitti, MissingOrUndecodableImageNamesTheFile) {
  TempDirectory dir;
  const auto root = writeKittiSequence(dir.path());
  writeText(root / "image_1" / "000001.png", "not an image");
  std::filesystem::remove(root / "image_0" / "000002.png");
  const KittiDataset dataset(root);
  const std::string undecodable = datasetError([&] { dataset.load(1); });
  EXPECT_TRUE(contains(undecodable, (root / "image_1" / "000001.png").string() + ": cannot decode"))
      << undecodable;
  const std::string missing = datasetError([&] { dataset.load(2); });
  EXPECT_TRUE(contains(missing, (root / "image_0" / "000002.png").string() + ": missing")) << missing;
}

}  // namespace
}  // namespace modslam
