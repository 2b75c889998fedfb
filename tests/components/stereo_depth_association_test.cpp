#include "components/features/stereo_depth_association.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "components/features/orb_descriptor.hpp"
#include "components/features/orb_extractor.hpp"
#include "core/camera/stereo_rectifier.hpp"
#include "core/composition/component_registry.hpp"
#include "tests/support/wide_descriptors.hpp"

namespace modslam {
namespace {

// EuRoC-like rectified camera: 752x480, 11 cm baseline.
StereoCamera makeCamera() {
  StereoCamera camera;
  camera.camera = PinholeCamera(752, 480, 450.0, 450.0, 375.5, 239.5);
  camera.baseline = 0.11;
  return camera;
}

// Random filled shapes of all sizes on a grey ramp, slightly blurred so that a sub-pixel shift of the image
// is well defined, with fine noise baked in as surface texture.
cv::Mat makeTexture(cv::Size size, std::uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat image(size, CV_8UC1);
  for (int v = 0; v < size.height; ++v)
    for (int u = 0; u < size.width; ++u)
      image.at<std::uint8_t>(v, u) =
          static_cast<std::uint8_t>(80 + (u + v) * 100 / (size.width + size.height));
  for (int i = 0; i < 700; ++i) {
    const cv::Point centre(rng.uniform(0, size.width), rng.uniform(0, size.height));
    const int extent = rng.uniform(3, 40);
    const cv::Scalar colour(rng.uniform(0, 256));
    switch (rng.uniform(0, 3)) {
      case 0:
        cv::circle(image, centre, extent, colour, cv::FILLED, cv::LINE_AA);
        break;
      case 1:
        cv::ellipse(image, centre, cv::Size(extent, rng.uniform(2, 20)), rng.uniform(0.0, 180.0), 0, 360,
                    colour, cv::FILLED, cv::LINE_AA);
        break;
      default:
        cv::line(image, centre, centre + cv::Point(rng.uniform(-40, 40), rng.uniform(-40, 40)), colour,
                 rng.uniform(1, 4), cv::LINE_AA);
    }
  }
  cv::GaussianBlur(image, image, cv::Size(), 0.8);
  cv::Mat noise(size, CV_16SC1);
  rng.fill(noise, cv::RNG::NORMAL, 0, 4);
  cv::Mat textured;
  image.convertTo(textured, CV_16SC1);
  textured += noise;
  textured.convertTo(image, CV_8UC1);
  return image;
}

// Independent sensor noise of each camera, and a gain/offset difference between the two.
cv::Mat expose(const cv::Mat& image, double gain, double offset, std::uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat noise(image.size(), CV_32FC1), exposed;
  rng.fill(noise, cv::RNG::NORMAL, 0, 1.5);
  image.convertTo(exposed, CV_32FC1, gain, offset);
  exposed += noise;
  exposed.convertTo(exposed, CV_8UC1);
  return exposed;
}

// A rectified pair of two fronto-parallel planes: the upper half of the image at one disparity, the lower
// half at another. The disparities are multiples of 1/32 px, the precision of cv::remap's interpolation
// tables, so the shift it applies is exactly the ground truth.
constexpr float kUpperDisparity = 20.375f;   // 2.43 m with bf = 49.5
constexpr float kLowerDisparity = 35.8125f;  // 1.38 m
struct StereoPair {
  cv::Mat left, right;
};
StereoPair makePair(std::uint64_t seed) {
  const cv::Mat scene = makeTexture(cv::Size(752, 480), seed);
  cv::Mat map_x(scene.size(), CV_32FC1), map_y(scene.size(), CV_32FC1);
  for (int v = 0; v < scene.rows; ++v)
    for (int u = 0; u < scene.cols; ++u) {
      // The right image at u shows what the left image shows at u + disparity.
      map_x.at<float>(v, u) =
          static_cast<float>(u) + (v < scene.rows / 2 ? kUpperDisparity : kLowerDisparity);
      map_y.at<float>(v, u) = static_cast<float>(v);
    }
  cv::Mat shifted;
  cv::remap(scene, shifted, map_x, map_y, cv::INTER_CUBIC, cv::BORDER_REFLECT_101);
  return {expose(scene, 1.0, 0.0, seed + 100), expose(shifted, 0.9, 12.0, seed + 200)};
}

FeatureSet toFeatureSet(const std::vector<cv::KeyPoint>& keypoints, const cv::Mat& descriptors) {
  FeatureSet features;
  features.descriptor_kind = kOrbDescriptorKind;
  features.pyramid = ScalePyramid::make(8, 1.2f);
  for (const cv::KeyPoint& kp : keypoints) {
    Keypoint k;
    k.raw = k.undistorted = Eigen::Vector2f(kp.pt.x, kp.pt.y);
    k.octave = kp.octave;
    k.angle_deg = kp.angle;
    k.response = kp.response;
    features.keypoints.push_back(k);
  }
  features.descriptors = descriptors;
  return features;
}

enum class Extractor { kOpenCv, kModslam };

FeatureSet detect(const cv::Mat& grey, const PinholeCamera& camera, Extractor extractor) {
  if (extractor == Extractor::kModslam) return OrbExtractor(OrbExtractorOptions{}).extract({grey, &camera});
  auto orb = cv::ORB::create(1000, 1.2f, 8);
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  orb->detectAndCompute(grey, cv::noArray(), keypoints, descriptors);
  return toFeatureSet(keypoints, descriptors);
}

double quantile(std::vector<double> values, double q) {
  const auto at = values.begin() + static_cast<std::ptrdiff_t>(q * static_cast<double>(values.size() - 1));
  std::nth_element(values.begin(), at, values.end());
  return *at;
}

class StereoDepthSynthetic : public ::testing::TestWithParam<Extractor> {};

TEST_P(StereoDepthSynthetic, RecoversKnownDisparitiesToSubPixelAccuracy) {
  const StereoCamera camera = makeCamera();
  const StereoPair pair = makePair(1);
  const FeatureSet left = detect(pair.left, camera.camera, GetParam());
  const FeatureSet right = detect(pair.right, camera.camera, GetParam());
  ASSERT_GT(left.size(), 800u);
  ASSERT_GT(right.size(), 800u);

  StereoDepthAssociation association{StereoDepthAssociation::Options{}};
  const FeatureSet result = association.extract({&left, &right, pair.left, pair.right, &camera});
  ASSERT_EQ(result.depth.size(), left.size());
  ASSERT_EQ(result.right_u.size(), left.size());

  std::size_t associated = 0;
  std::vector<double> errors;
  for (std::size_t i = 0; i < result.size(); ++i) {
    if (!result.hasDepth(static_cast<FeatureIndex>(i))) {
      EXPECT_EQ(result.right_u[i], -1.0f);
      continue;
    }
    ++associated;
    const Keypoint& kp = result.keypoints[i];
    const float disparity = kp.undistorted.x() - result.right_u[i];
    EXPECT_NEAR(result.depth[i], camera.bf() / disparity, 1e-4 * result.depth[i]);
    // Patches that straddle the two planes have no single true disparity.
    if (std::abs(kp.undistorted.y() - 240.0f) < 24.0f) continue;
    const float truth = kp.undistorted.y() < 240.0f ? kUpperDisparity : kLowerDisparity;
    errors.push_back(std::abs(disparity - truth));
  }
  ASSERT_FALSE(errors.empty());
  const double fraction = static_cast<double>(associated) / static_cast<double>(left.size());
  const double median = quantile(errors, 0.5), p95 = quantile(errors, 0.95);
  std::cout << "[ synthetic ] " << left.size() << " left / " << right.size() << " right features, "
            << associated << " associated (" << 100.0 * fraction << "%); |disparity error| median " << median
            << " px, p95 " << p95 << " px, max " << quantile(errors, 1.0) << " px\n";
  EXPECT_GE(fraction, 0.5);
  EXPECT_LT(median, 0.1);
  EXPECT_LT(p95, 0.5);
}

TEST_P(StereoDepthSynthetic, FindsAlmostNothingBetweenUnrelatedImages) {
  const StereoCamera camera = makeCamera();
  const cv::Mat left_image = expose(makeTexture(cv::Size(752, 480), 3), 1.0, 0.0, 10);
  const cv::Mat right_image = expose(makeTexture(cv::Size(752, 480), 4), 1.0, 0.0, 11);
  const FeatureSet left = detect(left_image, camera.camera, GetParam());
  const FeatureSet right = detect(right_image, camera.camera, GetParam());

  StereoDepthAssociation association{StereoDepthAssociation::Options{}};
  const FeatureSet result = association.extract({&left, &right, left_image, right_image, &camera});
  const auto associated =
      std::count_if(result.depth.begin(), result.depth.end(), [](float d) { return d > 0; });
  std::cout << "[ unrelated ] " << associated << " of " << left.size() << " left features associated\n";
  EXPECT_LT(static_cast<double>(associated), 0.05 * static_cast<double>(left.size()));
}

TEST_P(StereoDepthSynthetic, KeepsToTheConfiguredDepthRange) {
  const StereoCamera camera = makeCamera();
  const StereoPair pair = makePair(5);
  const FeatureSet left = detect(pair.left, camera.camera, GetParam());
  const FeatureSet right = detect(pair.right, camera.camera, GetParam());
  // Nearest depth 1.8 m: the upper plane (2.43 m) is in range, the lower one (1.38 m) is not.
  StereoDepthAssociation association{StereoDepthAssociation::Options{.min_depth = 1.8}};
  const FeatureSet result = association.extract({&left, &right, pair.left, pair.right, &camera});
  std::size_t upper = 0, lower = 0, lower_associated = 0;
  for (std::size_t i = 0; i < result.size(); ++i) {
    const float v = result.keypoints[i].undistorted.y();
    if (v < 216.0f && result.hasDepth(static_cast<FeatureIndex>(i))) {
      ++upper;
      EXPECT_GE(result.depth[i], 1.8f);
    }
    if (v > 264.0f) {
      ++lower;
      if (result.hasDepth(static_cast<FeatureIndex>(i))) ++lower_associated;
    }
  }
  std::cout << "[ range ] upper plane: " << upper
            << " associated; lower plane (out of range): " << lower_associated << " of " << lower
            << " associated\n";
  EXPECT_GT(upper, 100u);
  EXPECT_LT(static_cast<double>(lower_associated), 0.05 * static_cast<double>(lower));
}

INSTANTIATE_TEST_SUITE_P(StereoDepth, StereoDepthSynthetic,
                         ::testing::Values(Extractor::kOpenCv, Extractor::kModslam), [](const auto& info) {
                           return info.param == Extractor::kOpenCv ? "OpenCvOrb" : "OrbExtractor";
                         });

TEST(StereoDepthAssociation, RejectsInconsistentInput) {
  const StereoCamera camera = makeCamera();
  const StereoPair pair = makePair(7);
  const FeatureSet left = detect(pair.left, camera.camera, Extractor::kOpenCv);
  const FeatureSet right = detect(pair.right, camera.camera, Extractor::kOpenCv);
  StereoDepthAssociation association{StereoDepthAssociation::Options{}};

  EXPECT_THROW(association.extract({nullptr, &right, pair.left, pair.right, &camera}), std::invalid_argument);
  EXPECT_THROW(association.extract({&left, &right, pair.left, pair.right, nullptr}), std::invalid_argument);
  // Left and right of different kinds, a kind that is not binary, rows shorter than the kind says.
  FeatureSet other_kind = right;
  testing::widenDescriptors(other_kind, testing::kBinary512);
  EXPECT_THROW(association.extract({&left, &other_kind, pair.left, pair.right, &camera}),
               std::invalid_argument);
  FeatureSet not_binary = right;
  not_binary.descriptor_kind = DescriptorKind{"none", 0, DescriptorMetric::kHamming};
  EXPECT_THROW(association.extract({&left, &not_binary, pair.left, pair.right, &camera}),
               std::invalid_argument);
  EXPECT_NE(association.descriptorRefusal(not_binary.descriptor_kind), "");
  FeatureSet short_rows = right;
  short_rows.descriptor_kind = testing::kBinary486;
  EXPECT_THROW(association.extract({&left, &short_rows, pair.left, pair.right, &camera}),
               std::invalid_argument);
  FeatureSet deep_octave = left;
  deep_octave.keypoints[0].octave = 8;
  EXPECT_THROW(association.extract({&deep_octave, &right, pair.left, pair.right, &camera}),
               std::invalid_argument);
  cv::Mat small;
  cv::resize(pair.right, small, cv::Size(376, 240));
  try {
    association.extract({&left, &right, pair.left, small, &camera});
    ADD_FAILURE() << "a 376x240 right image was accepted for a 752x480 camera";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("376x240"), std::string::npos) << e.what();
  }

  // No features on one side is not an error: nothing gets depth.
  FeatureSet empty;
  empty.descriptor_kind = kOrbDescriptorKind;
  const FeatureSet result = association.extract({&left, &empty, pair.left, pair.right, &camera});
  ASSERT_EQ(result.depth.size(), left.size());
  EXPECT_TRUE(std::all_of(result.depth.begin(), result.depth.end(), [](float d) { return d == -1.0f; }));
}

TEST(StereoDepthAssociation, DefaultThresholdIsSeventyFiveBitsOfOrb) {
  EXPECT_EQ(distanceInBits(StereoDepthAssociation::Options{}.max_descriptor_distance, kOrbDescriptorKind),
            75);
}

// 512-bit rows repeating the 256-bit ones double every distance and the threshold (150 bits): the result is
// ORB's exactly. 486-bit rows change the distances unevenly, and the disparities must still be recovered.
TEST(StereoDepthAssociation, AssociatesAnyBinaryDescriptorLength) {
  const StereoCamera camera = makeCamera();
  const StereoPair pair = makePair(1);
  const FeatureSet left = detect(pair.left, camera.camera, Extractor::kOpenCv);
  const FeatureSet right = detect(pair.right, camera.camera, Extractor::kOpenCv);
  StereoDepthAssociation association{StereoDepthAssociation::Options{}};
  const FeatureSet orb = association.extract({&left, &right, pair.left, pair.right, &camera});
  for (const DescriptorKind& kind : {testing::kBinary512, testing::kBinary486}) {
    EXPECT_EQ(association.descriptorRefusal(kind), "");
    FeatureSet wide_left = left, wide_right = right;
    testing::widenDescriptors(wide_left, kind);
    testing::widenDescriptors(wide_right, kind);
    const FeatureSet result = association.extract({&wide_left, &wide_right, pair.left, pair.right, &camera});
    ASSERT_EQ(result.depth.size(), left.size());
    EXPECT_EQ(result.descriptor_kind, kind);
    if (kind == testing::kBinary512) {
      EXPECT_EQ(result.depth, orb.depth);
      EXPECT_EQ(result.right_u, orb.right_u);
      continue;
    }
    std::size_t associated = 0;
    std::vector<double> errors;
    for (std::size_t i = 0; i < result.size(); ++i) {
      if (!result.hasDepth(static_cast<FeatureIndex>(i))) continue;
      ++associated;
      const Keypoint& kp = result.keypoints[i];
      if (std::abs(kp.undistorted.y() - 240.0f) < 24.0f) continue;
      const float truth = kp.undistorted.y() < 240.0f ? kUpperDisparity : kLowerDisparity;
      errors.push_back(std::abs(kp.undistorted.x() - result.right_u[i] - truth));
    }
    ASSERT_FALSE(errors.empty());
    EXPECT_GE(static_cast<double>(associated), 0.5 * static_cast<double>(left.size()));
    EXPECT_LT(quantile(errors, 0.5), 0.1);
    EXPECT_LT(quantile(errors, 0.95), 0.5);
  }
}

TEST(StereoDepthAssociation, ParametersRejectBadValuesNamingTheKey) {
  for (const auto& [yaml, key] : std::vector<std::pair<std::string, std::string>>{
           {"{max_descriptor_distance: -1}", "max_descriptor_distance"},
           {"{max_descriptor_distance: 75}", "max_descriptor_distance"},
           {"{min_depth: 0}", "min_depth"},
           {"{max_depth: 0.05}", "max_depth"},
           {"{min_depth: 5, max_depth: 4}", "max_depth"},
           {"{patch_radius: 0}", "patch_radius"},
           {"{search_radius: 0}", "search_radius"},
           {"{search_radius: 100}", "search_radius"},
           {"{min_patch_correlation: 1.5}", "min_patch_correlation"}}) {
    Parameters parameters(YAML::Load(yaml), "tracking.stereo");
    try {
      StereoDepthAssociation association(parameters);
      ADD_FAILURE() << yaml << " was accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("tracking.stereo." + key), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(StereoDepthAssociation(StereoDepthAssociation::Options{.patch_radius = 0}), ConfigError);
}

TEST(StereoDepthAssociation, IsBuiltFromACompositionByName) {
  ComponentRegistry registry;
  StereoDepthAssociation::registerWith(registry);
  auto composition = Composition::parse(R"(
tracking:
  stereo: {component: stereo_depth_association, params: {max_descriptor_distance: 0.25, max_depth: 30}}
)");
  auto component = registry.create<FComponent<StereoDepthInput>>(composition.slot("tracking", "stereo"));
  auto* association = dynamic_cast<StereoDepthAssociation*>(component.get());
  ASSERT_NE(association, nullptr);
  EXPECT_EQ(association->options().max_descriptor_distance, 0.25);
  EXPECT_EQ(association->options().max_depth, 30.0);
  EXPECT_EQ(association->options().patch_radius, 5);

  auto misspelt =
      Composition::parse("tracking:\n  stereo: {component: stereo_depth_association, params: {patch: 3}}\n");
  EXPECT_THROW(registry.create<FComponent<StereoDepthInput>>(misspelt.slot("tracking", "stereo")),
               ConfigError);
}

// --- The real shared EuRoC clip ---------------------------------------------------------------------------

const std::filesystem::path kEuroc = std::filesystem::path(MODSLAM_SHARED_DATA_DIR) / "euroc_v101_micro";

// One camera of an EuRoC sensor.yaml (OpenCV FileStorage reads its "%YAML:1.0" header natively).
struct EurocSensor {
  PinholeCamera camera;
  SE3 T_body_camera;
};
EurocSensor readSensor(const std::filesystem::path& file) {
  cv::FileStorage fs(file.string(), cv::FileStorage::READ);
  if (!fs.isOpened()) throw std::runtime_error("cannot read " + file.string());
  std::vector<double> intrinsics, distortion, t_bs;
  std::vector<int> resolution;
  fs["intrinsics"] >> intrinsics;
  fs["distortion_coefficients"] >> distortion;
  fs["resolution"] >> resolution;
  fs["T_BS"]["data"] >> t_bs;
  if (intrinsics.size() != 4 || distortion.size() != 4 || resolution.size() != 2 || t_bs.size() != 16)
    throw std::runtime_error(file.string() + ": unexpected sensor.yaml layout");
  Eigen::Matrix4d T;
  for (int i = 0; i < 16; ++i)
    T(i / 4, i % 4) = t_bs[i];
  return {
      PinholeCamera(resolution[0], resolution[1], intrinsics[0], intrinsics[1], intrinsics[2], intrinsics[3],
                    RadTanDistortion{distortion[0], distortion[1], distortion[2], distortion[3], 0}),
      SE3::fromMatrix(T)};
}

// The image named on the first data line of camN/data.csv.
cv::Mat readFirstImage(const std::string& cam) {
  std::ifstream csv(kEuroc / "mav0" / cam / "data.csv");
  std::string line;
  while (std::getline(csv, line) && (line.empty() || line[0] == '#')) {
  }
  const std::string name = line.substr(line.find(',') + 1);
  const std::string trimmed = name.substr(0, name.find_last_not_of(" \r\n") + 1);
  return cv::imread((kEuroc / "mav0" / cam / "data" / trimmed).string(), cv::IMREAD_GRAYSCALE);
}

TEST(StereoDepthAssociation, GivesPlausibleDepthsOnTheEurocClip) {
  if (!std::filesystem::exists(kEuroc / "mav0" / "cam0" / "sensor.yaml"))
    GTEST_SKIP() << "shared EuRoC clip not found at " << kEuroc << " (set MODSLAM_SHARED_DATA_DIR)";
  const EurocSensor cam0 = readSensor(kEuroc / "mav0" / "cam0" / "sensor.yaml");
  const EurocSensor cam1 = readSensor(kEuroc / "mav0" / "cam1" / "sensor.yaml");
  const StereoRectifier rectifier(
      StereoRig{cam0.camera, cam1.camera, cam0.T_body_camera.inverse() * cam1.T_body_camera});
  const StereoCamera& camera = rectifier.rectifiedCamera();
  const cv::Mat left_raw = readFirstImage("cam0"), right_raw = readFirstImage("cam1");
  ASSERT_FALSE(left_raw.empty());
  ASSERT_FALSE(right_raw.empty());
  cv::Mat left_image, right_image;
  rectifier.rectify(left_raw, right_raw, left_image, right_image);

  for (const Extractor extractor : {Extractor::kModslam, Extractor::kOpenCv}) {
    const FeatureSet left = detect(left_image, camera.camera, extractor);
    const FeatureSet right = detect(right_image, camera.camera, extractor);
    StereoDepthAssociation association{StereoDepthAssociation::Options{}};
    const FeatureSet result = association.extract({&left, &right, left_image, right_image, &camera});
    std::vector<double> depths;
    for (const float d : result.depth)
      if (d > 0) depths.push_back(d);
    ASSERT_FALSE(depths.empty());
    const auto plausible =
        std::count_if(depths.begin(), depths.end(), [](double d) { return d >= 0.3 && d <= 20; });
    const double fraction = static_cast<double>(plausible) / static_cast<double>(left.size());
    const double median = quantile(depths, 0.5);
    std::cout << "[ euroc ] " << (extractor == Extractor::kModslam ? "OrbExtractor" : "OpenCV ORB")
              << ": baseline " << camera.baseline << " m, bf " << camera.bf() << "; " << left.size()
              << " left / " << right.size() << " right features, " << depths.size() << " with depth, "
              << plausible << " in 0.3-20 m (" << 100.0 * fraction << "%); depth p5 "
              << quantile(depths, 0.05) << " m, median " << median << " m, p95 " << quantile(depths, 0.95)
              << " m\n";
    EXPECT_GE(fraction, 0.3);
    EXPECT_GT(median, 1.5);
    EXPECT_LT(median, 6.0);
  }
}

}  // namespace
}  // namespace modslam
