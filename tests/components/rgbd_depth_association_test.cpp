#include "components/features/rgbd_depth_association.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <limits>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "components/features/orb_descriptor.hpp"
#include "components/features/orb_extractor.hpp"
#include "core/composition/component_registry.hpp"

namespace modslam {
namespace {

// A 640x480 RGB-D camera with distortion, so that raw and undistorted keypoints differ.
RgbdCamera makeCamera() {
  RgbdCamera camera;
  camera.camera = PinholeCamera(640, 480, 525.0, 525.0, 319.5, 239.5, RadTanDistortion{0.1, -0.05, 0, 0, 0});
  camera.depth_scale = 5000.0;
  camera.baseline = 0.08;
  return camera;
}

// Keypoints at the given raw pixels, with the camera's undistorted positions.
FeatureSet makeFeatures(const PinholeCamera& camera, const std::vector<Eigen::Vector2f>& raw) {
  FeatureSet features;
  features.descriptor_kind = kOrbDescriptorKind;
  features.pyramid = ScalePyramid::make(8, 1.2f);
  for (const Eigen::Vector2f& pixel : raw) {
    Keypoint kp;
    kp.raw = pixel;
    kp.undistorted = camera.undistort(pixel.cast<double>()).cast<float>();
    features.keypoints.push_back(kp);
  }
  features.descriptors = cv::Mat::zeros(static_cast<int>(raw.size()), 32, CV_8UC1);
  return features;
}

// Depth in metres that the synthetic depth images hold at pixel (u, v): a slanted plane, 0.5 m to 5.6 m.
float planeDepth(int u, int v) {
  return 0.5f + 0.005f * static_cast<float>(u) + 0.004f * static_cast<float>(v);
}

TEST(RgbdDepthAssociation, ReadsSixteenBitDepthAtTheRoundedRawPixel) {
  const RgbdCamera camera = makeCamera();
  cv::Mat depth(480, 640, CV_16UC1);
  for (int v = 0; v < depth.rows; ++v)
    for (int u = 0; u < depth.cols; ++u)
      depth.at<std::uint16_t>(v, u) = static_cast<std::uint16_t>(std::lround(planeDepth(u, v) * 5000.0));
  // 10.4 rounds down and 20.6 up; 639.4 and 479.4 are the last pixel; -0.4 still rounds onto column 0.
  const FeatureSet features =
      makeFeatures(camera.camera, {{10.4f, 20.6f}, {320.0f, 240.0f}, {639.4f, 479.4f}, {-0.4f, 100.0f}});
  const std::vector<std::pair<int, int>> expected_pixel = {{10, 21}, {320, 240}, {639, 479}, {0, 100}};

  RgbdDepthAssociation association{RgbdDepthAssociation::Options{}};
  const FeatureSet result = association.extract({&features, depth, &camera});
  ASSERT_EQ(result.depth.size(), features.size());
  ASSERT_EQ(result.right_u.size(), features.size());
  for (std::size_t i = 0; i < features.size(); ++i) {
    const auto [u, v] = expected_pixel[i];
    const float metres = static_cast<float>(depth.at<std::uint16_t>(v, u)) / 5000.0f;
    EXPECT_FLOAT_EQ(result.depth[i], metres) << i;
    EXPECT_FLOAT_EQ(result.right_u[i], features.keypoints[i].undistorted.x() - camera.bf() / metres) << i;
  }
  // Everything else is the input's.
  EXPECT_EQ(result.descriptor_kind, features.descriptor_kind);
  EXPECT_EQ(result.keypoints[0].raw, features.keypoints[0].raw);
  EXPECT_EQ(result.descriptors.rows, features.descriptors.rows);
}

TEST(RgbdDepthAssociation, ReadsFloatDepthInMetres) {
  const RgbdCamera camera = makeCamera();
  cv::Mat depth(480, 640, CV_32FC1);
  for (int v = 0; v < depth.rows; ++v)
    for (int u = 0; u < depth.cols; ++u)
      depth.at<float>(v, u) = planeDepth(u, v);
  const FeatureSet features = makeFeatures(camera.camera, {{100.2f, 50.7f}, {500.0f, 400.0f}});

  RgbdDepthAssociation association{RgbdDepthAssociation::Options{}};
  const FeatureSet result = association.extract({&features, depth, &camera});
  EXPECT_FLOAT_EQ(result.depth[0], planeDepth(100, 51));
  EXPECT_FLOAT_EQ(result.depth[1], planeDepth(500, 400));
  EXPECT_FLOAT_EQ(result.right_u[1],
                  features.keypoints[1].undistorted.x() - camera.bf() / planeDepth(500, 400));
}

TEST(RgbdDepthAssociation, MarksMissingAndOutOfRangeDepthWithMinusOne) {
  const RgbdCamera camera = makeCamera();
  cv::Mat depth(480, 640, CV_32FC1, cv::Scalar(2.0f));
  depth.at<float>(10, 10) = 0.0f;
  depth.at<float>(10, 20) = std::numeric_limits<float>::quiet_NaN();
  depth.at<float>(10, 30) = std::numeric_limits<float>::infinity();
  depth.at<float>(10, 40) = 0.05f;  // below min_depth
  depth.at<float>(10, 50) = 9.0f;   // beyond max_depth
  depth.at<float>(10, 60) = -1.0f;
  const FeatureSet features = makeFeatures(
      camera.camera, {{10, 10}, {20, 10}, {30, 10}, {40, 10}, {50, 10}, {60, 10}, {70, 10}, {700, 10}});

  RgbdDepthAssociation association{RgbdDepthAssociation::Options{}};
  const FeatureSet result = association.extract({&features, depth, &camera});
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(result.depth[i], -1.0f) << i;
    EXPECT_EQ(result.right_u[i], -1.0f) << i;
    EXPECT_FALSE(result.hasDepth(static_cast<FeatureIndex>(i)));
  }
  EXPECT_FLOAT_EQ(result.depth[6], 2.0f);
  EXPECT_EQ(result.depth[7], -1.0f);  // outside the image

  // A 16-bit zero is the sensor's "no return".
  cv::Mat depth16(480, 640, CV_16UC1, cv::Scalar(10000));
  depth16.at<std::uint16_t>(10, 10) = 0;
  const FeatureSet result16 = association.extract({&features, depth16, &camera});
  EXPECT_EQ(result16.depth[0], -1.0f);
  EXPECT_FLOAT_EQ(result16.depth[1], 2.0f);

  // The range is configurable.
  RgbdDepthAssociation far{RgbdDepthAssociation::Options{.min_depth = 0.01, .max_depth = 10.0}};
  const FeatureSet far_result = far.extract({&features, depth, &camera});
  EXPECT_FLOAT_EQ(far_result.depth[3], 0.05f);
  EXPECT_FLOAT_EQ(far_result.depth[4], 9.0f);
}

TEST(RgbdDepthAssociation, RejectsMisSizedOrMistypedDepth) {
  const RgbdCamera camera = makeCamera();
  const FeatureSet features = makeFeatures(camera.camera, {{10, 10}});
  RgbdDepthAssociation association{RgbdDepthAssociation::Options{}};
  try {
    association.extract({&features, cv::Mat(240, 320, CV_16UC1, cv::Scalar(0)), &camera});
    ADD_FAILURE() << "a 320x240 depth image was accepted for a 640x480 camera";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("320x240"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("640x480"), std::string::npos) << e.what();
  }
  EXPECT_THROW(association.extract({&features, cv::Mat(480, 640, CV_8UC1, cv::Scalar(0)), &camera}),
               std::invalid_argument);
  EXPECT_THROW(association.extract({&features, cv::Mat(), &camera}), std::invalid_argument);
  EXPECT_THROW(association.extract({nullptr, cv::Mat(480, 640, CV_16UC1), &camera}), std::invalid_argument);
  EXPECT_THROW(association.extract({&features, cv::Mat(480, 640, CV_16UC1), nullptr}), std::invalid_argument);
}

// A depth camera with its own focal length, offset from the colour camera, looking at the slanted plane
// z = 1.5 + 0.3 x (colour frame): the associated depth must be the plane's depth along each colour ray.
TEST(RgbdDepthAssociation, RegistersAnUnregisteredDepthCameraIntoTheColourImage) {
  RgbdCamera camera = makeCamera();  // colour: 525 px, distorted
  const Eigen::Vector3d t(0.025, 0.004, 0.0);
  camera.unregistered_depth =
      DepthSensor{PinholeCamera(640, 480, 585, 585, 320, 240), SE3(Eigen::Quaterniond::Identity(), t)};
  cv::Mat depth(480, 640, CV_32FC1);
  for (int v = 0; v < depth.rows; ++v)
    for (int u = 0; u < depth.cols; ++u) {
      const Eigen::Vector3d ray((u - 320) / 585.0, (v - 240) / 585.0, 1.0);
      // p_colour = s * ray + t on the plane: s * ray.z + t.z = 1.5 + 0.3 * (s * ray.x + t.x)
      const double s_ray = (1.5 + 0.3 * t.x() - t.z()) / (ray.z() - 0.3 * ray.x());
      depth.at<float>(v, u) = static_cast<float>(s_ray * ray.z());
    }
  // The colour camera sees wider than the depth camera: its left edge (u = 5) has no depth.
  const std::vector<Eigen::Vector2f> raw = {{320, 240}, {150, 100}, {500, 400}, {420, 60}, {5, 240}};
  const FeatureSet features = makeFeatures(camera.camera, raw);
  RgbdDepthAssociation association(RgbdDepthAssociation::Options{});
  const FeatureSet result = association.extract({&features, depth, &camera});
  for (std::size_t i = 0; i + 1 < raw.size(); ++i) {
    const Eigen::Vector2f& ideal = features.keypoints[i].undistorted;
    const double qx = (ideal.x() - 319.5) / 525.0;
    const double expected = 1.5 / (1.0 - 0.3 * qx);
    EXPECT_NEAR(result.depth[i], expected, 0.01) << "feature at " << raw[i].transpose();
    EXPECT_NEAR(result.right_u[i], ideal.x() - camera.bf() / result.depth[i], 1e-3);
  }
  EXPECT_EQ(result.depth.back(), -1.0f);
  // The same association again reuses its per-pixel rays and gives the same answer.
  EXPECT_EQ(association.extract({&features, depth, &camera}).depth, result.depth);
}

// A depth camera at the colour camera's centre (7-Scenes' case), rotated and with its own focal length: each
// keypoint maps straight to a depth pixel; the depth must still be the plane's along the colour ray.
TEST(RgbdDepthAssociation, MapsKeypointsIntoADepthCameraSharingTheColourCentre) {
  RgbdCamera camera = makeCamera();
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.03, Eigen::Vector3d::UnitY()));
  camera.unregistered_depth =
      DepthSensor{PinholeCamera(640, 480, 585, 585, 320, 240), SE3(q, Eigen::Vector3d::Zero())};
  cv::Mat depth(480, 640, CV_16UC1);
  for (int v = 0; v < depth.rows; ++v)
    for (int u = 0; u < depth.cols; ++u) {
      const Eigen::Vector3d ray_colour = q * Eigen::Vector3d((u - 320) / 585.0, (v - 240) / 585.0, 1.0);
      const double s_ray = 1.5 / (ray_colour.z() - 0.3 * ray_colour.x());  // plane z = 1.5 + 0.3 x
      depth.at<std::uint16_t>(v, u) = static_cast<std::uint16_t>(std::lround(s_ray * 1000.0));
    }
  camera.depth_scale = 1000.0;
  const std::vector<Eigen::Vector2f> raw = {{320, 240}, {150, 100}, {500, 400}, {420, 60}, {3, 240}};
  const FeatureSet features = makeFeatures(camera.camera, raw);
  const FeatureSet result =
      RgbdDepthAssociation(RgbdDepthAssociation::Options{}).extract({&features, depth, &camera});
  for (std::size_t i = 0; i + 1 < raw.size(); ++i) {
    const double qx = (features.keypoints[i].undistorted.x() - 319.5) / 525.0;
    EXPECT_NEAR(result.depth[i], 1.5 / (1.0 - 0.3 * qx), 0.01) << "feature at " << raw[i].transpose();
  }
  EXPECT_EQ(result.depth.back(), -1.0f);  // outside the narrower depth view
}

TEST(RgbdDepthAssociation, ParametersRejectBadValuesNamingTheKey) {
  for (const auto& [yaml, key] :
       std::vector<std::pair<std::string, std::string>>{{"{min_depth: 0}", "min_depth"},
                                                        {"{min_depth: -1}", "min_depth"},
                                                        {"{max_depth: 0.05}", "max_depth"},
                                                        {"{min_depth: 2, max_depth: 1}", "max_depth"},
                                                        {"{max_depth: .inf}", "max_depth"}}) {
    Parameters parameters(YAML::Load(yaml), "tracking.depth");
    try {
      RgbdDepthAssociation association(parameters);
      ADD_FAILURE() << yaml << " was accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("tracking.depth." + key), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(RgbdDepthAssociation(RgbdDepthAssociation::Options{.min_depth = -1}), ConfigError);
}

TEST(RgbdDepthAssociation, IsBuiltFromACompositionByName) {
  ComponentRegistry registry;
  RgbdDepthAssociation::registerWith(registry);
  auto composition = Composition::parse(R"(
tracking:
  depth: {component: rgbd_depth_association, params: {min_depth: 0.3, max_depth: 4}}
)");
  auto component = registry.create<FComponent<RgbdDepthInput>>(composition.slot("tracking", "depth"));
  auto* association = dynamic_cast<RgbdDepthAssociation*>(component.get());
  ASSERT_NE(association, nullptr);
  EXPECT_EQ(association->options().min_depth, 0.3);
  EXPECT_EQ(association->options().max_depth, 4.0);

  auto misspelt =
      Composition::parse("tracking:\n  depth: {component: rgbd_depth_association, params: {mx: 1}}\n");
  EXPECT_THROW(registry.create<FComponent<RgbdDepthInput>>(misspelt.slot("tracking", "depth")), ConfigError);
}

TEST(RgbdDepthAssociation, AssociatesAThousandFeaturesQuickly) {
  const RgbdCamera camera = makeCamera();
  cv::Mat depth(480, 640, CV_16UC1, cv::Scalar(12000));
  std::vector<Eigen::Vector2f> pixels;
  for (int i = 0; i < 1000; ++i)
    pixels.emplace_back(static_cast<float>((i * 37) % 640), static_cast<float>((i * 53) % 480));
  const FeatureSet features = makeFeatures(camera.camera, pixels);
  RgbdDepthAssociation association{RgbdDepthAssociation::Options{}};
  double best_ms = 1e9;
  for (int run = 0; run < 20; ++run) {
    const auto start = std::chrono::steady_clock::now();
    const FeatureSet result = association.extract({&features, depth, &camera});
    best_ms = std::min(
        best_ms, std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
    ASSERT_EQ(result.depth.size(), 1000u);
  }
  // Generous against a loaded machine; the bench figure is far lower.
  EXPECT_LT(best_ms, 0.5);
}

// The first frame of the shared 7-Scenes clip (Kinect v1: 16-bit millimetres, 0 = no return) with the
// project's ORB extractor, as the RGB-D tracker would see it.
TEST(RgbdDepthAssociation, GivesPlausibleDepthsOnThe7ScenesClip) {
  const std::filesystem::path root = std::filesystem::path(MODSLAM_SHARED_DATA_DIR) / "7scenes_tsdf1000";
  if (!std::filesystem::exists(root / "frame-000000.depth.png"))
    GTEST_SKIP() << "shared 7-Scenes clip not found at " << root << " (set MODSLAM_SHARED_DATA_DIR)";
  const cv::Mat grey = cv::imread((root / "frame-000000.color.jpg").string(), cv::IMREAD_GRAYSCALE);
  const cv::Mat depth = cv::imread((root / "frame-000000.depth.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(depth.type(), CV_16UC1);
  RgbdCamera camera;
  camera.camera = PinholeCamera(640, 480, 585.0, 585.0, 320.0, 240.0);
  camera.depth_scale = 1000.0;

  const FeatureSet features = OrbExtractor(OrbExtractorOptions{}).extract({grey, &camera.camera});
  RgbdDepthAssociation association{RgbdDepthAssociation::Options{}};
  const FeatureSet result = association.extract({&features, depth, &camera});
  std::vector<float> depths;
  for (const float d : result.depth)
    if (d > 0) depths.push_back(d);
  ASSERT_FALSE(depths.empty());
  std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
  const float median = depths[depths.size() / 2];
  const double fraction = static_cast<double>(depths.size()) / static_cast<double>(features.size());
  std::cout << "[ 7-scenes ] " << depths.size() << " of " << features.size() << " features with depth ("
            << 100.0 * fraction << "%), median " << median << " m\n";
  EXPECT_GE(fraction, 0.5);
  EXPECT_GT(median, 0.5f);
  EXPECT_LT(median, 4.0f);
}

}  // namespace
}  // namespace modslam
