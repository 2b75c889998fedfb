// A composition whose odometry estimator is external_odometry needs a source: built without one it is a
// ConfigError saying where a source comes from, not a run whose every frame is LOST.
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "services/pipeline/slam_system.hpp"

namespace modslam {
namespace {

const std::filesystem::path kConfig = std::filesystem::path(MODSLAM_SOURCE_DIR) /
                                      "bringup/config/synthetic_rgbd_rtabmap_external_odometry.yaml";
const CameraCalibration kRgbd = RgbdCamera(PinholeCamera(640, 480, 585.0, 585.0, 320.0, 240.0));

TEST(ExternalOdometrySource, TheEstimatorWithoutASourceIsAConfigError) {
  Composition composition = Composition::load(kConfig);
  composition.raw("camera");
  PipelineOverrides overrides;
  overrides.sequential = true;
  try {
    makeSlamSystem(composition, builtinComponents(), kRgbd, overrides);
    ADD_FAILURE() << "built without a source";
  } catch (const ConfigError& e) {
    EXPECT_NE(
        std::string(e.what()).find("external_odometry needs an odometry source: modslam_run --odometry"),
        std::string::npos)
        << e.what();
  }
  Composition with_source = Composition::load(kConfig);
  with_source.raw("camera");
  overrides.external_odometry = std::make_shared<OdometryStream>();
  EXPECT_NO_THROW(makeSlamSystem(with_source, builtinComponents(), kRgbd, overrides));
}

}  // namespace
}  // namespace modslam
