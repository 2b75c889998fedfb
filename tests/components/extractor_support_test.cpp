#include "components/features/extractor_support.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

namespace modslam {
namespace {

std::vector<cv::KeyPoint> uniformKeypoints(int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> x(0.0f, 640.0f), y(0.0f, 480.0f), response(1.0f, 100.0f);
  std::vector<cv::KeyPoint> keypoints;
  for (int i = 0; i < count; ++i)
    keypoints.emplace_back(cv::Point2f(x(rng), y(rng)), 7.0f, -1.0f, response(rng));
  return keypoints;
}

TEST(ExtractorSupport, DistributeEvenlyHonoursTheBudgetAndSpreadsOverTheRegion) {
  const std::vector<cv::KeyPoint> keypoints = uniformKeypoints(5000, 1);
  const std::vector<int> selected = distributeEvenly(keypoints, cv::Rect(0, 0, 640, 480), 1000);
  ASSERT_EQ(selected.size(), 1000u);
  EXPECT_TRUE(std::is_sorted(selected.begin(), selected.end()));
  EXPECT_EQ(std::adjacent_find(selected.begin(), selected.end()), selected.end()) << "an index twice";
  // 16 x 16 cells of 40 x 30 pixels, the quadtree's nodes at depth 4: each is split at most once more, so
  // it holds one to four features. The strongest 1000 regardless of place would put up to about ten in a
  // cell and leave others empty.
  std::vector<int> cells(256, 0);
  for (int i : selected) {
    const cv::Point2f& p = keypoints[static_cast<std::size_t>(i)].pt;
    ++cells[static_cast<std::size_t>(static_cast<int>(p.y / 30) * 16 + static_cast<int>(p.x / 40))];
  }
  for (int n : cells) {
    EXPECT_GE(n, 1);
    EXPECT_LE(n, 4);
  }
}

TEST(ExtractorSupport, DistributeEvenlyKeepsTheStrongestOfCoincidentKeypoints) {
  std::vector<cv::KeyPoint> keypoints = {{cv::Point2f(10.5f, 20.5f), 7.0f, -1.0f, 5.0f},
                                         {cv::Point2f(10.5f, 20.5f), 14.0f, -1.0f, 9.0f},
                                         {cv::Point2f(10.5f, 20.5f), 28.0f, -1.0f, 9.0f},
                                         {cv::Point2f(300.0f, 200.0f), 7.0f, -1.0f, 1.0f}};
  // Two nodes wanted: the coincident three share one, which keeps the first of the two strongest.
  EXPECT_EQ(distributeEvenly(keypoints, cv::Rect(0, 0, 640, 480), 2), (std::vector<int>{1, 3}));
  EXPECT_EQ(distributeEvenly(keypoints, cv::Rect(0, 0, 640, 480), 1), (std::vector<int>{1}));
  EXPECT_TRUE(distributeEvenly(keypoints, cv::Rect(0, 0, 640, 480), 0).empty());
  EXPECT_TRUE(distributeEvenly({}, cv::Rect(0, 0, 640, 480), 10).empty());
}

TEST(ExtractorSupport, BucketByResponseTakesEachCellsStrongestRankByRank) {
  const std::vector<cv::KeyPoint> keypoints = uniformKeypoints(5000, 2);
  const cv::Size image(640, 480);
  ASSERT_EQ(bucketGrid(image, 80), cv::Size(8, 6));
  const std::vector<int> selected = bucketByResponse(keypoints, image, 1000, 80);
  ASSERT_EQ(selected.size(), 1000u);
  EXPECT_TRUE(std::is_sorted(selected.begin(), selected.end()));
  std::vector<std::vector<int>> in_cell(48), chosen_in_cell(48);
  auto cellOf = [&](int i) {
    const cv::Point2f& p = keypoints[static_cast<std::size_t>(i)].pt;
    return static_cast<std::size_t>(static_cast<int>(p.y / 80) * 8 + static_cast<int>(p.x / 80));
  };
  for (int i = 0; i < static_cast<int>(keypoints.size()); ++i)
    in_cell[cellOf(i)].push_back(i);
  for (int i : selected)
    chosen_in_cell[cellOf(i)].push_back(i);
  auto response = [&](int i) { return keypoints[static_cast<std::size_t>(i)].response; };
  for (std::size_t c = 0; c < 48; ++c) {
    // 1000 over 48 cells of about 100 candidates: 20 or 21 each (ceil(1000 / 48) = 21) ...
    EXPECT_GE(chosen_in_cell[c].size(), 20u) << "cell " << c;
    EXPECT_LE(chosen_in_cell[c].size(), 21u) << "cell " << c;
    // ... and those the cell's strongest.
    float weakest_chosen = 1e9f, strongest_left = 0;
    for (int i : in_cell[c]) {
      if (std::binary_search(selected.begin(), selected.end(), i))
        weakest_chosen = std::min(weakest_chosen, response(i));
      else
        strongest_left = std::max(strongest_left, response(i));
    }
    EXPECT_GT(weakest_chosen, strongest_left) << "cell " << c;
  }
}

TEST(ExtractorSupport, BucketByResponseGivesWhatABareCellLeavesToTheOthers) {
  // Two cells of a 2 x 1 grid: the left one has 3 keypoints, the right one 20.
  std::vector<cv::KeyPoint> keypoints;
  for (int i = 0; i < 3; ++i)
    keypoints.emplace_back(cv::Point2f(10.0f + i, 10.0f), 7.0f, -1.0f, 100.0f - i);
  for (int i = 0; i < 20; ++i)
    keypoints.emplace_back(cv::Point2f(110.0f + i, 10.0f), 7.0f, -1.0f, 1.0f + i);
  const std::vector<int> selected = bucketByResponse(keypoints, cv::Size(200, 100), 10, 100);
  ASSERT_EQ(selected.size(), 10u);
  // All three on the left, the seven strongest on the right (indices 16..22).
  EXPECT_EQ(selected, (std::vector<int>{0, 1, 2, 16, 17, 18, 19, 20, 21, 22}));
  EXPECT_EQ(bucketByResponse(keypoints, cv::Size(200, 100), 100, 100).size(), keypoints.size());
  EXPECT_TRUE(bucketByResponse(keypoints, cv::Size(200, 100), 0, 100).empty());
  EXPECT_TRUE(bucketByResponse({}, cv::Size(200, 100), 10, 100).empty());
}

TEST(ExtractorSupport, PyramidLevelOfSizeRoundsInLogScaleAndClamps) {
  const ScalePyramid pyramid = ScalePyramid::make(6, std::sqrt(2.0f));
  EXPECT_EQ(pyramidLevelOfSize(12.0f, 12.0f, pyramid), 0);
  EXPECT_EQ(pyramidLevelOfSize(24.0f, 12.0f, pyramid), 2);
  EXPECT_EQ(pyramidLevelOfSize(24.0f * 1.15f, 12.0f, pyramid), 2);  // below 2.5 levels
  EXPECT_EQ(pyramidLevelOfSize(24.0f * 1.25f, 12.0f, pyramid), 3);  // above
  EXPECT_EQ(pyramidLevelOfSize(9.0f, 12.0f, pyramid), 0);           // finer than the finest: clamped
  EXPECT_EQ(pyramidLevelOfSize(0.0f, 12.0f, pyramid), 0);
  EXPECT_EQ(pyramidLevelOfSize(1000.0f, 12.0f, pyramid), 5);  // coarser than the coarsest: clamped
}

TEST(ExtractorSupport, UndistortsWithTheCameraOnlyWhenItIsDistorted) {
  const PinholeCamera distorted(640, 480, 458.654, 457.296, 367.215, 248.375,
                                RadTanDistortion{-0.2834, 0.0740, 0.00019, 1.76e-05, 0});
  const PinholeCamera ideal(640, 480, 458.654, 457.296, 367.215, 248.375);
  std::vector<Keypoint> keypoints(2);
  keypoints[0].raw = {5.25f, 7.5f};
  keypoints[1].raw = {600.0f, 400.0f};
  for (const PinholeCamera* camera : {static_cast<const PinholeCamera*>(nullptr), &ideal}) {
    undistortKeypoints(keypoints, camera);
    for (const Keypoint& kp : keypoints)
      EXPECT_EQ(kp.undistorted, kp.raw);
  }
  undistortKeypoints(keypoints, &distorted);
  for (const Keypoint& kp : keypoints) {
    const Eigen::Vector2f expected = distorted.undistort(kp.raw.cast<double>()).cast<float>();
    EXPECT_EQ(kp.undistorted, expected);
    EXPECT_GT((kp.undistorted - kp.raw).norm(), 5.0f);
  }
}

TEST(ExtractorSupport, FeatureSetFromDetectionsCopiesRowsAndClearsPaddingBits) {
  const DescriptorKind kind{"test486", 486, DescriptorMetric::kHamming};
  const ScalePyramid pyramid = ScalePyramid::make(4, 1.5f);
  const std::vector<cv::KeyPoint> keypoints = {{cv::Point2f(1.5f, 2.5f), 7.0f, 360.0f, 3.0f},
                                               {cv::Point2f(100.0f, 50.0f), 7.0f, 45.0f, 4.0f},
                                               {cv::Point2f(200.0f, 70.0f), 7.0f, -1.0f, 5.0f}};
  cv::Mat descriptors(3, kind.bytes(), CV_8UC1, cv::Scalar(0xFF));
  descriptors.row(1).setTo(0x5A);

  const FeatureSet f = featureSetFromDetections(kind, pyramid, keypoints, {0, 3, 1}, descriptors, nullptr);
  EXPECT_EQ(f.descriptor_kind, kind);
  EXPECT_EQ(f.pyramid.levels, 4);
  ASSERT_EQ(f.size(), 3u);
  ASSERT_EQ(f.descriptors.rows, 3);
  ASSERT_EQ(f.descriptors.cols, 61);
  EXPECT_EQ(f.descriptors.type(), CV_8UC1);
  EXPECT_NE(f.descriptors.data, descriptors.data) << "the rows are copied, not shared";
  // 486 bits = 60 bytes + 6 bits: the top two bits of byte 60 are padding.
  EXPECT_EQ(f.descriptors.at<std::uint8_t>(0, 60), 0x3F);
  EXPECT_EQ(f.descriptors.at<std::uint8_t>(1, 60), 0x1A);
  EXPECT_EQ(f.descriptors.at<std::uint8_t>(0, 59), 0xFF);
  EXPECT_EQ(cv::norm(f.descriptors.row(0), f.descriptors.row(1), cv::NORM_HAMMING),
            hammingDistance(f.descriptors.ptr<std::uint8_t>(0), f.descriptors.ptr<std::uint8_t>(1), 61));

  EXPECT_EQ(f.keypoints[0].raw, Eigen::Vector2f(1.5f, 2.5f));
  EXPECT_EQ(f.keypoints[0].undistorted, f.keypoints[0].raw);
  EXPECT_EQ(f.keypoints[0].angle_deg, 0.0f) << "360 degrees is 0";
  EXPECT_EQ(f.keypoints[1].angle_deg, 45.0f);
  EXPECT_EQ(f.keypoints[2].angle_deg, -1.0f);
  EXPECT_EQ(f.keypoints[1].octave, 3);
  EXPECT_EQ(f.keypoints[2].response, 5.0f);
  EXPECT_TRUE(f.depth.empty() && f.right_u.empty() && f.words.empty());

  EXPECT_THROW(featureSetFromDetections(kind, pyramid, keypoints, {0, 4, 1}, descriptors, nullptr),
               std::invalid_argument);
  EXPECT_THROW(featureSetFromDetections(kind, pyramid, keypoints, {0, 1}, descriptors, nullptr),
               std::invalid_argument);
  EXPECT_THROW(
      featureSetFromDetections(kind, pyramid, keypoints, {0, 1, 2}, descriptors.colRange(0, 60), nullptr),
      std::invalid_argument);

  const FeatureSet none = featureSetFromDetections(kind, pyramid, {}, {}, cv::Mat(), nullptr);
  EXPECT_EQ(none.size(), 0u);
  EXPECT_EQ(none.descriptors.cols, 61);
}

TEST(ExtractorSupport, RequireGreyImageRefusesColourNamingTheComponent) {
  EXPECT_NO_THROW(requireGreyImage(cv::Mat(), "x"));
  EXPECT_NO_THROW(requireGreyImage(cv::Mat(4, 4, CV_8UC1), "x"));
  try {
    requireGreyImage(cv::Mat(4, 4, CV_8UC3), "brisk_extractor");
    FAIL() << "a colour image was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("brisk_extractor"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace modslam
