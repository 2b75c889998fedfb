#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iomanip>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "core/camera/calibration.hpp"
#include "core/geometry/trajectory.hpp"
#include "services/datasets/dataset.hpp"
#include "services/datasets/euroc_dataset.hpp"
#include "tests/services/dataset_test_support.hpp"

namespace modslam {
namespace {

using dataset_test::contains;
using dataset_test::datasetError;
using dataset_test::TempDirectory;
using dataset_test::writeImage;
using dataset_test::writeText;

constexpr std::uint64_t kFirstStampNs = 1403715273262142976;
constexpr std::uint64_t kPeriodNs = 50'000'000;

// EuRoC's cam0 extrinsics (rounded), and cam1 0.11 m to its right.
SE3 bodyFromCam0() {
  Eigen::Matrix3d r;
  r << 0.0148655, -0.9998809, 0.0041403, 0.9995572, 0.0149672, 0.0257155, -0.0257744, 0.0037562, 0.9996607;
  return SE3(r, Eigen::Vector3d(-0.0216401, -0.0646770, 0.0098107));
}
SE3 bodyFromCam1() {
  return bodyFromCam0() * SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.11, 0, 0));
}

// A sensor.yaml as EuRoC writes it; the key and list arguments let the tests break it.
std::string sensorYaml(const SE3& T_BS, double fu, const std::string& intrinsics_key = "intrinsics",
                       const std::string& distortion = "-0.28, 0.07, 0.0002, 1.7e-05") {
  std::ostringstream out;
  out << std::setprecision(17);
  out << "%YAML:1.0\n# General sensor definitions.\nsensor_type: camera\ncomment: VI-Sensor\n\n";
  out << "T_BS:\n  cols: 4\n  rows: 4\n  data: [";
  const Eigen::Matrix4d m = T_BS.matrix();
  for (int i = 0; i < 16; ++i)
    out << m(i / 4, i % 4) << (i == 15 ? "]\n" : (i % 4 == 3 ? ",\n         " : ", "));
  out << "rate_hz: 20\nresolution: [16, 12]\ncamera_model: pinhole\n";
  out << intrinsics_key << ": [" << fu << ", 21.0, 8.0, 6.0] #fu, fv, cu, cv\n";
  out << "distortion_model: radial-tangential\n";
  out << "distortion_coefficients: [" << distortion << "]\n";
  return out.str();
}

// Body poses of the state ground truth, in the csv's order p xyz, q wxyz.
const SE3 kWorldFromBody[] = {SE3(Eigen::Quaterniond(0.060514, -0.828459, -0.058956, -0.553641),
                                  Eigen::Vector3d(0.878612, 2.142470, 0.947262)),
                              SE3(Eigen::Quaterniond(0.060571, -0.828433, -0.059051, -0.553664),
                                  Eigen::Vector3d(0.878658, 2.142398, 0.947252))};

// cam0 has frames 0, 1, 2, 4 and cam1 frames 0, 1, 2, 3 (of a 20 Hz clock): three pairs, two unpaired images.
// Left image k is grey 10 + k, right 100 + k.
void writeEurocSequence(const std::filesystem::path& root) {
  const auto mav0 = root / "mav0";
  std::string cam0 = "#timestamp [ns],filename\n", cam1 = cam0;
  for (int k : {0, 1, 2, 4}) {
    const std::string name = std::to_string(kFirstStampNs + k * kPeriodNs) + ".png";
    cam0 += name.substr(0, name.size() - 4) + "," + name + "\n";
    writeImage(mav0 / "cam0" / "data" / name, cv::Mat(12, 16, CV_8UC1, cv::Scalar(10 + k)));
  }
  for (int k : {0, 1, 2, 3}) {
    const std::string name = std::to_string(kFirstStampNs + k * kPeriodNs) + ".png";
    cam1 += name.substr(0, name.size() - 4) + "," + name + "\n";
    writeImage(mav0 / "cam1" / "data" / name, cv::Mat(12, 16, CV_8UC1, cv::Scalar(100 + k)));
  }
  writeText(mav0 / "cam0" / "data.csv", cam0);
  writeText(mav0 / "cam1" / "data.csv", cam1);
  writeText(mav0 / "cam0" / "sensor.yaml", sensorYaml(bodyFromCam0(), 20.0));
  writeText(mav0 / "cam1" / "sensor.yaml", sensorYaml(bodyFromCam1(), 20.5));
  std::ostringstream truth;
  truth
      << std::setprecision(17)
      << "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z []\n";
  for (int k = 0; k < 2; ++k) {
    const SE3& T = kWorldFromBody[k];
    truth << kFirstStampNs + k * kPeriodNs << "," << T.translation().x() << "," << T.translation().y() << ","
          << T.translation().z() << "," << T.rotation().w() << "," << T.rotation().x() << ","
          << T.rotation().y() << "," << T.rotation().z() << "\n";
  }
  writeText(mav0 / "state_groundtruth_estimate0" / "data.csv", truth.str());
}

const StereoFrame& stereoFrame(const SensorFrame& frame) {
  return std::get<StereoFrame>(frame);
}

double rotationDegrees(const SE3& a, const SE3& b) {
  return (a.inverse() * b).rotationAngle() * 180.0 / M_PI;
}

TEST(DatasetEuroc, PairsCamerasAndReadsSensorYaml) {
  TempDirectory dir;
  writeEurocSequence(dir.path());
  const EurocDataset dataset(dir.path());
  EXPECT_EQ(dataset.kind(), "euroc");
  ASSERT_EQ(dataset.size(), 3u);
  EXPECT_EQ(dataset.unpairedImages(), 2u);
  EXPECT_NEAR(dataset.stamp(0), 1403715273.262142976, 1e-6);
  EXPECT_NEAR(dataset.stamp(2) - dataset.stamp(0), 0.1, 1e-6);
  EXPECT_EQ(dataset.frameFiles(1).stamp_ns, kFirstStampNs + kPeriodNs);

  const StereoFrame frame = stereoFrame(dataset.load(2));
  EXPECT_EQ(frame.sequence, 2u);
  EXPECT_DOUBLE_EQ(frame.stamp, dataset.stamp(2));
  EXPECT_EQ(frame.left.type(), CV_8UC1);
  EXPECT_EQ(frame.left.size(), cv::Size(16, 12));
  EXPECT_EQ(frame.left.at<std::uint8_t>(3, 3), 12);
  EXPECT_EQ(frame.right.at<std::uint8_t>(3, 3), 102);

  const StereoCalibration& stereo = std::get<StereoCalibration>(dataset.calibration());
  EXPECT_FALSE(stereo.rectified);
  EXPECT_EQ(stereo.rig.left.width(), 16);
  EXPECT_EQ(stereo.rig.left.height(), 12);
  EXPECT_DOUBLE_EQ(stereo.rig.left.fx(), 20.0);
  EXPECT_DOUBLE_EQ(stereo.rig.right.fx(), 20.5);
  EXPECT_DOUBLE_EQ(stereo.rig.left.fy(), 21.0);
  EXPECT_DOUBLE_EQ(stereo.rig.left.cx(), 8.0);
  EXPECT_DOUBLE_EQ(stereo.rig.left.distortion().k1, -0.28);
  EXPECT_DOUBLE_EQ(stereo.rig.left.distortion().p2, 1.7e-5);
  EXPECT_NEAR((stereo.rig.T_left_right.translation() - Eigen::Vector3d(0.11, 0, 0)).norm(), 0, 1e-9);
  EXPECT_NEAR(stereo.rig.T_left_right.rotationAngle(), 0, 1e-9);

  // Ground truth from the state csv, moved to cam0.
  ASSERT_EQ(dataset.groundTruth().size(), 2u);
  for (int k = 0; k < 2; ++k) {
    const StampedPose& pose = dataset.groundTruth()[k];
    const SE3 expected = kWorldFromBody[k] * bodyFromCam0();
    EXPECT_NEAR(pose.stamp, dataset.stamp(k), 1e-6);
    EXPECT_NEAR((pose.T_world_camera.translation() - expected.translation()).norm(), 0, 1e-9);
    EXPECT_NEAR(rotationDegrees(pose.T_world_camera, expected), 0, 1e-6);
  }

  EXPECT_EQ(openDataset(dir.path())->kind(), "euroc");
}

TEST(DatasetEuroc, PrefersCalibrationYamlAndCam0GroundTruthInRoot) {
  TempDirectory dir;
  writeEurocSequence(dir.path());
  StereoCalibration rectified;
  rectified.rig.left = rectified.rig.right = PinholeCamera(16, 12, 15, 15, 8, 6);
  rectified.rig.T_left_right = SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.2, 0, 0));
  rectified.rectified = true;
  saveCalibration(rectified, dir.path() / "calibration.yaml");
  writeTumTrajectory({{1403715273.3, SE3()}}, dir.path() / "groundtruth_cam0_tum.txt");
  // Neither sensor.yaml is needed any more.
  std::filesystem::remove(dir.path() / "mav0" / "cam0" / "sensor.yaml");
  std::filesystem::remove(dir.path() / "mav0" / "cam1" / "sensor.yaml");

  const EurocDataset dataset(dir.path());
  EXPECT_TRUE(dataset.stereo().rectified);
  EXPECT_DOUBLE_EQ(dataset.stereo().rig.left.fx(), 15);
  EXPECT_NEAR(dataset.stereo().rig.T_left_right.translation().x(), 0.2, 1e-12);
  ASSERT_EQ(dataset.groundTruth().size(), 1u);
  EXPECT_DOUBLE_EQ(dataset.groundTruth()[0].stamp, 1403715273.3);
}

TEST(DatasetEuroc, SensorYamlErrorsNameFileAndKey) {
  TempDirectory dir;
  writeEurocSequence(dir.path());
  const auto yaml = dir.path() / "mav0" / "cam1" / "sensor.yaml";
  writeText(yaml, sensorYaml(bodyFromCam1(), 20.5, "intrinsic"));
  const std::string missing = datasetError([&] { EurocDataset dataset(dir.path()); });
  EXPECT_TRUE(contains(missing, yaml.string())) << missing;
  EXPECT_TRUE(contains(missing, "'intrinsics'")) << missing;

  writeText(yaml, sensorYaml(bodyFromCam1(), 20.5, "intrinsics", "0.07, 0.0002, 1.7e-05"));
  const std::string short_list = datasetError([&] { EurocDataset dataset(dir.path()); });
  // Line 18 of the file (the %YAML line counts): the line numbers survive stripping the directive.
  EXPECT_TRUE(contains(short_list, yaml.string() + ":18: key 'distortion_coefficients' must list 4"))
      << short_list;
}

TEST(DatasetEuroc, BadCsvLineNamesFileAndLine) {
  TempDirectory dir;
  writeEurocSequence(dir.path());
  const auto csv = dir.path() / "mav0" / "cam0" / "data.csv";
  writeText(csv, "#timestamp [ns],filename\n1403715273262142976,a.png\n14037152733121431x4,b.png\n");
  const std::string message = datasetError([&] { EurocDataset dataset(dir.path()); });
  EXPECT_TRUE(contains(message, csv.string() + ":3: expected 'timestamp [ns],filename'")) << message;
}

TEST(DatasetEuroc, NonMonotonicStampIsAnError) {
  TempDirectory dir;
  writeEurocSequence(dir.path());
  const auto csv = dir.path() / "mav0" / "cam1" / "data.csv";
  writeText(csv, "#timestamp [ns],filename\n1403715273312143104,b.png\n1403715273262142976,a.png\n");
  const std::string message = datasetError([&] { EurocDataset dataset(dir.path()); });
  EXPECT_TRUE(contains(message, csv.string() + ":3:")) << message;
  EXPECT_TRUE(contains(message, "does not increase")) << message;
}

TEST(DatasetEuroc, UndecodableImageNamesTheFile) {
  TempDirectory dir;
  writeEurocSequence(dir.path());
  const auto image = dir.path() / "mav0" / "cam1" / "data" / (std::to_string(kFirstStampNs) + ".png");
  writeText(image, "GIF89a, not really");
  const EurocDataset dataset(dir.path());
  const std::string message = datasetError([&] { dataset.load(0); });
  EXPECT_TRUE(contains(message, image.string() + ": cannot decode")) << message;
}

TEST(DatasetEurocShared, LoadsV101Micro) {
  const auto root = dataset_test::sharedDataSet("euroc_v101_micro");
  if (!std::filesystem::is_directory(root))
    GTEST_SKIP() << "shared data set euroc_v101_micro not found at " << root << "; skipping";
  const auto dataset = openDataset(root);
  EXPECT_EQ(dataset->kind(), "euroc");
  ASSERT_EQ(dataset->size(), 95u);
  EXPECT_EQ(dynamic_cast<const EurocDataset&>(*dataset).unpairedImages(), 4u);  // cam1 lists 4 more
  EXPECT_NEAR(dataset->stamp(0), 1403715273.262, 1e-3);
  EXPECT_NEAR(dataset->stamp(94) - dataset->stamp(0), 4.70, 1e-3);

  for (std::size_t index : {std::size_t{0}, std::size_t{94}}) {
    const StereoFrame frame = stereoFrame(dataset->load(index));
    EXPECT_EQ(frame.sequence, index);
    EXPECT_EQ(frame.left.type(), CV_8UC1);
    EXPECT_EQ(frame.right.type(), CV_8UC1);
    EXPECT_EQ(frame.left.size(), cv::Size(752, 480));
    EXPECT_EQ(frame.right.size(), cv::Size(752, 480));
  }

  const StereoCalibration& stereo = std::get<StereoCalibration>(dataset->calibration());
  EXPECT_FALSE(stereo.rectified);
  const PinholeCamera& left = stereo.rig.left;
  const PinholeCamera& right = stereo.rig.right;
  EXPECT_EQ(left.width(), 752);
  EXPECT_EQ(left.height(), 480);
  EXPECT_DOUBLE_EQ(left.fx(), 458.654);
  EXPECT_DOUBLE_EQ(left.fy(), 457.296);
  EXPECT_DOUBLE_EQ(left.cx(), 367.215);
  EXPECT_DOUBLE_EQ(left.cy(), 248.375);
  EXPECT_DOUBLE_EQ(left.distortion().k1, -0.28340811);
  EXPECT_DOUBLE_EQ(left.distortion().p2, 1.76187114e-05);
  EXPECT_DOUBLE_EQ(right.fx(), 457.587);
  EXPECT_DOUBLE_EQ(right.cx(), 379.999);
  EXPECT_DOUBLE_EQ(right.distortion().k2, 0.07451284);
  EXPECT_NEAR(stereo.rig.T_left_right.translation().norm(), 0.110, 0.001);
  // cam1 is to the right of cam0 (+x).
  EXPECT_GT(stereo.rig.T_left_right.translation().x(), 0.109);

  // groundtruth_cam0_tum.txt (what the reader uses) against the same poses computed here from the csv.
  const Trajectory& truth = dataset->groundTruth();
  ASSERT_EQ(truth.size(), 933u);
  const Trajectory computed =
      readEurocGroundTruth(root / "mav0" / "state_groundtruth_estimate0" / "data.csv",
                           readEurocCameraSensor(root / "mav0" / "cam0" / "sensor.yaml").T_body_camera);
  ASSERT_EQ(computed.size(), truth.size());
  double worst_mm = 0, worst_deg = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    ASSERT_NEAR(computed[i].stamp, truth[i].stamp, 1e-4) << "pose " << i;
    worst_mm = std::max(
        worst_mm,
        1e3 * (computed[i].T_world_camera.translation() - truth[i].T_world_camera.translation()).norm());
    worst_deg = std::max(worst_deg, rotationDegrees(computed[i].T_world_camera, truth[i].T_world_camera));
  }
  EXPECT_LT(worst_mm, 1.0);
  EXPECT_LT(worst_deg, 0.01);

  // The README: 74 of the 95 frames have a ground-truth pose within 10 ms.
  std::size_t covered = 0;
  for (std::size_t i = 0; i < dataset->size(); ++i) {
    const double t = dataset->stamp(i);
    const auto near = std::lower_bound(truth.begin(), truth.end(), t - 0.01,
                                       [](const StampedPose& p, double s) { return p.stamp < s; });
    if (near != truth.end() && near->stamp <= t + 0.01) ++covered;
  }
  EXPECT_EQ(covered, 74u);
}

}  // namespace
}  // namespace modslam
