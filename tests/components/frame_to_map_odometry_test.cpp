// frame_to_map_odometry with the real shared components (orb_extractor or brisk_extractor,
// rgbd_depth_association, projection_matcher, ceres_pose_optimizer), all made through the catalogue, on a
// ray-cast textured room seen along a known trajectory: the drift over 60 frames, BRISK's 512-bit
// descriptors, a black frame (lost, then re-initialised at the last valid pose), a frame without depth
// before the start, the bounded local map and the parameter and descriptor checks.
#include "components/odometry/frame_to_map_odometry.hpp"

#include <cmath>
#include <iostream>
#include <memory>
#include <string>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "components/component_catalogue.hpp"
#include "components/features/feature_inputs.hpp"
#include "core/composition/component_registry.hpp"
#include "tests/support/textured_box.hpp"
#include "tests/support/wide_descriptors.hpp"

namespace modslam {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kFrameRate = 30.0;

// A sweep through the room: about 1.5 cm and 0.6 degrees per frame, turning left and right while moving
// forward and sideways, so that the local map has to take new keyframes.
SE3 truePose(int k) {
  const double s = k;
  const Eigen::Vector3d position(0.25 * std::sin(0.05 * s), 0.05 * std::sin(0.08 * s), -1.0 + 0.008 * s);
  const Eigen::Vector3d rotation(0.05 * std::sin(0.07 * s), 0.25 * std::sin(0.04 * s),
                                 0.03 * std::sin(0.05 * s));
  return SE3(so3Exp(rotation), position);
}

// The true pose in the odometry frame, which is the first frame's camera frame.
SE3 trueOdometryPose(int k) {
  return truePose(0).inverse() * truePose(k);
}

SlotConfig slot(const std::string& name, const std::string& component, const std::string& parameters) {
  return SlotConfig{name, component, Parameters(YAML::Load(parameters), name)};
}

// The odometry and the shared components it runs with, as a composition makes them.
struct Odometry {
  explicit Odometry(const std::string& extractor_name, const std::string& parameters = "{}")
      : extractor(builtinComponents().create<FComponent<ImageFeatureInput>>(
            slot("features.extractor", extractor_name, "{}"))),
        depth(builtinComponents().create<FComponent<RgbdDepthInput>>(
            slot("features.rgbd_depth", "rgbd_depth_association", "{}"))),
        matcher(builtinComponents().create<CComponent<ProjectionMatchInput, C2FeatureLandmark>>(
            slot("features.matcher", "projection_matcher", "{}"))),
        pose(builtinComponents().create<XComponent<PoseOptimizationInput>>(
            slot("features.pose", "ceres_pose_optimizer", "{}"))),
        odometry(builtinComponents().create<OdometryComponent>(
            slot("odometry.odometry", "frame_to_map_odometry", parameters))),
        frame_to_map(dynamic_cast<FrameToMapOdometry*>(odometry.get())) {}

  SamplePoseEstimate track(const RgbdFrame& frame) {
    const FeatureSet features = extractor->extract({frame.color, &camera.camera});
    last_features = depth->extract({&features, frame.depth, &camera});
    const SensorFrame sensor = frame;
    OdometryInput input;
    input.frame = &sensor;
    input.features = &last_features;
    input.camera = camera.camera;
    input.bf = camera.bf();
    input.stamp = frame.stamp;
    input.matcher = matcher.get();
    input.pose_optimiser = pose.get();
    input.rgbd_camera = &camera;
    return odometry->estimate(input);
  }

  RgbdCamera camera = testing::boxRgbdCamera();
  std::shared_ptr<FComponent<ImageFeatureInput>> extractor;
  std::shared_ptr<FComponent<RgbdDepthInput>> depth;
  std::shared_ptr<CComponent<ProjectionMatchInput, C2FeatureLandmark>> matcher;
  std::shared_ptr<XComponent<PoseOptimizationInput>> pose;
  std::shared_ptr<OdometryComponent> odometry;
  FrameToMapOdometry* frame_to_map;
  FeatureSet last_features;
};

const testing::TexturedBox& room() {
  static const testing::TexturedBox box;
  return box;
}

RgbdFrame frameAt(int k) {
  return room().render(testing::boxRgbdCamera(), truePose(k), k / kFrameRate, std::uint64_t(100 + k));
}

struct Drift {
  double translation_m = 0;
  double rotation_deg = 0;
};

Drift driftOf(const SE3& estimated, const SE3& truth) {
  const SE3 error = truth.inverse() * estimated;
  return {error.translation().norm(), error.rotationAngle() * 180.0 / kPi};
}

// Tracks frames 0..59 and returns the worst drift against the true odometry poses.
Drift trackTheSweep(Odometry& odometry) {
  Drift worst;
  std::size_t most_points = 0, most_keyframes = 0;
  for (int k = 0; k < 60; ++k) {
    const SamplePoseEstimate estimate = odometry.track(frameAt(k));
    EXPECT_TRUE(estimate.valid) << "frame " << k << ": " << estimate.failure_reason;
    if (!estimate.valid) continue;
    EXPECT_EQ(estimate.inlier_mask.size(), odometry.last_features.size());
    const Drift drift = driftOf(estimate.T_world_camera.pose, trueOdometryPose(k));
    worst.translation_m = std::max(worst.translation_m, drift.translation_m);
    worst.rotation_deg = std::max(worst.rotation_deg, drift.rotation_deg);
    most_points = std::max(most_points, odometry.frame_to_map->localMapSize());
    most_keyframes = std::max(most_keyframes, odometry.frame_to_map->localKeyframes());
    if (k > 0) {
      EXPECT_TRUE(estimate.T_world_camera.covariance_known) << "frame " << k;
      EXPECT_GE(estimate.inliers, 20u) << "frame " << k;
    }
  }
  const auto& options = odometry.frame_to_map->options();
  EXPECT_LE(most_points, std::size_t(options.max_points));
  EXPECT_LE(most_keyframes, std::size_t(options.local_keyframes));
  EXPECT_GE(most_keyframes, 2u) << "the sweep should need new keyframes";
  std::cout << "[ drift ] worst over 60 frames: " << worst.translation_m * 100 << " cm, "
            << worst.rotation_deg << " deg; local map up to " << most_points << " points, " << most_keyframes
            << " keyframes\n";
  return worst;
}

TEST(FrameToMapOdometry, TracksASweepWithOrbWithLittleDrift) {
  Odometry odometry("orb_extractor");
  ASSERT_NE(odometry.frame_to_map, nullptr);
  EXPECT_EQ(odometry.odometry->descriptorRefusal(*odometry.extractor->producedDescriptors()), "");
  const SamplePoseEstimate first = odometry.track(frameAt(0));
  ASSERT_TRUE(first.valid) << first.failure_reason;
  EXPECT_TRUE(first.T_world_camera.pose.translation().isZero());
  EXPECT_EQ(first.T_world_camera.pose.rotationAngle(), 0.0);
  EXPECT_FALSE(first.T_world_camera.covariance_known);  // it defines the odometry frame

  Odometry fresh("orb_extractor");
  const Drift drift = trackTheSweep(fresh);
  EXPECT_LT(drift.translation_m, 0.01);
  EXPECT_LT(drift.rotation_deg, 1.0);
}

// BRISK's 512-bit descriptors through the same components: nothing may assume ORB's 32 bytes.
TEST(FrameToMapOdometry, TracksASweepWithBriskDescriptors) {
  Odometry odometry("brisk_extractor");
  ASSERT_NE(odometry.frame_to_map, nullptr);
  ASSERT_EQ(odometry.extractor->producedDescriptors()->bytes(), 64);
  EXPECT_EQ(odometry.odometry->descriptorRefusal(*odometry.extractor->producedDescriptors()), "");
  const Drift drift = trackTheSweep(odometry);
  EXPECT_LT(drift.translation_m, 0.01);
  EXPECT_LT(drift.rotation_deg, 1.0);
}

// A black frame loses the odometry; the next frame starts a new local map at the last valid pose, marked
// by the reset variance, and the motion from there on is tracked as before.
TEST(FrameToMapOdometry, ReportsLostOnABlackFrameAndReinitialisesAtTheLastValidPose) {
  Odometry odometry("orb_extractor");
  SE3 last_valid;
  for (int k = 0; k < 20; ++k) {
    const SamplePoseEstimate estimate = odometry.track(frameAt(k));
    ASSERT_TRUE(estimate.valid) << "frame " << k << ": " << estimate.failure_reason;
    last_valid = estimate.T_world_camera.pose;
  }
  RgbdFrame black = frameAt(20);
  black.color.setTo(cv::Scalar::all(0));
  const SamplePoseEstimate lost = odometry.track(black);
  EXPECT_FALSE(lost.valid);
  EXPECT_EQ(lost.failure_reason, "odometry lost: 0 inliers");

  const SamplePoseEstimate restart = odometry.track(frameAt(21));
  ASSERT_TRUE(restart.valid) << restart.failure_reason;
  const SE3 jump = last_valid.inverse() * restart.T_world_camera.pose;
  EXPECT_LT(jump.translation().norm(), 1e-12);
  EXPECT_LT(jump.rotationAngle(), 1e-12);
  ASSERT_TRUE(restart.T_world_camera.covariance_known);
  EXPECT_EQ(restart.T_world_camera.covariance, Matrix6d::Identity() * FrameToMapOdometry::kResetVariance);
  EXPECT_GE(restart.inliers, 100u);  // the features the new map was made from

  SamplePoseEstimate estimate;
  for (int k = 22; k < 40; ++k) {
    estimate = odometry.track(frameAt(k));
    ASSERT_TRUE(estimate.valid) << "frame " << k << ": " << estimate.failure_reason;
    EXPECT_LT(estimate.T_world_camera.covariance.diagonal().maxCoeff(), 1.0) << "frame " << k;
  }
  // The loss cost the motion of frames 20 and 21; everything after is measured again.
  const Drift drift = driftOf(restart.T_world_camera.pose.inverse() * estimate.T_world_camera.pose,
                              truePose(21).inverse() * truePose(39));
  std::cout << "[ drift ] frames 21-39 after the re-initialisation: " << drift.translation_m * 100 << " cm, "
            << drift.rotation_deg << " deg\n";
  EXPECT_LT(drift.translation_m, 0.01);
  EXPECT_LT(drift.rotation_deg, 1.0);
}

// A jolt: the camera moves ten frames' worth in one frame time, so the constant-velocity prediction is
// some 40 pixels off. The default 7-pixel search alone loses the frame; widened 8 times it finds it.
TEST(FrameToMapOdometry, WidensTheSearchAfterAJolt) {
  for (const bool widen : {false, true}) {
    SCOPED_TRACE(widen ? "widened" : "not widened");
    Odometry odometry("orb_extractor", widen ? "{wide_search_factor: 8}" : "{wide_search_factor: 1}");
    for (int k = 0; k <= 10; ++k)
      ASSERT_TRUE(odometry.track(frameAt(k)).valid) << "frame " << k;
    const SamplePoseEstimate jolt =
        odometry.track(room().render(odometry.camera, truePose(20), 11 / kFrameRate, 200));
    ASSERT_EQ(jolt.valid, widen) << jolt.failure_reason;
    if (!widen) {
      EXPECT_EQ(jolt.failure_reason.rfind("odometry lost: ", 0), 0u) << jolt.failure_reason;
      std::cout << "[ jolt ] " << jolt.failure_reason << "\n";
      continue;
    }
    const Drift drift = driftOf(jolt.T_world_camera.pose, trueOdometryPose(20));
    EXPECT_LT(drift.translation_m, 0.01);
    EXPECT_LT(drift.rotation_deg, 1.0);
  }
}

TEST(FrameToMapOdometry, WaitsForAFrameWithDepthToStart) {
  Odometry odometry("orb_extractor");
  RgbdFrame no_depth = frameAt(0);
  no_depth.depth.setTo(cv::Scalar::all(0));
  const SamplePoseEstimate waiting = odometry.track(no_depth);
  EXPECT_FALSE(waiting.valid);
  EXPECT_EQ(waiting.failure_reason, "odometry not initialised: 0 features with depth");
  const SamplePoseEstimate started = odometry.track(frameAt(1));
  ASSERT_TRUE(started.valid) << started.failure_reason;
  EXPECT_TRUE(started.T_world_camera.pose.translation().isZero());  // frame 1 defines the odometry frame
  const SamplePoseEstimate next = odometry.track(frameAt(2));
  ASSERT_TRUE(next.valid) << next.failure_reason;
  const Drift drift = driftOf(next.T_world_camera.pose, truePose(1).inverse() * truePose(2));
  EXPECT_LT(drift.translation_m, 0.005);
  EXPECT_LT(drift.rotation_deg, 0.5);
}

TEST(FrameToMapOdometry, RefusesNonBinaryDescriptorsAndChecksItsParameters) {
  const FrameToMapOdometry odometry(FrameToMapOdometry::Options{});
  EXPECT_FALSE(odometry.descriptorRefusal(DescriptorKind{}).empty());
  EXPECT_EQ(odometry.descriptorRefusal(testing::kBinary486), "");
  EXPECT_EQ(odometry.descriptorRefusal(testing::kBinary512), "");

  const auto made = builtinComponents().create<OdometryComponent>(
      slot("odometry.odometry", "frame_to_map_odometry", "{local_keyframes: 3, max_points: 500}"));
  const auto* configured = dynamic_cast<const FrameToMapOdometry*>(made.get());
  ASSERT_NE(configured, nullptr);
  EXPECT_EQ(configured->options().local_keyframes, 3);
  EXPECT_EQ(configured->options().max_points, 500);
  try {
    builtinComponents().create<OdometryComponent>(
        slot("odometry.odometry", "frame_to_map_odometry", "{keyframe_inlier_fraction: 1.5}"));
    FAIL() << "keyframe_inlier_fraction 1.5 was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("odometry.odometry.keyframe_inlier_fraction"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(builtinComponents().create<OdometryComponent>(
                   slot("odometry.odometry", "frame_to_map_odometry", "{max_point: 10}")),
               ConfigError);
  FrameToMapOdometry::Options bad;
  bad.min_inliers = 2;
  EXPECT_THROW(FrameToMapOdometry{bad}, ConfigError);
}

// The local map keeps the kind it started with: a frame of another kind is a broken contract, not a loss.
TEST(FrameToMapOdometry, RejectsFeaturesOfAnotherKindThanTheMap) {
  Odometry odometry("orb_extractor");
  ASSERT_TRUE(odometry.track(frameAt(0)).valid);
  const RgbdFrame frame = frameAt(1);
  const FeatureSet orb = odometry.extractor->extract({frame.color, &odometry.camera.camera});
  FeatureSet wide = odometry.depth->extract({&orb, frame.depth, &odometry.camera});
  testing::widenDescriptors(wide, testing::kBinary512);
  const SensorFrame sensor = frame;
  OdometryInput input;
  input.frame = &sensor;
  input.features = &wide;
  input.camera = odometry.camera.camera;
  input.bf = odometry.camera.bf();
  input.stamp = frame.stamp;
  input.matcher = odometry.matcher.get();
  input.pose_optimiser = odometry.pose.get();
  EXPECT_THROW(odometry.odometry->estimate(input), std::invalid_argument);
  input.matcher = nullptr;
  EXPECT_THROW(odometry.odometry->estimate(input), std::invalid_argument);
}

}  // namespace
}  // namespace modslam
