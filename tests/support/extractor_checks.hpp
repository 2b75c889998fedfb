// Checks every binary keypoint extractor (an FComponent<ImageFeatureInput>) must pass, shared by the tests
// of each extractor so that a new one is tested by naming it: descriptor kind and matrix shape, keypoints in
// the image and undistorted with the camera, the features cap and spread, determinism, and a scale pyramid
// whose levels follow the image scale.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "components/features/extractor_support.hpp"
#include "components/features/feature_inputs.hpp"
#include "core/camera/pinhole_camera.hpp"
#include "core/entities/descriptor.hpp"
#include "core/entities/feature.hpp"
#include "core/roles/roles.hpp"

namespace modslam::testing {

using Extractor = FComponent<ImageFeatureInput>;

// Kind, descriptor matrix and keypoints of one extraction of `image` without a camera.
inline void expectWellFormedFeatures(Extractor& extractor, const cv::Mat& image, const DescriptorKind& kind,
                                     std::size_t max_features) {
  ASSERT_EQ(extractor.producedDescriptors(), kind);
  const FeatureSet f = extractor.extract(ImageFeatureInput{image, nullptr});
  EXPECT_EQ(f.descriptor_kind, kind);
  EXPECT_LE(f.size(), max_features);
  ASSERT_EQ(f.descriptors.rows, static_cast<int>(f.size()));
  EXPECT_EQ(f.descriptors.cols, kind.bytes());
  EXPECT_EQ(f.descriptors.type(), CV_8UC1);
  EXPECT_TRUE(f.depth.empty() && f.right_u.empty() && f.words.empty());
  ASSERT_EQ(static_cast<int>(f.pyramid.scale.size()), f.pyramid.levels);
  for (const Keypoint& kp : f.keypoints) {
    ASSERT_TRUE(kp.raw.x() >= 0 && kp.raw.x() < image.cols && kp.raw.y() >= 0 && kp.raw.y() < image.rows)
        << kp.raw.transpose();
    EXPECT_EQ(kp.raw, kp.undistorted);  // no camera: nothing to undistort
    ASSERT_GE(kp.octave, 0);
    ASSERT_LT(kp.octave, f.pyramid.levels);
    EXPECT_GE(kp.angle_deg, 0.0f);
    EXPECT_LT(kp.angle_deg, 360.0f);
    EXPECT_GT(kp.response, 0.0f);
  }
  // Bits past kind.bits are zero, so Hamming distances count real bits only.
  const int padding = 8 * kind.bytes() - kind.bits;
  if (padding > 0) {
    for (int i = 0; i < f.descriptors.rows; ++i)
      ASSERT_EQ(f.descriptors.at<std::uint8_t>(i, kind.bytes() - 1) >> (8 - padding), 0) << "row " << i;
  }

  const FeatureSet none = extractor.extract(ImageFeatureInput{cv::Mat(), nullptr});
  EXPECT_EQ(none.size(), 0u);
  EXPECT_EQ(none.descriptor_kind, kind);
  EXPECT_EQ(none.descriptors.cols, kind.bytes());
  EXPECT_THROW(extractor.extract(ImageFeatureInput{cv::Mat(48, 64, CV_8UC3, cv::Scalar::all(0)), nullptr}),
               std::invalid_argument);
}

// With a distorted camera every undistorted pixel is the camera's undistortion of the raw one.
inline void expectUndistortedWithTheCamera(Extractor& extractor, const cv::Mat& image) {
  const PinholeCamera distorted(image.cols, image.rows, 458.654, 457.296, 367.215, 248.375,
                                RadTanDistortion{-0.2834, 0.0740, 0.00019, 1.76e-05, 0});
  const FeatureSet f = extractor.extract(ImageFeatureInput{image, &distorted});
  ASSERT_GT(f.size(), 100u);
  float largest_shift = 0;
  for (const Keypoint& kp : f.keypoints) {
    const Eigen::Vector2d expected = distorted.undistort(kp.raw.cast<double>());
    EXPECT_NEAR(kp.undistorted.x(), expected.x(), 1e-3);
    EXPECT_NEAR(kp.undistorted.y(), expected.y(), 1e-3);
    largest_shift = std::max(largest_shift, (kp.undistorted - kp.raw).norm());
  }
  EXPECT_GT(largest_shift, 5.0f) << "the distortion should move the corner features noticeably";
}

// Features per cell of a `columns` x `rows` grid over the image (cells as bucketGrid's).
inline std::vector<int> featuresPerCell(const FeatureSet& f, cv::Size image, int columns, int rows) {
  std::vector<int> cells(static_cast<std::size_t>(columns * rows), 0);
  for (const Keypoint& kp : f.keypoints) {
    const int c = std::min(columns - 1, static_cast<int>(kp.raw.x() * columns / image.width));
    const int r = std::min(rows - 1, static_cast<int>(kp.raw.y() * rows / image.height));
    ++cells[static_cast<std::size_t>(r * columns + c)];
  }
  return cells;
}

// On a uniformly textured `image` the extractor with a cap of `cap` features, bucketed over cells of
// `cell_size` pixels, returns nearly `cap` features, has some in every cell, and no cell holds more than its
// share ceil(cap / cells).
inline void expectCappedAndSpread(Extractor& extractor, const cv::Mat& image, int cap, int cell_size) {
  const FeatureSet f = extractor.extract(ImageFeatureInput{image, nullptr});
  EXPECT_LE(f.size(), static_cast<std::size_t>(cap));
  EXPECT_GE(f.size(), static_cast<std::size_t>(0.95 * cap));
  const cv::Size grid = bucketGrid(image.size(), cell_size);
  const std::vector<int> cells = featuresPerCell(f, image.size(), grid.width, grid.height);
  const int share = (cap + grid.area() - 1) / grid.area();
  const int densest = *std::max_element(cells.begin(), cells.end());
  std::printf("%zu features in %d x %d cells: densest %d, share %d\n", f.size(), grid.width, grid.height,
              densest, share);
  EXPECT_LE(densest, share);
  EXPECT_EQ(std::count(cells.begin(), cells.end(), 0), 0) << "a cell has no feature";
}

// Two extractions of one image are identical.
inline void expectDeterministic(Extractor& first, Extractor& second, const cv::Mat& image) {
  const FeatureSet a = first.extract(ImageFeatureInput{image, nullptr});
  const FeatureSet b = first.extract(ImageFeatureInput{image, nullptr});
  const FeatureSet c = second.extract(ImageFeatureInput{image, nullptr});
  ASSERT_GT(a.size(), 0u);
  for (const FeatureSet* other : {&b, &c}) {
    ASSERT_EQ(a.size(), other->size());
    EXPECT_EQ(cv::norm(a.descriptors, other->descriptors, cv::NORM_HAMMING), 0.0);
    for (std::size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a.keypoints[i].raw, other->keypoints[i].raw);
      EXPECT_EQ(a.keypoints[i].angle_deg, other->keypoints[i].angle_deg);
      EXPECT_EQ(a.keypoints[i].response, other->keypoints[i].response);
      EXPECT_EQ(a.keypoints[i].octave, other->keypoints[i].octave);
    }
  }
}

// What the same texture at half the resolution gives: features matched between the full image and the
// image downscaled by 2 (nearest in Hamming distance with a ratio test, and at the same place), and the
// median of pyramid.scale[octave] of the full image's feature over that of the half image's.
struct HalfScaleMatches {
  std::size_t matches = 0;
  double median_scale_ratio = 0;
  double median_level_difference = 0;
};

inline HalfScaleMatches matchAgainstHalfScale(Extractor& extractor, const cv::Mat& image) {
  cv::Mat half;
  cv::resize(image, half, cv::Size(image.cols / 2, image.rows / 2), 0, 0, cv::INTER_AREA);
  const FeatureSet full = extractor.extract(ImageFeatureInput{image, nullptr});
  const FeatureSet small = extractor.extract(ImageFeatureInput{half, nullptr});
  const int bytes = full.descriptor_kind.bytes();
  std::vector<double> ratios, differences;
  for (std::size_t i = 0; i < small.size(); ++i) {
    int best = 1 << 20, second = 1 << 20;
    std::size_t best_j = 0;
    for (std::size_t j = 0; j < full.size(); ++j) {
      const int d = hammingDistance(small.descriptors.ptr<std::uint8_t>(static_cast<int>(i)),
                                    full.descriptors.ptr<std::uint8_t>(static_cast<int>(j)), bytes);
      if (d < best) {
        second = best;
        best = d;
        best_j = j;
      } else if (d < second) {
        second = d;
      }
    }
    if (best >= 0.8 * second) continue;
    // A half-image pixel centre (x, y) is at (2x + 0.5, 2y + 0.5) in the full image.
    const Keypoint& s = small.keypoints[i];
    const Keypoint& l = full.keypoints[best_j];
    if ((l.raw - (2.0f * s.raw + Eigen::Vector2f(0.5f, 0.5f))).norm() > 4.0f) continue;
    ratios.push_back(full.pyramid.scale[static_cast<std::size_t>(l.octave)] /
                     small.pyramid.scale[static_cast<std::size_t>(s.octave)]);
    differences.push_back(l.octave - s.octave);
  }
  HalfScaleMatches result;
  result.matches = ratios.size();
  if (ratios.empty()) return result;
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  result.median_scale_ratio = median(ratios);
  result.median_level_difference = median(differences);
  std::printf("%zu matches with the half-scale image: median scale ratio %.3f, level difference %.1f\n",
              result.matches, result.median_scale_ratio, result.median_level_difference);
  return result;
}

}  // namespace modslam::testing
