#include <cmath>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "core/camera/calibration.hpp"
#include "core/geometry/trajectory.hpp"
#include "services/datasets/dataset.hpp"
#include "services/datasets/tum_dataset.hpp"
#include "tests/services/dataset_test_support.hpp"

namespace modslam {
namespace {

using dataset_test::contains;
using dataset_test::datasetError;
using dataset_test::TempDirectory;
using dataset_test::writeImage;
using dataset_test::writeText;

const RgbdCamera kCamera{PinholeCamera(16, 12, 20, 21, 7.5, 5.5), 5000.0, 0.08};

// Four colour and four depth images; the last colour image has no depth within 0.02 s, so three frames.
// Frame i has colour (10 i, 20, 30) and depth 1000 (i + 1), which tells the tests which files were paired.
void writeTumSequence(const std::filesystem::path& root) {
  const char* color_stamps[] = {"1.000", "1.033", "1.066", "1.200"};
  const char* depth_stamps[] = {"1.004", "1.030", "1.071", "1.250"};
  std::string rgb = "# color images\n# timestamp filename\n";
  std::string depth = "# depth maps\n# timestamp filename\n";
  for (int i = 0; i < 4; ++i) {
    rgb += std::string(color_stamps[i]) + " rgb/" + color_stamps[i] + ".png\n";
    depth += std::string(depth_stamps[i]) + " depth/" + depth_stamps[i] + ".png\n";
    writeImage(root / "rgb" / (std::string(color_stamps[i]) + ".png"),
               cv::Mat(12, 16, CV_8UC3, cv::Scalar(10 * i, 20, 30)));
    writeImage(root / "depth" / (std::string(depth_stamps[i]) + ".png"),
               cv::Mat(12, 16, CV_16UC1, cv::Scalar(1000 * (i + 1))));
  }
  writeText(root / "rgb.txt", rgb);
  writeText(root / "depth.txt", depth);
  saveCalibration(kCamera, root / "calibration.yaml");
  writeTumTrajectory({{1.0, SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1, 2, 3))},
                      {1.05, SE3(Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ())),
                                 Eigen::Vector3d(1.1, 2, 3))}},
                     root / "groundtruth.txt");
}

const RgbdFrame& rgbd(const SensorFrame& frame) {
  return std::get<RgbdFrame>(frame);
}

TEST(DatasetTum, AssociatesColourAndDepthByNearestStamp) {
  TempDirectory dir;
  writeTumSequence(dir.path());
  const TumDataset dataset(dir.path());
  EXPECT_EQ(dataset.kind(), "tum");
  ASSERT_EQ(dataset.size(), 3u);
  EXPECT_EQ(dataset.unassociatedColorFrames(), 1u);
  EXPECT_DOUBLE_EQ(dataset.stamp(0), 1.0);
  EXPECT_DOUBLE_EQ(dataset.stamp(1), 1.033);
  EXPECT_DOUBLE_EQ(dataset.stamp(2), 1.066);
  EXPECT_EQ(dataset.frameFiles(1).depth, dir.path() / "depth" / "1.030.png");

  const RgbdFrame frame = rgbd(dataset.load(2));
  EXPECT_DOUBLE_EQ(frame.stamp, 1.066);
  EXPECT_EQ(frame.sequence, 2u);
  EXPECT_EQ(frame.color.type(), CV_8UC3);
  EXPECT_EQ(frame.color.size(), cv::Size(16, 12));
  EXPECT_EQ(frame.color.at<cv::Vec3b>(5, 5), cv::Vec3b(20, 20, 30));
  EXPECT_EQ(frame.depth.type(), CV_16UC1);
  EXPECT_EQ(frame.depth.at<std::uint16_t>(5, 5), 3000);

  const RgbdCamera& camera = std::get<RgbdCamera>(dataset.calibration());
  EXPECT_EQ(camera.camera.width(), 16);
  EXPECT_DOUBLE_EQ(camera.camera.fx(), 20);
  EXPECT_DOUBLE_EQ(camera.camera.cy(), 5.5);
  EXPECT_DOUBLE_EQ(camera.depth_scale, 5000);

  ASSERT_EQ(dataset.groundTruth().size(), 2u);
  EXPECT_DOUBLE_EQ(dataset.groundTruth()[1].stamp, 1.05);
  EXPECT_NEAR(dataset.groundTruth()[1].T_world_camera.translation().x(), 1.1, 1e-9);
  EXPECT_NEAR(dataset.groundTruth()[1].T_world_camera.rotationAngle(), 0.1, 1e-6);

  EXPECT_EQ(openDataset(dir.path())->kind(), "tum");
}

TEST(DatasetTum, AssociatesEachDepthOnceClosestPairFirst) {
  TempDirectory dir;
  writeTumSequence(dir.path());
  // Both colour images are within 0.02 s of the one depth image; the closer one (1.010) gets it.
  writeText(dir.path() / "rgb.txt", "1.000 rgb/1.000.png\n1.010 rgb/1.033.png\n");
  writeText(dir.path() / "depth.txt", "1.006 depth/1.004.png\n");
  const TumDataset dataset(dir.path());
  ASSERT_EQ(dataset.size(), 1u);
  EXPECT_DOUBLE_EQ(dataset.stamp(0), 1.010);
  EXPECT_EQ(dataset.unassociatedColorFrames(), 1u);
}

TEST(DatasetTum, UsesAssociationsFileWhenPresent) {
  TempDirectory dir;
  writeTumSequence(dir.path());
  // Pairs nearest association would not make, to show the file wins.
  writeText(dir.path() / "associations.txt",
            "1.000 rgb/1.000.png 1.071 depth/1.071.png\n1.033 rgb/1.033.png 1.004 depth/1.004.png\n"
            "1.066 rgb/1.066.png 1.030 depth/1.030.png\n");
  const TumDataset dataset(dir.path());
  ASSERT_EQ(dataset.size(), 3u);
  EXPECT_EQ(dataset.unassociatedColorFrames(), 0u);
  EXPECT_DOUBLE_EQ(dataset.stamp(1), 1.033);
  EXPECT_EQ(rgbd(dataset.load(0)).depth.at<std::uint16_t>(0, 0), 3000);
  EXPECT_EQ(rgbd(dataset.load(1)).depth.at<std::uint16_t>(0, 0), 1000);
  EXPECT_EQ(rgbd(dataset.load(1)).color.at<cv::Vec3b>(0, 0), cv::Vec3b(10, 20, 30));
}

TEST(DatasetTum, ReadsSevenScenesIntrinsicsWithMillimetreDepth) {
  TempDirectory dir;
  writeTumSequence(dir.path());
  std::filesystem::remove(dir.path() / "calibration.yaml");
  writeText(dir.path() / "camera-intrinsics.txt",
            "5.850000000000000000e+02 0.000000000000000000e+00 3.200000000000000000e+02\n"
            "0.000000000000000000e+00 5.860000000000000000e+02 2.400000000000000000e+02\n"
            "0.000000000000000000e+00 0.000000000000000000e+00 1.000000000000000000e+00\n");
  const TumDataset dataset(dir.path());
  const RgbdCamera& camera = dataset.camera();
  EXPECT_DOUBLE_EQ(camera.depth_scale, 1000);
  EXPECT_DOUBLE_EQ(camera.camera.fx(), 585);
  EXPECT_DOUBLE_EQ(camera.camera.fy(), 586);
  EXPECT_DOUBLE_EQ(camera.camera.cx(), 320);
  EXPECT_DOUBLE_EQ(camera.camera.cy(), 240);
  EXPECT_EQ(camera.camera.width(), 16);  // from the first colour image
  EXPECT_EQ(camera.camera.height(), 12);
}

TEST(DatasetTum, CalibrationOverrideWins) {
  TempDirectory dir;
  writeTumSequence(dir.path());
  RgbdCamera other = kCamera;
  other.camera = PinholeCamera(16, 12, 30, 31, 8, 6);
  other.depth_scale = 1000;
  const auto override_path = dir.path() / "other.yaml";
  saveCalibration(other, override_path);
  const TumDataset dataset(dir.path(), override_path);
  EXPECT_DOUBLE_EQ(dataset.camera().camera.fx(), 30);
  EXPECT_DOUBLE_EQ(dataset.camera().depth_scale, 1000);
}

TEST(DatasetTum, MissingCalibrationAsksForOne) {
  TempDirectory dir;
  writeTumSequence(dir.path());
  std::filesystem::remove(dir.path() / "calibration.yaml");
  const std::string message = datasetError([&] { TumDataset dataset(dir.path()); });
  EXPECT_TRUE(contains(message, "--calibration")) << message;
  EXPECT_TRUE(contains(message, "camera-intrinsics.txt")) << message;
}

TEST(DatasetTum, RejectsStereoCalibration) {
  TempDirectory dir;
  writeTumSequence(dir.path());
  StereoCalibration stereo;
  stereo.rig.left = stereo.rig.right = kCamera.camera;
  stereo.rig.T_left_right = SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.1, 0, 0));
  saveCalibration(stereo, dir.path() / "calibration.yaml");
  const std::string message = datasetError([&] { TumDataset dataset(dir.path()); });
  EXPECT_TRUE(contains(message, "calibration.yaml")) << message;
  EXPECT_TRUE(contains(message, "stereo")) << message;
}

TEST(DatasetTum, MissingRgbListNamesTheFile) {
  TempDirectory dir;
  writeTumSequence(dir.path());
  std::filesystem::remove(dir.path() / "rgb.txt");
  const std::string message = datasetError([&] { TumDataset dataset(dir.path()); });
  EXPECT_TRUE(contains(message, (dir.path() / "rgb.txt").string())) << message;
  EXPECT_TRUE(contains(message, "missing")) << message;
}

TEST(DatasetTum, BadLineNamesFileAndLine) {
  TempDirectory dir;
  writeTumSequence(dir.path());
  writeText(dir.path() / "rgb.txt", "# color images\n\n1.000 rgb/1.000.png\n1.033\n");
  const std::string message = datasetError([&] { TumDataset dataset(dir.path()); });
  EXPECT_TRUE(contains(message, (dir.path() / "rgb.txt").string() + ":4: expected 'timestamp path'"))
      << message;

  writeText(dir.path() / "associations.txt", "1.000 rgb/1.000.png x depth/1.004.png\n");
  const std::string associations = datasetError([&] { TumDataset dataset(dir.path()); });
  EXPECT_TRUE(contains(associations, (dir.path() / "associations.txt").string() + ":1:")) << associations;
}

TEST(DatasetTum, NonMonotonicStampIsAnError) {
  TempDirectory dir;
  writeTumSequence(dir.path());
  writeText(dir.path() / "depth.txt",
            "1.004 depth/1.004.png\n1.071 depth/1.071.png\n1.030 depth/1.030.png\n");
  const std::string message = datasetError([&] { TumDataset dataset(dir.path()); });
  EXPECT_TRUE(contains(message, (dir.path() / "depth.txt").string() + ":3:")) << message;
  EXPECT_TRUE(contains(message, "does not increase")) << message;
}

TEST(DatasetTum, UndecodableOrMissingImageNamesTheFile) {
  TempDirectory dir;
  writeTumSequence(dir.path());
  writeText(dir.path() / "rgb" / "1.033.png", "this is not a PNG");
  std::filesystem::remove(dir.path() / "depth" / "1.071.png");
  const TumDataset dataset(dir.path());
  const std::string undecodable = datasetError([&] { dataset.load(1); });
  EXPECT_TRUE(contains(undecodable, (dir.path() / "rgb" / "1.033.png").string())) << undecodable;
  EXPECT_TRUE(contains(undecodable, "cannot decode")) << undecodable;
  const std::string missing = datasetError([&] { dataset.load(2); });
  EXPECT_TRUE(contains(missing, (dir.path() / "depth" / "1.071.png").string())) << missing;
  EXPECT_TRUE(contains(missing, "missing")) << missing;
}

TEST(DatasetTum, DepthOfWrongTypeOrSizeIsAnError) {
  TempDirectory dir;
  writeTumSequence(dir.path());
  writeImage(dir.path() / "depth" / "1.004.png", cv::Mat(12, 16, CV_8UC1, cv::Scalar(7)));
  writeImage(dir.path() / "depth" / "1.030.png", cv::Mat(6, 8, CV_16UC1, cv::Scalar(7)));
  const TumDataset dataset(dir.path());
  const std::string type = datasetError([&] { dataset.load(0); });
  EXPECT_TRUE(contains(type, (dir.path() / "depth" / "1.004.png").string())) << type;
  EXPECT_TRUE(contains(type, "16-bit")) << type;
  const std::string size = datasetError([&] { dataset.load(1); });
  EXPECT_TRUE(contains(size, (dir.path() / "depth" / "1.030.png").string())) << size;
  EXPECT_TRUE(contains(size, "8x6")) << size;
}

TEST(DatasetTum, ColourOfWrongSizeIsAnError) {
  TempDirectory dir;
  writeTumSequence(dir.path());
  writeImage(dir.path() / "rgb" / "1.000.png", cv::Mat(6, 8, CV_8UC3, cv::Scalar(7, 7, 7)));
  const TumDataset dataset(dir.path());
  const std::string message = datasetError([&] { dataset.load(0); });
  EXPECT_TRUE(contains(message, "calibration says 16x12")) << message;
}

TEST(DatasetSevenScenes, LoadsSharedClip) {
  const auto root = dataset_test::sharedDataSet("7scenes_tsdf1000");
  if (!std::filesystem::is_directory(root))
    GTEST_SKIP() << "shared data set 7scenes_tsdf1000 not found at " << root << "; skipping";
  const auto dataset = openDataset(root);
  EXPECT_EQ(dataset->kind(), "tum");
  ASSERT_EQ(dataset->size(), 1000u);
  EXPECT_DOUBLE_EQ(dataset->stamp(0), 0.0);
  EXPECT_NEAR(dataset->stamp(999), 999.0 / 30.0, 1e-5);

  const RgbdCamera& camera = std::get<RgbdCamera>(dataset->calibration());
  EXPECT_DOUBLE_EQ(camera.depth_scale, 1000);
  EXPECT_DOUBLE_EQ(camera.camera.fx(), 585);
  EXPECT_DOUBLE_EQ(camera.camera.fy(), 585);
  EXPECT_DOUBLE_EQ(camera.camera.cx(), 320);
  EXPECT_DOUBLE_EQ(camera.camera.cy(), 240);
  EXPECT_EQ(camera.camera.width(), 640);
  EXPECT_EQ(camera.camera.height(), 480);

  for (std::size_t index : {std::size_t{0}, std::size_t{999}}) {
    const RgbdFrame frame = rgbd(dataset->load(index));
    EXPECT_EQ(frame.sequence, index);
    EXPECT_EQ(frame.color.type(), CV_8UC3);
    EXPECT_EQ(frame.color.size(), cv::Size(640, 480));
    EXPECT_EQ(frame.depth.type(), CV_16UC1);
    // The README: 89-96 % valid depth between 0.8 and 3.5 m on frames 0 and 999.
    const double valid = cv::countNonZero(frame.depth) / static_cast<double>(frame.depth.total());
    EXPECT_GT(valid, 0.85);
    double min_mm = 0, max_mm = 0;
    cv::minMaxLoc(frame.depth, &min_mm, &max_mm, nullptr, nullptr, frame.depth > 0);
    EXPECT_GT(min_mm / camera.depth_scale, 0.3);
    EXPECT_LT(max_mm / camera.depth_scale, 6.0);
  }

  const Trajectory& truth = dataset->groundTruth();
  ASSERT_EQ(truth.size(), 1000u);
  double path_length = 0;
  for (std::size_t i = 1; i < truth.size(); ++i)
    path_length += (truth[i].T_world_camera.translation() - truth[i - 1].T_world_camera.translation()).norm();
  EXPECT_NEAR(path_length, 7.416, 0.01);  // the README's 7.416 m
}

}  // namespace
}  // namespace modslam
