#include "components/features/orb_extractor.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <iostream>
#include <numeric>

#include <gtest/gtest.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "components/features/orb_descriptor.hpp"
#include "core/composition/component_registry.hpp"
#include "core/composition/parameters.hpp"
#include "tests/support/extractor_checks.hpp"
#include "tests/support/textured_image.hpp"

namespace modslam {
namespace {

using testing::texturedImage;

FeatureSet extractFrom(OrbExtractor& extractor, const cv::Mat& grey, const PinholeCamera* camera = nullptr) {
  return extractor.extract(ImageFeatureInput{grey, camera});
}

struct Match {
  int a, b;
};

// Brute-force nearest neighbour in Hamming distance with Lowe's ratio test.
std::vector<Match> matchRatio(const FeatureSet& a, const FeatureSet& b, double ratio = 0.8) {
  std::vector<Match> matches;
  for (int i = 0; i < static_cast<int>(a.size()); ++i) {
    int best = 257, second = 257, best_j = -1;
    for (int j = 0; j < static_cast<int>(b.size()); ++j) {
      const int d = hammingDistance(a.descriptors.ptr<std::uint8_t>(i), b.descriptors.ptr<std::uint8_t>(j),
                                    kOrbDescriptorBytes);
      if (d < best) {
        second = best;
        best = d;
        best_j = j;
      } else if (d < second) {
        second = d;
      }
    }
    if (best_j >= 0 && best < ratio * second) matches.push_back({i, best_j});
  }
  return matches;
}

double wrapDegrees(double a) {
  a = std::fmod(a, 360.0);
  if (a > 180) a -= 360;
  if (a <= -180) a += 360;
  return a;
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

TEST(OrbExtractor, MeetsRequestedCountAndSpreadsFeaturesOverTheImage) {
  OrbExtractor extractor(OrbExtractorOptions{});
  const cv::Mat image = texturedImage({640, 480}, 1);
  const FeatureSet f = extractFrom(extractor, image);

  EXPECT_GE(f.size(), 900u);
  EXPECT_LE(f.size(), 1000u);
  EXPECT_EQ(f.descriptor_kind, kOrbDescriptorKind);
  EXPECT_EQ(extractor.producedDescriptors(), kOrbDescriptorKind);  // what the start-up contract checks
  EXPECT_EQ(f.pyramid.levels, 8);
  EXPECT_FLOAT_EQ(f.pyramid.scale_factor, 1.2f);
  ASSERT_EQ(f.descriptors.rows, static_cast<int>(f.size()));
  EXPECT_EQ(f.descriptors.cols, 32);
  EXPECT_EQ(f.descriptors.type(), CV_8UC1);
  EXPECT_TRUE(f.depth.empty() && f.right_u.empty() && f.words.empty());

  std::vector<int> per_octave(8, 0);
  std::vector<int> cells(8 * 6, 0);
  for (const Keypoint& kp : f.keypoints) {
    ASSERT_GE(kp.octave, 0);
    ASSERT_LT(kp.octave, 8);
    ++per_octave[static_cast<std::size_t>(kp.octave)];
    EXPECT_GE(kp.angle_deg, 0.0f);
    EXPECT_LT(kp.angle_deg, 360.0f);
    EXPECT_GT(kp.response, 0.0f);
    ASSERT_TRUE(kp.raw.x() >= 0 && kp.raw.x() < 640 && kp.raw.y() >= 0 && kp.raw.y() < 480);
    EXPECT_EQ(kp.raw, kp.undistorted);  // no camera: nothing to undistort
    ++cells[static_cast<std::size_t>(static_cast<int>(kp.raw.y()) / 80 * 8 +
                                     static_cast<int>(kp.raw.x()) / 80)];
  }
  const auto covered = std::count_if(cells.begin(), cells.end(), [](int n) { return n > 0; });
  EXPECT_GE(covered, 41) << "fewer than 85% of the 8x6 cells have a feature";
  // Every level contributes, finer levels more (their share is proportional to their area).
  for (int o = 0; o < 8; ++o)
    EXPECT_GT(per_octave[static_cast<std::size_t>(o)], 0) << "octave " << o;
  EXPECT_GT(per_octave[0], per_octave[4]);
  // No cluster: the densest cell holds a small fraction of all features.
  EXPECT_LT(*std::max_element(cells.begin(), cells.end()), static_cast<int>(f.size()) / 10);
}

// The checks every binary extractor's tests run (tests/support/extractor_checks.hpp), on ORB.
TEST(OrbExtractor, PassesTheChecksOfEveryExtractor) {
  OrbExtractor extractor(OrbExtractorOptions{}), another(OrbExtractorOptions{});
  const cv::Mat image = texturedImage({640, 480}, 1);
  testing::expectWellFormedFeatures(extractor, image, kOrbDescriptorKind, 1000);
  testing::expectUndistortedWithTheCamera(extractor, texturedImage({640, 480}, 11));
  testing::expectDeterministic(extractor, another, image);
  // ORB's levels are 1.2 apart: the same texture at half the resolution is log(2) / log(1.2) = 3.8 levels
  // finer.
  const testing::HalfScaleMatches m = testing::matchAgainstHalfScale(extractor, image);
  ASSERT_GE(m.matches, 30u);
  EXPECT_NEAR(m.median_scale_ratio, 2.0, 0.3);
  EXPECT_NEAR(m.median_level_difference, 4.0, 1.0);
}

TEST(OrbExtractor, SharesFeaturesBetweenLevelsByArea) {
  OrbExtractor extractor(OrbExtractorOptions{});
  const std::vector<int>& share = extractor.featuresPerLevel();
  ASSERT_EQ(share.size(), 8u);
  EXPECT_EQ(std::accumulate(share.begin(), share.end(), 0), 1000);
  for (std::size_t i = 1; i < share.size(); ++i)
    EXPECT_NEAR(static_cast<double>(share[i]) / share[i - 1], 1 / 1.44, 0.02) << "level " << i;
}

// Rotates a large texture about its centre and compares the central 640x480 crops, which lie inside the
// texture for any angle, so no artificial border enters either image.
void expectRotationInvariance(double angle_deg) {
  const cv::Mat source = texturedImage({800, 800}, 7);
  const cv::Mat M = cv::getRotationMatrix2D(cv::Point2f(399.5f, 399.5f), angle_deg, 1.0);
  cv::Mat rotated;
  cv::warpAffine(source, rotated, M, source.size(), cv::INTER_LINEAR);
  const cv::Rect crop(80, 160, 640, 480);

  OrbExtractor extractor(OrbExtractorOptions{});
  const FeatureSet a = extractFrom(extractor, source(crop).clone());
  const FeatureSet b = extractFrom(extractor, rotated(crop).clone());
  const std::vector<Match> matches = matchRatio(a, b);
  ASSERT_GE(matches.size(), 200u);

  // warpAffine moves source pixel p to M p; OpenCV's positive angle turns the image counter-clockwise on
  // screen, so keypoint directions change by atan2(M10, M00).
  const double expected_turn = std::atan2(M.at<double>(1, 0), M.at<double>(0, 0)) * 180.0 / CV_PI;
  int correct = 0;
  std::vector<double> angle_errors;
  for (const Match& m : matches) {
    const Keypoint& ka = a.keypoints[static_cast<std::size_t>(m.a)];
    const Keypoint& kb = b.keypoints[static_cast<std::size_t>(m.b)];
    const double sx = ka.raw.x() + crop.x, sy = ka.raw.y() + crop.y;
    const double px = M.at<double>(0, 0) * sx + M.at<double>(0, 1) * sy + M.at<double>(0, 2) - crop.x;
    const double py = M.at<double>(1, 0) * sx + M.at<double>(1, 1) * sy + M.at<double>(1, 2) - crop.y;
    if (std::hypot(px - kb.raw.x(), py - kb.raw.y()) > 3.0) continue;
    ++correct;
    angle_errors.push_back(std::abs(wrapDegrees(kb.angle_deg - ka.angle_deg - expected_turn)));
  }
  const double fraction = static_cast<double>(correct) / static_cast<double>(matches.size());
  EXPECT_GE(fraction, 0.6) << correct << " of " << matches.size() << " matches correct at " << angle_deg
                           << " deg";
  ASSERT_FALSE(angle_errors.empty());
  EXPECT_LT(median(angle_errors), 4.0) << "keypoint angles do not turn with the image";
  const auto within =
      std::count_if(angle_errors.begin(), angle_errors.end(), [](double e) { return e < 15; });
  EXPECT_GE(static_cast<double>(within) / static_cast<double>(angle_errors.size()), 0.9);
}

TEST(OrbExtractor, IsInvariantToRotationBy90Degrees) {
  expectRotationInvariance(90.0);
}
TEST(OrbExtractor, IsInvariantToRotationBy30Degrees) {
  expectRotationInvariance(30.0);
}

TEST(OrbExtractor, MatchesAcrossScaleTwoOctavesApart) {
  const cv::Mat small = texturedImage({640, 480}, 3);
  constexpr double kScale = 1.44;  // 1.2^2: two octaves
  cv::Mat large;
  cv::resize(small, large, cv::Size(), kScale, kScale, cv::INTER_LINEAR);

  OrbExtractor extractor(OrbExtractorOptions{});
  const FeatureSet a = extractFrom(extractor, small);
  const FeatureSet b = extractFrom(extractor, large);
  const std::vector<Match> matches = matchRatio(a, b);
  ASSERT_GE(matches.size(), 150u);

  int correct = 0, two_octaves = 0;
  for (const Match& m : matches) {
    const Keypoint& ka = a.keypoints[static_cast<std::size_t>(m.a)];
    const Keypoint& kb = b.keypoints[static_cast<std::size_t>(m.b)];
    // Pixel centres scale about the image corner's pixel edge, the resize's convention.
    const double px = (ka.raw.x() + 0.5) * kScale - 0.5, py = (ka.raw.y() + 0.5) * kScale - 0.5;
    if (std::hypot(px - kb.raw.x(), py - kb.raw.y()) > 3.0 * kScale) continue;
    ++correct;
    two_octaves += kb.octave == ka.octave + 2;
  }
  EXPECT_GE(static_cast<double>(correct) / static_cast<double>(matches.size()), 0.6)
      << correct << " of " << matches.size();
  EXPECT_GE(static_cast<double>(two_octaves) / correct, 0.6) << "the octave does not follow the scale";
}

// Fraction of set bits per descriptor bit, over the rows of `descriptors`.
std::vector<double> bitFrequencies(const cv::Mat& descriptors) {
  std::vector<double> ones(8 * kOrbDescriptorBytes, 0.0);
  for (int r = 0; r < descriptors.rows; ++r)
    for (int bit = 0; bit < 8 * kOrbDescriptorBytes; ++bit)
      ones[static_cast<std::size_t>(bit)] += (descriptors.at<std::uint8_t>(r, bit / 8) >> (bit % 8)) & 1;
  for (double& p : ones)
    p /= descriptors.rows;
  return ones;
}

TEST(OrbExtractor, DescriptorBitsAreBalancedAndUnrelatedFeaturesFarApart) {
  OrbExtractor extractor(OrbExtractorOptions{});
  const FeatureSet a = extractFrom(extractor, texturedImage({640, 480}, 29));
  const FeatureSet b = extractFrom(extractor, texturedImage({640, 480}, 31));
  ASSERT_GE(a.size(), 900u);
  ASSERT_GE(b.size(), 900u);

  // Every bit should split the features about evenly: a bit that is nearly always 0 or 1 carries little
  // information and pulls unrelated descriptors together.
  const std::vector<double> p = bitFrequencies(a.descriptors);
  double bias = 0;
  for (double pi : p)
    bias += std::abs(pi - 0.5);
  bias /= static_cast<double>(p.size());
  EXPECT_LT(bias, 0.12) << "mean |P(bit) - 0.5|";

  // Features of two different textures never correspond, so their distances are the background a matcher's
  // threshold must stay below; for independent fair bits the median would be 128.
  std::vector<double> distances;
  distances.reserve(a.size() * b.size());
  for (int i = 0; i < static_cast<int>(a.size()); ++i)
    for (int j = 0; j < static_cast<int>(b.size()); ++j)
      distances.push_back(hammingDistance(a.descriptors.ptr<std::uint8_t>(i),
                                          b.descriptors.ptr<std::uint8_t>(j), kOrbDescriptorBytes));
  const double median_distance = median(distances);
  std::nth_element(distances.begin(), distances.begin() + static_cast<std::ptrdiff_t>(distances.size() / 100),
                   distances.end());
  const double first_percentile = distances[distances.size() / 100];
  std::cout << "[ bits ] mean |P(bit) - 0.5| " << bias << "; unrelated pairs: median " << median_distance
            << ", 1st percentile " << first_percentile << " bits\n";
  EXPECT_GT(median_distance, 110.0);
  EXPECT_GT(first_percentile, 50.0) << "1st percentile of unrelated distances";
}

// The keypoints of an extraction as cv::ORB takes them: level-0 coordinates that are exactly the level pixel
// times the level's scale (cv::ORB rounds pt / scale back to that pixel), octave, angle and the feature's
// index as class_id.
std::vector<cv::KeyPoint> asOpenCvKeypoints(const OrbExtraction& e, float scale_factor) {
  const cv::Mat& level0 = e.pyramid[0];
  std::vector<cv::KeyPoint> keypoints;
  for (std::size_t i = 0; i < e.features.size(); ++i) {
    const Keypoint& kp = e.features.keypoints[i];
    const cv::Mat& level = e.pyramid[static_cast<std::size_t>(kp.octave)];
    // Inverse of the extractor's level-to-input mapping (see OrbExtraction); the result is a whole pixel.
    const float x =
        (kp.raw.x() + 0.5f) * static_cast<float>(level.cols) / static_cast<float>(level0.cols) - 0.5f;
    const float y =
        (kp.raw.y() + 0.5f) * static_cast<float>(level.rows) / static_cast<float>(level0.rows) - 0.5f;
    EXPECT_NEAR(x, std::round(x), 1e-3);
    EXPECT_NEAR(y, std::round(y), 1e-3);
    const auto scale = static_cast<float>(std::pow(static_cast<double>(scale_factor), kp.octave));
    keypoints.emplace_back(cv::Point2f(std::round(x) * scale, std::round(y) * scale), 31.0f * scale,
                           kp.angle_deg, kp.response, kp.octave, static_cast<int>(i));
  }
  return keypoints;
}

TEST(OrbExtractor, DescriptorsAreOpenCvOrbDescriptorsBitForBit) {
  struct Case {
    cv::Mat image;
    int levels;
    float scale_factor;
  };
  const std::vector<Case> cases{{texturedImage({640, 480}, 37), 8, 1.2f},
                                {texturedImage({752, 480}, 41), 4, 1.5f}};
  for (const Case& c : cases) {
    OrbExtractorOptions options;
    options.levels = c.levels;
    options.scale_factor = c.scale_factor;
    OrbExtractor extractor(options);
    const OrbExtraction e = extractor.extractWithPyramid(ImageFeatureInput{c.image, nullptr});
    ASSERT_GE(e.features.size(), 900u);

    // cv::ORB on the whole input image, building its own pyramid. edgeThreshold 0 keeps every keypoint.
    std::vector<cv::KeyPoint> keypoints = asOpenCvKeypoints(e, c.scale_factor);
    const auto orb = cv::ORB::create(1000, c.scale_factor, c.levels, 0, 0, 2, cv::ORB::HARRIS_SCORE, 31, 20);
    cv::Mat expected;
    orb->compute(c.image, keypoints, expected);
    ASSERT_EQ(keypoints.size(), e.features.size());
    ASSERT_EQ(expected.rows, e.features.descriptors.rows);
    for (std::size_t i = 0; i < keypoints.size(); ++i)
      ASSERT_EQ(keypoints[i].class_id, static_cast<int>(i)) << "cv::ORB reordered the keypoints";
    EXPECT_EQ(cv::norm(expected, e.features.descriptors, cv::NORM_HAMMING), 0.0)
        << c.levels << " levels, scale factor " << c.scale_factor;

    // With OpenCV's default edgeThreshold (31) compute() drops keypoints within 31 level-0 pixels of the
    // border; the rows it keeps still equal ours once re-associated through class_id.
    keypoints = asOpenCvKeypoints(e, c.scale_factor);
    const auto default_orb = cv::ORB::create(1000, c.scale_factor, c.levels);
    default_orb->compute(c.image, keypoints, expected);
    ASSERT_EQ(expected.rows, static_cast<int>(keypoints.size()));
    EXPECT_LT(keypoints.size(), e.features.size());
    for (std::size_t k = 0; k < keypoints.size(); ++k)
      ASSERT_EQ(hammingDistance(expected.ptr<std::uint8_t>(static_cast<int>(k)),
                                e.features.descriptors.ptr<std::uint8_t>(keypoints[k].class_id),
                                kOrbDescriptorBytes),
                0)
          << "feature " << keypoints[k].class_id;
  }
}

TEST(OrbExtractor, IsDeterministic) {
  const cv::Mat image = texturedImage({640, 480}, 5);
  OrbExtractor first(OrbExtractorOptions{});
  OrbExtractor second(OrbExtractorOptions{});
  const FeatureSet a = extractFrom(first, image);
  const FeatureSet b = extractFrom(first, image);
  const FeatureSet c = extractFrom(second, image);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.size(), c.size());
  EXPECT_EQ(cv::norm(a.descriptors, b.descriptors, cv::NORM_HAMMING), 0.0);
  EXPECT_EQ(cv::norm(a.descriptors, c.descriptors, cv::NORM_HAMMING), 0.0);
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a.keypoints[i].raw, c.keypoints[i].raw);
    EXPECT_EQ(a.keypoints[i].angle_deg, c.keypoints[i].angle_deg);
    EXPECT_EQ(a.keypoints[i].octave, c.keypoints[i].octave);
  }
}

TEST(OrbExtractor, UndistortsKeypointsWithTheCamera) {
  const PinholeCamera distorted(640, 480, 458.654, 457.296, 367.215, 248.375,
                                RadTanDistortion{-0.2834, 0.0740, 0.00019, 1.76e-05, 0});
  const PinholeCamera ideal(640, 480, 458.654, 457.296, 367.215, 248.375);
  OrbExtractor extractor(OrbExtractorOptions{});
  const cv::Mat image = texturedImage({640, 480}, 11);

  const FeatureSet f = extractFrom(extractor, image, &distorted);
  ASSERT_GT(f.size(), 500u);
  float largest_shift = 0;
  for (const Keypoint& kp : f.keypoints) {
    const Eigen::Vector2d expected = distorted.undistort(kp.raw.cast<double>());
    EXPECT_NEAR(kp.undistorted.x(), expected.x(), 1e-3);
    EXPECT_NEAR(kp.undistorted.y(), expected.y(), 1e-3);
    largest_shift = std::max(largest_shift, (kp.undistorted - kp.raw).norm());
  }
  EXPECT_GT(largest_shift, 5.0f) << "the distortion should move the corner features noticeably";

  for (const Keypoint& kp : extractFrom(extractor, image, &ideal).keypoints)
    EXPECT_EQ(kp.raw, kp.undistorted);
}

TEST(OrbExtractor, ReturnsThePyramidItRanOn) {
  OrbExtractor extractor(OrbExtractorOptions{});
  const cv::Mat image = texturedImage({640, 480}, 13);
  const OrbExtraction e = extractor.extractWithPyramid(ImageFeatureInput{image, nullptr});
  ASSERT_EQ(e.pyramid.size(), 8u);
  EXPECT_EQ(cv::norm(e.pyramid[0], image, cv::NORM_INF), 0.0);
  for (std::size_t i = 0; i < e.pyramid.size(); ++i) {
    const double s = std::pow(1.2, static_cast<double>(i));
    EXPECT_EQ(e.pyramid[i].cols, static_cast<int>(std::lround(640 / s)));
    EXPECT_EQ(e.pyramid[i].rows, static_cast<int>(std::lround(480 / s)));
    EXPECT_EQ(e.pyramid[i].type(), CV_8UC1);
  }
  // The levels stay valid after the next extraction: they are not the extractor's scratch.
  const cv::Mat level3 = e.pyramid[3].clone();
  extractor.extract(ImageFeatureInput{texturedImage({640, 480}, 14), nullptr});
  EXPECT_EQ(cv::norm(level3, e.pyramid[3], cv::NORM_INF), 0.0);
  EXPECT_EQ(e.features.size(), extractor.extract(ImageFeatureInput{image, nullptr}).size());
}

TEST(OrbExtractor, WorksWithOneLevelAndASmallPatch) {
  OrbExtractorOptions options;
  options.features = 200;
  options.levels = 1;
  options.patch_size = 15;
  options.edge_threshold = 8;
  OrbExtractor extractor(options);
  const FeatureSet f = extractFrom(extractor, texturedImage({320, 240}, 23));
  EXPECT_GE(f.size(), 180u);
  EXPECT_LE(f.size(), 200u);
  EXPECT_EQ(f.pyramid.levels, 1);
  for (const Keypoint& kp : f.keypoints) {
    EXPECT_EQ(kp.octave, 0);
    EXPECT_TRUE(kp.raw.x() >= 8 && kp.raw.x() < 312 && kp.raw.y() >= 8 && kp.raw.y() < 232);
  }
}

TEST(OrbExtractor, HandlesFeaturelessAndTinyImages) {
  OrbExtractor extractor(OrbExtractorOptions{});
  for (const cv::Mat& flat :
       {cv::Mat(480, 640, CV_8UC1, cv::Scalar(0)), cv::Mat(480, 640, CV_8UC1, cv::Scalar(128))}) {
    const FeatureSet f = extractFrom(extractor, flat);
    EXPECT_EQ(f.size(), 0u);
    EXPECT_EQ(f.descriptors.rows, 0);
    EXPECT_EQ(f.descriptors.cols, 32);
  }
  for (const cv::Size size : {cv::Size(20, 20), cv::Size(1, 1), cv::Size(40, 33), cv::Size(640, 8)}) {
    const FeatureSet f = extractFrom(extractor, texturedImage(size, 17));
    EXPECT_EQ(f.descriptors.rows, static_cast<int>(f.size())) << size;
    for (const Keypoint& kp : f.keypoints)
      EXPECT_TRUE(kp.raw.x() >= 0 && kp.raw.x() < size.width && kp.raw.y() >= 0 && kp.raw.y() < size.height);
  }
  EXPECT_EQ(extractFrom(extractor, cv::Mat()).size(), 0u);
  EXPECT_THROW(extractFrom(extractor, cv::Mat(48, 64, CV_8UC3, cv::Scalar::all(0))), std::invalid_argument);
}

TEST(OrbExtractor, ExtractsFromARealFrameWhenAvailable) {
  const std::filesystem::path frame =
      std::filesystem::path(MODSLAM_SHARED_DATA_DIR) / "7scenes_tsdf1000" / "frame-000000.color.jpg";
  if (!std::filesystem::exists(frame)) GTEST_SKIP() << "shared data absent: " << frame;
  const cv::Mat grey = cv::imread(frame.string(), cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(grey.empty());
  OrbExtractor extractor(OrbExtractorOptions{});
  EXPECT_GE(extractFrom(extractor, grey).size(), 900u);
}

TEST(OrbExtractorParameters, ReadsValuesAndRejectsInvalidOnesNamingTheKey) {
  Parameters good(YAML::Load("{features: 500, levels: 4, scale_factor: 1.3, fast_threshold: 25}"),
                  "features.extractor");
  OrbExtractor extractor(good);
  good.finish();
  EXPECT_EQ(extractor.options().features, 500);
  EXPECT_EQ(extractor.options().levels, 4);
  EXPECT_FLOAT_EQ(extractor.options().scale_factor, 1.3f);
  EXPECT_EQ(extractor.options().fast_threshold, 25);
  EXPECT_EQ(extractor.options().min_fast_threshold, 7);

  auto messageFor = [](const std::string& yaml) -> std::string {
    Parameters p(YAML::Load(yaml), "features.extractor");
    try {
      OrbExtractor rejected(p);
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "accepted";
  };
  EXPECT_NE(messageFor("{features: 0}").find("features.extractor.features"), std::string::npos);
  EXPECT_NE(messageFor("{scale_factor: 1.0}").find("features.extractor.scale_factor"), std::string::npos);
  EXPECT_NE(messageFor("{fast_threshold: 10, min_fast_threshold: 12}")
                .find("features.extractor.min_fast_threshold"),
            std::string::npos);
  EXPECT_NE(messageFor("{patch_size: 30}").find("features.extractor.patch_size"), std::string::npos);
  EXPECT_NE(messageFor("{edge_threshold: 10}").find("features.extractor.edge_threshold"), std::string::npos);
  EXPECT_NE(messageFor("{levels: many}").find("features.extractor.levels"), std::string::npos);

  OrbExtractorOptions bad;
  bad.levels = 0;
  EXPECT_THROW(OrbExtractor{bad}, std::invalid_argument);
}

TEST(OrbExtractorParameters, RegistersAsOrbExtractor) {
  ComponentRegistry registry;
  OrbExtractor::registerWith(registry);
  const auto names = registry.names<FComponent<ImageFeatureInput>>();
  ASSERT_EQ(names, std::vector<std::string>{"orb_extractor"});

  SlotConfig slot{"features.extractor", "orb_extractor",
                  Parameters(YAML::Load("{features: 300}"), "features.extractor")};
  const auto component = registry.create<FComponent<ImageFeatureInput>>(slot);
  const FeatureSet f = component->extract(ImageFeatureInput{texturedImage({640, 480}, 19), nullptr});
  EXPECT_GE(f.size(), 270u);
  EXPECT_LE(f.size(), 300u);

  SlotConfig misspelt{"features.extractor", "orb_extractor",
                      Parameters(YAML::Load("{featurs: 300}"), "features.extractor")};
  EXPECT_THROW(registry.create<FComponent<ImageFeatureInput>>(misspelt), ConfigError);
}

}  // namespace
}  // namespace modslam
