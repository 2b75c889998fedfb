#include "services/synthetic/synthetic_sensor.hpp"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

namespace modslam::synthetic {
namespace {

TEST(SyntheticSensor, CamerasHaveTheStatedCalibration) {
  const RgbdCamera rgbd = syntheticRgbdCamera();
  EXPECT_EQ(rgbd.camera.width(), 640);
  EXPECT_EQ(rgbd.camera.height(), 480);
  EXPECT_EQ(rgbd.camera.fx(), 525.0);
  EXPECT_EQ(rgbd.camera.fy(), 525.0);
  EXPECT_EQ(rgbd.camera.cx(), 319.5);
  EXPECT_EQ(rgbd.camera.cy(), 239.5);
  EXPECT_TRUE(rgbd.camera.distortion().isZero());
  EXPECT_EQ(rgbd.depth_scale, 5000.0);
  EXPECT_EQ(rgbd.baseline, 0.08);

  const StereoCalibration stereo = syntheticStereoCalibration();
  EXPECT_TRUE(stereo.rectified);
  EXPECT_EQ(stereo.rig.right.fx(), 525.0);
  EXPECT_TRUE(stereo.rig.T_left_right.translation().isApprox(Eigen::Vector3d(0.11, 0, 0)));
  EXPECT_NEAR(stereo.rig.T_left_right.rotationAngle(), 0.0, 1e-12);
}

TEST(SyntheticSensor, DepthNoiseHasTheKinectAxialSpread) {
  const cv::Mat depth(300, 300, CV_32FC1, cv::Scalar(2.0f));
  const cv::Mat cosine(depth.size(), CV_32FC1, cv::Scalar(1.0f));
  cv::RNG rng(5);
  cv::Mat metres;
  recordDepth(depth, cosine, 5000.0, 1.0, rng).convertTo(metres, CV_64F, 1.0 / 5000.0);
  cv::Scalar mean, stddev;
  cv::meanStdDev(metres, mean, stddev);
  const double sigma = 0.0012 + 0.0019 * 1.6 * 1.6;
  EXPECT_NEAR(depthNoiseSigma(2.0, 1.0), sigma, 1e-12);
  EXPECT_NEAR(mean[0], 2.0, 0.0002);
  EXPECT_NEAR(stddev[0], sigma, 0.03 * sigma);

  cv::RNG half_rng(5);
  recordDepth(depth, cosine, 5000.0, 0.5, half_rng).convertTo(metres, CV_64F, 1.0 / 5000.0);
  cv::meanStdDev(metres, mean, stddev);
  EXPECT_NEAR(stddev[0], 0.5 * sigma, 0.03 * sigma);
}

TEST(SyntheticSensor, NoiseLevelZeroOnlyQuantises) {
  cv::Mat depth(20, 30, CV_32FC1);
  cv::randu(depth, 0.5, 7.5);
  const cv::Mat cosine(depth.size(), CV_32FC1, cv::Scalar(0.8f));
  cv::RNG rng(1);
  const cv::Mat recorded = recordDepth(depth, cosine, 5000.0, 0.0, rng);
  ASSERT_EQ(recorded.type(), CV_16UC1);
  for (int v = 0; v < depth.rows; ++v)
    for (int u = 0; u < depth.cols; ++u)
      ASSERT_EQ(recorded.at<std::uint16_t>(v, u), std::lround(depth.at<float>(v, u) * 5000.0));
}

TEST(SyntheticSensor, NoDepthBeyondRangeOrAtGrazingIncidence) {
  cv::Mat depth(1, 4, CV_32FC1), cosine(1, 4, CV_32FC1);
  depth.at<float>(0) = 8.5f, cosine.at<float>(0) = 1.0f;  // too far
  depth.at<float>(1) = 3.0f, cosine.at<float>(1) = 0.1f;  // grazing
  depth.at<float>(2) = 3.0f, cosine.at<float>(2) = 0.5f;  // fine
  depth.at<float>(3) = 7.9f, cosine.at<float>(3) = 0.9f;  // fine, near the range limit
  cv::RNG rng(2);
  const cv::Mat recorded = recordDepth(depth, cosine, 5000.0, 1.0, rng);
  EXPECT_EQ(recorded.at<std::uint16_t>(0), 0);
  EXPECT_EQ(recorded.at<std::uint16_t>(1), 0);
  EXPECT_NEAR(recorded.at<std::uint16_t>(2), 15000, 5000 * 5 * depthNoiseSigma(3.0, 1.0));
  EXPECT_NEAR(recorded.at<std::uint16_t>(3), 39500, 5000 * 5 * depthNoiseSigma(7.9, 1.0));
}

TEST(SyntheticSensor, PixelNoiseIsTwoGreyLevelsPerUnitLevel) {
  const cv::Mat clean(200, 200, CV_8UC3, cv::Scalar(100, 120, 140));
  cv::Mat noisy = clean.clone();
  cv::RNG rng(9);
  addPixelNoise(noisy, 1.5, rng);
  cv::Mat difference;
  cv::subtract(noisy, clean, difference, cv::noArray(), CV_32F);
  cv::Scalar mean, stddev;
  cv::meanStdDev(difference.reshape(1), mean, stddev);
  EXPECT_NEAR(mean[0], 0.0, 0.05);
  // Rounding to integers adds 1/12 grey level^2 of variance.
  EXPECT_NEAR(stddev[0], std::sqrt(3.0 * 3.0 + 1.0 / 12.0), 0.1);

  cv::Mat untouched = clean.clone();
  addPixelNoise(untouched, 0.0, rng);
  EXPECT_EQ(cv::norm(untouched, clean, cv::NORM_INF), 0.0);
}

TEST(SyntheticSensor, NoiseIsReproducibleFromTheSeed) {
  const cv::Mat depth(50, 50, CV_32FC1, cv::Scalar(3.0f));
  const cv::Mat cosine(depth.size(), CV_32FC1, cv::Scalar(1.0f));
  cv::RNG a(77), b(77), c(78);
  const cv::Mat first = recordDepth(depth, cosine, 5000.0, 1.0, a);
  EXPECT_EQ(cv::norm(first, recordDepth(depth, cosine, 5000.0, 1.0, b), cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(first, recordDepth(depth, cosine, 5000.0, 1.0, c), cv::NORM_INF), 0.0);
}

}  // namespace
}  // namespace modslam::synthetic
