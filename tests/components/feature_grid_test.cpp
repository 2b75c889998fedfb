#include "components/features/feature_grid.hpp"

#include <algorithm>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

namespace modslam {
namespace {

constexpr int kWidth = 640;
constexpr int kHeight = 480;

// Random keypoints over the image, `outside` of them up to 30 px beyond its borders (clamped into the border
// cells by the grid), octaves 0..7.
FeatureSet randomFeatures(int count, int outside, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u_in(0.0f, kWidth - 1.0f), v_in(0.0f, kHeight - 1.0f);
  std::uniform_real_distribution<float> u_out(-30.0f, kWidth + 30.0f), v_out(-30.0f, kHeight + 30.0f);
  std::uniform_int_distribution<int> octave(0, 7);
  FeatureSet features;
  features.pyramid = ScalePyramid::make(8, 1.2f);
  for (int i = 0; i < count + outside; ++i) {
    Keypoint kp;
    if (i < count) {
      kp.undistorted = Eigen::Vector2f(u_in(rng), v_in(rng));
    } else {
      // Force the point outside the image on at least one axis.
      do {
        kp.undistorted = Eigen::Vector2f(u_out(rng), v_out(rng));
      } while (kp.undistorted.x() >= 0 && kp.undistorted.x() < kWidth && kp.undistorted.y() >= 0 &&
               kp.undistorted.y() < kHeight);
    }
    // The grid must use the undistorted coordinates, not the raw ones.
    kp.raw = kp.undistorted + Eigen::Vector2f(50.0f, -50.0f);
    kp.octave = octave(rng);
    features.keypoints.push_back(kp);
  }
  return features;
}

// The reference answer: every feature within `radius` with the octave in bounds, in index order.
std::vector<FeatureIndex> bruteForce(const FeatureSet& features, float u, float v, float radius,
                                     int min_octave, int max_octave) {
  std::vector<FeatureIndex> out;
  for (std::size_t i = 0; i < features.size(); ++i) {
    const Keypoint& kp = features.keypoints[i];
    if (min_octave >= 0 && kp.octave < min_octave) continue;
    if (max_octave >= 0 && kp.octave > max_octave) continue;
    const float du = kp.undistorted.x() - u, dv = kp.undistorted.y() - v;
    if (du * du + dv * dv <= radius * radius) out.push_back(static_cast<FeatureIndex>(i));
  }
  return out;
}

std::vector<FeatureIndex> sortedQuery(const FeatureGrid& grid, float u, float v, float radius, int min_octave,
                                      int max_octave) {
  std::vector<FeatureIndex> out;
  grid.query(u, v, radius, min_octave, max_octave, out);
  std::sort(out.begin(), out.end());
  return out;
}

const std::vector<float> kRadii = {0.5f, 3.0f, 7.0f, 12.5f, 25.0f, 60.0f};
const std::vector<std::pair<int, int>> kOctaveBounds = {{-1, -1}, {0, 0}, {2, 5}, {-1, 3}, {4, -1}, {7, 7}};

TEST(FeatureGrid, QueryMatchesBruteForceInsideTheImage) {
  const FeatureSet features = randomFeatures(1500, 0, 7);
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(0.0f, kWidth - 1.0f), v(0.0f, kHeight - 1.0f);
  for (const int cell_size : {10, 7, 32}) {
    const FeatureGrid grid(features, kWidth, kHeight, cell_size);
    std::size_t total_found = 0;
    for (int q = 0; q < 60; ++q) {
      const float qu = u(rng), qv = v(rng);
      for (const float radius : kRadii)
        for (const auto& [lo, hi] : kOctaveBounds) {
          const auto expected = bruteForce(features, qu, qv, radius, lo, hi);
          ASSERT_EQ(sortedQuery(grid, qu, qv, radius, lo, hi), expected)
              << "cell " << cell_size << " query (" << qu << ", " << qv << ") r " << radius << " octaves ["
              << lo << ", " << hi << "]";
          total_found += expected.size();
        }
    }
    EXPECT_GT(total_found, 1000u);  // the comparison is not between empty answers
  }
}

TEST(FeatureGrid, FindsAFeatureExactlyAtTheQueryAndOnTheRadius) {
  FeatureSet features;
  Keypoint kp;
  kp.raw = kp.undistorted = Eigen::Vector2f(100.0f, 200.0f);
  features.keypoints.push_back(kp);
  kp.raw = kp.undistorted = Eigen::Vector2f(105.0f, 200.0f);  // exactly 5 px away: inside a radius of 5
  features.keypoints.push_back(kp);
  kp.raw = kp.undistorted = Eigen::Vector2f(100.0f, 206.0f);  // 6 px away
  features.keypoints.push_back(kp);
  const FeatureGrid grid(features, kWidth, kHeight);
  EXPECT_EQ(sortedQuery(grid, 100.0f, 200.0f, 5.0f, -1, -1), (std::vector<FeatureIndex>{0, 1}));
  EXPECT_EQ(sortedQuery(grid, 100.0f, 200.0f, 6.0f, -1, -1), (std::vector<FeatureIndex>{0, 1, 2}));
  EXPECT_EQ(sortedQuery(grid, 100.0f, 200.0f, 4.9f, -1, -1), (std::vector<FeatureIndex>{0}));
}

TEST(FeatureGrid, FeaturesOutsideTheImageAreFoundFromQueriesNearTheBorder) {
  const FeatureSet features = randomFeatures(600, 400, 23);
  const FeatureGrid grid(features, kWidth, kHeight);
  std::mt19937 rng(29);
  std::uniform_real_distribution<float> along_u(0.0f, kWidth - 1.0f), along_v(0.0f, kHeight - 1.0f);
  std::uniform_real_distribution<float> depth(0.0f, 8.0f);
  std::size_t outside_found = 0;
  for (int q = 0; q < 200; ++q) {
    // Query centres inside the image, within 8 px of one of the four borders.
    float qu = along_u(rng), qv = along_v(rng);
    switch (q % 4) {
      case 0:
        qu = depth(rng);
        break;
      case 1:
        qu = kWidth - 1 - depth(rng);
        break;
      case 2:
        qv = depth(rng);
        break;
      default:
        qv = kHeight - 1 - depth(rng);
        break;
    }
    for (const float radius : {10.0f, 25.0f, 40.0f}) {
      const auto expected = bruteForce(features, qu, qv, radius, -1, -1);
      ASSERT_EQ(sortedQuery(grid, qu, qv, radius, -1, -1), expected)
          << "query (" << qu << ", " << qv << ") r " << radius;
      for (const FeatureIndex i : expected) {
        const auto& p = features.keypoints[i].undistorted;
        if (p.x() < 0 || p.x() >= kWidth || p.y() < 0 || p.y() >= kHeight) ++outside_found;
      }
    }
  }
  EXPECT_GT(outside_found, 100u);  // features beyond the border really were part of the answers
}

TEST(FeatureGrid, QueryCentredOutsideTheImageMatchesBruteForce) {
  // A query whose window lies wholly beyond a border must still scan the border cells, where the features
  // outside the image were clamped.
  const FeatureSet features = randomFeatures(600, 400, 31);
  const FeatureGrid grid(features, kWidth, kHeight);
  std::mt19937 rng(37);
  std::uniform_real_distribution<float> u(-30.0f, kWidth + 30.0f), v(-30.0f, kHeight + 30.0f);
  std::size_t total_found = 0;
  int outside_queries = 0;
  while (outside_queries < 200) {
    const float qu = u(rng), qv = v(rng);
    if (qu >= 0 && qu < kWidth && qv >= 0 && qv < kHeight) continue;
    ++outside_queries;
    for (const float radius : {3.0f, 7.0f, 15.0f}) {
      const auto expected = bruteForce(features, qu, qv, radius, -1, -1);
      EXPECT_EQ(sortedQuery(grid, qu, qv, radius, -1, -1), expected)
          << "query (" << qu << ", " << qv << ") r " << radius;
      total_found += expected.size();
    }
  }
  EXPECT_GT(total_found, 50u);
}

TEST(FeatureGrid, QueryAppendsToTheOutputWithoutDuplicates) {
  const FeatureSet features = randomFeatures(800, 100, 41);
  const FeatureGrid grid(features, kWidth, kHeight);
  std::vector<FeatureIndex> out = {123456};
  grid.query(320.0f, 240.0f, 80.0f, -1, -1, out);
  ASSERT_GE(out.size(), 2u);
  EXPECT_EQ(out.front(), 123456u);  // kept, not cleared
  std::vector<FeatureIndex> found(out.begin() + 1, out.end());
  std::sort(found.begin(), found.end());
  EXPECT_EQ(std::adjacent_find(found.begin(), found.end()), found.end());
  EXPECT_EQ(found, bruteForce(features, 320.0f, 240.0f, 80.0f, -1, -1));
}

TEST(FeatureGrid, SmallImagesAndOddSizesKeepEveryFeature) {
  // An image narrower than one cell, and one whose size is no multiple of the cell size.
  for (const auto& [width, height] : {std::pair{5, 5}, std::pair{97, 61}}) {
    std::mt19937 rng(static_cast<unsigned>(width));
    std::uniform_real_distribution<float> u(-10.0f, width + 10.0f), v(-10.0f, height + 10.0f);
    FeatureSet features;
    for (int i = 0; i < 300; ++i) {
      Keypoint kp;
      kp.raw = kp.undistorted = Eigen::Vector2f(u(rng), v(rng));
      features.keypoints.push_back(kp);
    }
    const FeatureGrid grid(features, width, height, 10);
    // A radius covering everything returns every feature.
    EXPECT_EQ(sortedQuery(grid, width / 2.0f, height / 2.0f, 500.0f, -1, -1).size(), features.size());
    for (int q = 0; q < 50; ++q) {
      const float qu = std::uniform_real_distribution<float>(0.0f, width - 1.0f)(rng);
      const float qv = std::uniform_real_distribution<float>(0.0f, height - 1.0f)(rng);
      ASSERT_EQ(sortedQuery(grid, qu, qv, 6.0f, -1, -1), bruteForce(features, qu, qv, 6.0f, -1, -1))
          << width << "x" << height << " query (" << qu << ", " << qv << ")";
    }
  }
}

TEST(FeatureGrid, EmptySetsAndDefaultGridsReturnNothing) {
  const FeatureSet empty;
  const FeatureGrid grid(empty, kWidth, kHeight);
  std::vector<FeatureIndex> out;
  grid.query(320.0f, 240.0f, 1000.0f, -1, -1, out);
  EXPECT_TRUE(out.empty());

  const FeatureGrid unset;
  unset.query(320.0f, 240.0f, 1000.0f, -1, -1, out);
  EXPECT_TRUE(out.empty());

  // Octave bounds that exclude every feature.
  const FeatureSet features = randomFeatures(200, 0, 43);
  const FeatureGrid full(features, kWidth, kHeight);
  full.query(320.0f, 240.0f, 1000.0f, 8, -1, out);
  EXPECT_TRUE(out.empty());
  full.query(320.0f, 240.0f, 1000.0f, 5, 4, out);
  EXPECT_TRUE(out.empty());
  full.query(320.0f, 240.0f, 1000.0f, -1, -1, out);
  EXPECT_EQ(out.size(), features.size());
}

}  // namespace
}  // namespace modslam
