// The config's `camera.calibration`, shared by the tools that open a dataset for a config: "dataset" (use
// what the dataset carries) or a calibration YAML path relative to the config file.
#pragma once

#include <filesystem>
#include <string>

#include "core/composition/composition.hpp"

namespace modslam {

// Empty when the dataset's own calibration applies.
inline std::filesystem::path calibrationFromConfig(Composition& composition,
                                                   const std::filesystem::path& config) {
  const YAML::Node camera = composition.raw("camera");
  if (!camera || !camera["calibration"]) return {};
  const auto value = camera["calibration"].as<std::string>();
  if (value == "dataset") return {};
  return config.parent_path() / value;
}

}  // namespace modslam
