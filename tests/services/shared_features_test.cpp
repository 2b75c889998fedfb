// The F slots (and the C2 matcher and X pose optimiser) of both frame-rate groups come from the one
// `features` section: the ORB-SLAM2-style tracking group and the RTAB-Map-style odometry group build the
// components it names, so a camera config's override of it changes both compositions, and a shared slot left
// in a group's own section (where it was before the block was shared) is refused with where it belongs.
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "components/features/brisk_extractor.hpp"
#include "components/features/orb_descriptor.hpp"
#include "services/odometry/odometry_group.hpp"
#include "services/tracking/tracker.hpp"

namespace modslam {
namespace {

const std::filesystem::path kConfigs = std::filesystem::path(MODSLAM_SOURCE_DIR) / "bringup/config";
const CameraCalibration kRgbd = RgbdCamera(PinholeCamera(640, 480, 585.0, 585.0, 320.0, 240.0));

DescriptorKind trackingDescriptors(const std::string& config) {
  Composition composition = Composition::load(kConfigs / config);
  return *TrackingSlots::fromComposition(composition, builtinComponents(), kRgbd)
              .features.extractor->producedDescriptors();
}

DescriptorKind odometryDescriptors(const std::string& config) {
  Composition composition = Composition::load(kConfigs / config);
  return *OdometrySlots::fromComposition(composition, builtinComponents(), kRgbd)
              .features.extractor->producedDescriptors();
}

TEST(SharedFeatures, BothGroupsBuildTheExtractorTheSharedBlockNames) {
  EXPECT_EQ(trackingDescriptors("7scenes.yaml"), kOrbDescriptorKind);
  EXPECT_EQ(odometryDescriptors("7scenes_rtabmap.yaml"), kOrbDescriptorKind);
  // One override file, bringup/compositions/features_brisk.yaml, listed by either composition's config.
  EXPECT_EQ(trackingDescriptors("7scenes_brisk.yaml"), kBriskDescriptorKind);
  EXPECT_EQ(odometryDescriptors("7scenes_rtabmap_brisk.yaml"), kBriskDescriptorKind);
}

std::string refusal(const std::string& group, const std::string& slot) {
  const std::string yaml =
      "features:\n"
      "  extractor: {component: orb_extractor}\n"
      "  rgbd_depth: {component: rgbd_depth_association}\n"
      "  matcher: {component: projection_matcher}\n"
      "  pose: {component: ceres_pose_optimizer}\n" +
      group + ":\n  " + slot + ": {component: projection_matcher}\n";
  Composition composition = Composition::parse(yaml, "old.yaml");
  try {
    if (group == "tracking")
      TrackingSlots::fromComposition(composition, builtinComponents(), kRgbd);
    else
      OdometrySlots::fromComposition(composition, builtinComponents(), kRgbd);
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << group << "." << slot << " was accepted";
  return {};
}

TEST(SharedFeatures, ASharedSlotInAGroupsOwnSectionIsRefusedNamingWhereItBelongs) {
  for (const char* group : {"tracking", "odometry"}) {
    for (const char* slot : {"extractor", "rgbd_depth", "stereo_depth", "matcher", "pose"}) {
      const std::string message = refusal(group, slot);
      EXPECT_NE(message.find("old.yaml: " + std::string(group) + "." + slot), std::string::npos) << message;
      EXPECT_NE(message.find("features." + std::string(slot)), std::string::npos) << message;
    }
  }
}

}  // namespace
}  // namespace modslam
