#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "core/camera/calibration.hpp"
#include "core/geometry/trajectory.hpp"
#include "services/synthetic/ray_cast_renderer.hpp"
#include "services/synthetic/sequence_writer.hpp"
#include "services/synthetic/synthetic_sensor.hpp"
#include "services/synthetic/synthetic_trajectory.hpp"
#include "services/synthetic/walking_movers.hpp"

namespace modslam::synthetic {
namespace {

namespace fs = std::filesystem;

const TexturedRoomScene& scene() {
  static const TexturedRoomScene instance(1);
  return instance;
}

class SyntheticSequenceWriter : public ::testing::Test {
 protected:
  void SetUp() override {
    directory_ =
        fs::temp_directory_path() / ("modslam_synth_" + std::to_string(::getpid()) + "_" +
                                     ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(directory_);
  }
  void TearDown() override { fs::remove_all(directory_); }

  fs::path directory_;
};

std::vector<std::string> lines(const fs::path& path) {
  std::ifstream file(path);
  std::vector<std::string> result;
  for (std::string line; std::getline(file, line);)
    result.push_back(line);
  return result;
}

std::vector<std::string> dataLines(const fs::path& path) {
  std::vector<std::string> result;
  for (const std::string& line : lines(path))
    if (!line.empty() && line[0] != '#') result.push_back(line);
  return result;
}

std::vector<std::string> fields(const std::string& line, char separator = ' ') {
  std::vector<std::string> result;
  std::istringstream stream(line);
  for (std::string field; std::getline(stream, field, separator);)
    result.push_back(field);
  return result;
}

std::string readAll(const fs::path& path) {
  std::ifstream file(path);
  std::ostringstream text;
  text << file.rdbuf();
  return text.str();
}

void expectSameTrajectory(const Trajectory& read, const Trajectory& written) {
  ASSERT_EQ(read.size(), written.size());
  for (std::size_t i = 0; i < read.size(); ++i) {
    EXPECT_NEAR(read[i].stamp, written[i].stamp, 1e-6);
    EXPECT_LT((read[i].T_world_camera.translation() - written[i].T_world_camera.translation()).norm(), 1e-8);
    EXPECT_LT((read[i].T_world_camera.inverse() * written[i].T_world_camera).rotationAngle(), 1e-7);
  }
}

TEST_F(SyntheticSequenceWriter, WritesTheTumRgbdLayoutWithNoisyMeasurements) {
  const Trajectory trajectory = makeSyntheticTrajectory(TrajectoryKind::kLoop, 5, 30.0);
  const RgbdCamera camera = syntheticRgbdCamera();
  writeRgbdSequence(directory_, scene(), trajectory, camera, SequenceOptions{1.0, 3, 2});

  const auto rgb = dataLines(directory_ / "rgb.txt");
  const auto depth = dataLines(directory_ / "depth.txt");
  const auto associations = dataLines(directory_ / "associations.txt");
  ASSERT_EQ(rgb.size(), 5u);
  ASSERT_EQ(depth.size(), 5u);
  ASSERT_EQ(associations.size(), 5u);
  EXPECT_EQ(lines(directory_ / "rgb.txt").front(), "# color images");
  EXPECT_EQ(rgb[1], "0.033333 rgb/0.033333.png");
  EXPECT_EQ(depth[4], "0.133333 depth/0.133333.png");
  EXPECT_EQ(associations[2], "0.066667 rgb/0.066667.png 0.066667 depth/0.066667.png");
  expectSameTrajectory(readTumTrajectory(directory_ / "groundtruth.txt"), trajectory);

  const CameraCalibration calibration = loadCalibration(directory_ / "calibration.yaml");
  ASSERT_TRUE(std::holds_alternative<RgbdCamera>(calibration));
  EXPECT_EQ(std::get<RgbdCamera>(calibration).camera.fx(), 525.0);
  EXPECT_EQ(std::get<RgbdCamera>(calibration).depth_scale, 5000.0);
  EXPECT_EQ(std::get<RgbdCamera>(calibration).baseline, 0.08);

  for (std::size_t i = 0; i < trajectory.size(); ++i) {
    const auto index = fields(associations[i]);
    ASSERT_EQ(index.size(), 4u);
    const cv::Mat colour = cv::imread((directory_ / index[1]).string(), cv::IMREAD_UNCHANGED);
    const cv::Mat stored = cv::imread((directory_ / index[3]).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(colour.type(), CV_8UC3) << index[1];
    ASSERT_EQ(stored.type(), CV_16UC1) << index[3];
    const RenderedRgbd exact = renderRgbd(scene(), camera.camera, trajectory[i].T_world_camera);

    // Pixel noise: zero mean, 2 grey levels (plus rounding) around the exact rendering.
    cv::Mat difference;
    cv::subtract(colour, exact.colour, difference, cv::noArray(), CV_32F);
    cv::Scalar mean, stddev;
    cv::meanStdDev(difference.reshape(1), mean, stddev);
    EXPECT_NEAR(mean[0], 0.0, 0.1);
    EXPECT_NEAR(stddev[0], 2.0, 0.25);

    // Depth: missing exactly where the sensor model drops it, elsewhere within quantisation + 6 sigma.
    int valid = 0, outside_four_sigma = 0;
    for (int v = 0; v < stored.rows; ++v) {
      for (int u = 0; u < stored.cols; ++u) {
        const double z = exact.depth.at<float>(v, u);
        const bool measurable =
            z <= kMaxSensorDepth && exact.incidence_cosine.at<float>(v, u) >= kMinIncidenceCosine;
        const std::uint16_t units = stored.at<std::uint16_t>(v, u);
        ASSERT_EQ(units != 0, measurable) << "pixel " << u << "," << v;
        if (!measurable) continue;
        const double error = std::abs(units / camera.depth_scale - z);
        const double sigma = depthNoiseSigma(z, 1.0);
        ASSERT_LT(error, 6.0 * sigma + 0.5 / camera.depth_scale) << "pixel " << u << "," << v;
        if (error > 4.0 * sigma + 0.5 / camera.depth_scale) ++outside_four_sigma;
        ++valid;
      }
    }
    EXPECT_GT(valid, stored.rows * stored.cols * 9 / 10);
    EXPECT_LT(outside_four_sigma, valid / 1000);
  }
}

TEST_F(SyntheticSequenceWriter, NoiseLevelZeroStoresTheExactRendering) {
  const Trajectory trajectory = makeSyntheticTrajectory(TrajectoryKind::kShake, 2, 30.0);
  const RgbdCamera camera = syntheticRgbdCamera();
  writeRgbdSequence(directory_, scene(), trajectory, camera, SequenceOptions{0.0, 1, 0});
  const RenderedRgbd exact = renderRgbd(scene(), camera.camera, trajectory[1].T_world_camera);
  const cv::Mat colour = cv::imread((directory_ / "rgb" / "0.033333.png").string(), cv::IMREAD_UNCHANGED);
  const cv::Mat stored = cv::imread((directory_ / "depth" / "0.033333.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(colour.empty());
  ASSERT_FALSE(stored.empty());
  EXPECT_EQ(cv::norm(colour, exact.colour, cv::NORM_INF), 0.0);
  for (int v = 0; v < stored.rows; ++v) {
    for (int u = 0; u < stored.cols; ++u) {
      const std::uint16_t units = stored.at<std::uint16_t>(v, u);
      if (units == 0) continue;
      ASSERT_LE(std::abs(units / camera.depth_scale - exact.depth.at<float>(v, u)),
                0.5 / camera.depth_scale + 1e-7);
    }
  }
}

TEST_F(SyntheticSequenceWriter, WritesTheEuRoCStereoLayout) {
  const Trajectory trajectory = makeSyntheticTrajectory(TrajectoryKind::kLine, 5, 20.0);
  writeStereoSequence(directory_, scene(), trajectory, syntheticStereoCalibration(),
                      SequenceOptions{1.0, 1, 0});

  const fs::path mav0 = directory_ / "mav0";
  const std::vector<std::string> expected_names = {"0.png", "50000000.png", "100000000.png", "150000000.png",
                                                   "200000000.png"};
  for (const std::string camera : {"cam0", "cam1"}) {
    const auto index = lines(mav0 / camera / "data.csv");
    ASSERT_EQ(index.size(), 6u) << camera;
    EXPECT_EQ(index[0], "#timestamp [ns],filename");
    for (std::size_t i = 0; i < expected_names.size(); ++i) {
      const std::string ns = expected_names[i].substr(0, expected_names[i].size() - 4);
      EXPECT_EQ(index[i + 1], ns + "," + expected_names[i]);
      const cv::Mat image =
          cv::imread((mav0 / camera / "data" / expected_names[i]).string(), cv::IMREAD_UNCHANGED);
      ASSERT_EQ(image.type(), CV_8UC1) << camera << "/" << expected_names[i];
      EXPECT_EQ(image.size(), cv::Size(640, 480));
    }
    const std::string yaml = readAll(mav0 / camera / "sensor.yaml");
    for (const char* key :
         {"sensor_type: camera", "T_BS:", "cols: 4", "rows: 4", "rate_hz: 20.0", "resolution: [640, 480]",
          "camera_model: pinhole", "intrinsics: [525.0, 525.0, 319.5, 239.5]",
          "distortion_model: radial-tangential", "distortion_coefficients: [0.0, 0.0, 0.0, 0.0]"})
      EXPECT_NE(yaml.find(key), std::string::npos) << camera << " sensor.yaml lacks '" << key << "'";
  }
  EXPECT_NE(readAll(mav0 / "cam0" / "sensor.yaml").find("data: [1.0, 0.0, 0.0, 0.0,"), std::string::npos);
  EXPECT_NE(readAll(mav0 / "cam1" / "sensor.yaml").find("data: [1.0, 0.0, 0.0, 0.11,"), std::string::npos);

  const auto truth = lines(mav0 / "state_groundtruth_estimate0" / "data.csv");
  ASSERT_EQ(truth.size(), 6u);
  EXPECT_EQ(truth[0].rfind("#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x []", 0),
            0u);
  const auto row = fields(truth[2], ',');
  ASSERT_EQ(row.size(), 17u);
  EXPECT_EQ(row[0], "50000000");
  const SE3& pose = trajectory[1].T_world_camera;
  EXPECT_NEAR(std::stod(row[1]), pose.translation().x(), 1e-8);
  EXPECT_NEAR(std::abs(std::stod(row[4])), std::abs(pose.rotation().w()), 1e-8);
  EXPECT_EQ(row[16], "0");
  expectSameTrajectory(readTumTrajectory(directory_ / "groundtruth.txt"), trajectory);

  const CameraCalibration calibration = loadCalibration(directory_ / "calibration.yaml");
  ASSERT_TRUE(std::holds_alternative<StereoCalibration>(calibration));
  const auto& stereo = std::get<StereoCalibration>(calibration);
  EXPECT_TRUE(stereo.rectified);
  EXPECT_NEAR(rectifiedStereoCamera(stereo).baseline, 0.11, 1e-12);
}

TEST_F(SyntheticSequenceWriter, RecordsTheMoversGroundTruthCoverageAndMasks) {
  const Trajectory loop = makeSyntheticTrajectory(TrajectoryKind::kLoop, 600, 30.0);
  const WalkingMovers movers(scene(), loop, syntheticRgbdCamera().camera, {3, 1});
  // Three frames around the one where mover 0 is nearest the middle of the view, at a quarter of the
  // resolution (same field of view).
  std::size_t middle = 1;
  double best = 1e9;
  for (std::size_t i = 1; i + 1 < loop.size(); ++i) {
    const Eigen::Vector3d p = loop[i].T_world_camera.inverse() * movers.box(0, loop[i].stamp).centre;
    if (p.z() > 0.5 && std::abs(p.x() / p.z()) < best) best = std::abs(p.x() / p.z()), middle = i;
  }
  const Trajectory frames(loop.begin() + static_cast<long>(middle) - 1,
                          loop.begin() + static_cast<long>(middle) + 2);
  const RgbdCamera camera{PinholeCamera(160, 120, 525.0 / 4, 525.0 / 4, 79.5, 59.5), 5000.0, 0.08};
  const std::vector<double> coverage =
      writeRgbdSequence(directory_, scene(), frames, camera, SequenceOptions{1.0, 1, 2}, movers);
  ASSERT_EQ(coverage.size(), 3u);

  EXPECT_EQ(lines(directory_ / "movers.txt")[2], "# timestamp id tx ty tz qx qy qz qw length width height");
  const auto poses = dataLines(directory_ / "movers.txt");
  ASSERT_EQ(poses.size(), 9u);
  for (std::size_t row = 0; row < poses.size(); ++row) {
    const auto field = fields(poses[row]);
    ASSERT_EQ(field.size(), 12u) << poses[row];
    const std::size_t i = row / 3;
    const int k = static_cast<int>(row % 3);
    EXPECT_EQ(field[0], tumStampName(frames[i].stamp));
    EXPECT_EQ(field[1], std::to_string(k));
    const auto tum = movers.pose(k, frames[i].stamp).toTum();
    for (int j = 0; j < 7; ++j)
      EXPECT_NEAR(std::stod(field[2 + j]), tum[j], 1e-8) << poses[row];
    const Eigen::Vector3d size = 2.0 * movers.box(k, frames[i].stamp).half_size;
    for (int j = 0; j < 3; ++j)
      EXPECT_NEAR(std::stod(field[9 + j]), size[j], 1e-6) << poses[row];
  }

  const auto fractions = dataLines(directory_ / "mover_coverage.txt");
  ASSERT_EQ(fractions.size(), 3u);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const std::string stamp = tumStampName(frames[i].stamp);
    const auto field = fields(fractions[i]);
    ASSERT_EQ(field.size(), 2u);
    EXPECT_EQ(field[0], stamp);
    EXPECT_NEAR(std::stod(field[1]), coverage[i], 1e-6);
    const cv::Mat mask = cv::imread((directory_ / "mask" / (stamp + ".png")).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(mask.type(), CV_8UC1) << stamp;
    const RenderedRgbd exact =
        renderRgbd(scene(), camera.camera, frames[i].T_world_camera, movers.at(frames[i].stamp));
    EXPECT_EQ(cv::norm(mask, exact.mover, cv::NORM_INF), 0.0) << stamp;
    EXPECT_NEAR(coverage[i], static_cast<double>(cv::countNonZero(mask)) / mask.total(), 1e-12);
    EXPECT_GT(coverage[i], 0.2) << stamp;

    // The movers' depth goes through the same sensor model as the room's.
    const cv::Mat stored =
        cv::imread((directory_ / "depth" / (stamp + ".png")).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(stored.type(), CV_16UC1);
    int measured = 0;
    for (int v = 0; v < mask.rows; ++v) {
      for (int u = 0; u < mask.cols; ++u) {
        if (mask.at<uchar>(v, u) == 0) continue;
        const double z = exact.depth.at<float>(v, u);
        const std::uint16_t units = stored.at<std::uint16_t>(v, u);
        ASSERT_EQ(units != 0, exact.incidence_cosine.at<float>(v, u) >= kMinIncidenceCosine)
            << "pixel " << u << "," << v;
        if (units == 0) continue;
        ASSERT_LT(std::abs(units / camera.depth_scale - z),
                  6.0 * depthNoiseSigma(z, 1.0) + 0.5 / camera.depth_scale);
        ++measured;
      }
    }
    EXPECT_GT(measured, cv::countNonZero(mask) / 2);
  }
}

TEST_F(SyntheticSequenceWriter, WritesMoverFilesOnlyWithMovers) {
  const Trajectory loop = makeSyntheticTrajectory(TrajectoryKind::kLoop, 600, 30.0);
  const Trajectory frames(loop.begin(), loop.begin() + 2);
  const RgbdCamera camera{PinholeCamera(160, 120, 525.0 / 4, 525.0 / 4, 79.5, 59.5), 5000.0, 0.08};
  const std::vector<double> none = writeRgbdSequence(directory_, scene(), frames, camera, SequenceOptions{});
  EXPECT_EQ(none, std::vector<double>(2, 0.0));
  for (const char* name : {"mask", "movers.txt", "mover_coverage.txt"})
    EXPECT_FALSE(fs::exists(directory_ / name)) << name;

  const WalkingMovers movers(scene(), loop, syntheticRgbdCamera().camera, {1, 1});
  const fs::path stereo = directory_ / "stereo";
  writeStereoSequence(stereo, scene(), frames, syntheticStereoCalibration(), SequenceOptions{}, movers);
  for (const char* camera_name : {"cam0", "cam1"}) {
    for (const char* image : {"0.png", "33333333.png"}) {
      const cv::Mat mask =
          cv::imread((stereo / "mav0" / camera_name / "mask" / image).string(), cv::IMREAD_UNCHANGED);
      EXPECT_EQ(mask.type(), CV_8UC1) << camera_name << "/" << image;
      EXPECT_EQ(mask.size(), cv::Size(640, 480));
    }
  }
  EXPECT_EQ(dataLines(stereo / "movers.txt").size(), 2u);
  EXPECT_EQ(dataLines(stereo / "mover_coverage.txt").size(), 2u);
}

TEST_F(SyntheticSequenceWriter, RejectsUnusableInput) {
  EXPECT_THROW(writeRgbdSequence(directory_, scene(), {}, syntheticRgbdCamera(), {}), std::invalid_argument);
  StereoCalibration raw = syntheticStereoCalibration();
  raw.rectified = false;
  EXPECT_THROW(writeStereoSequence(directory_, scene(),
                                   makeSyntheticTrajectory(TrajectoryKind::kLine, 3, 30.0), raw, {}),
               std::invalid_argument);
}

}  // namespace
}  // namespace modslam::synthetic
