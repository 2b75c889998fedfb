// Landmark L: a feature that has been given a position in the world frame (a map point).
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/entities/ids.hpp"

namespace modslam {

struct Landmark {
  LandmarkId id;
  Eigen::Vector3d position_world = Eigen::Vector3d::Zero();
  cv::Mat descriptor;  // representative descriptor (one row), of the FeatureSet kind that created it
  Eigen::Vector3d mean_viewing_direction = Eigen::Vector3d::UnitZ();
  // Scale-invariance range: distances at which the landmark can be re-detected by the pyramid.
  double min_distance = 0;
  double max_distance = 0;
  SampleId reference_sample;  // the sample whose observation defines the descriptor and scale
  // Observation statistics: times predicted visible by tracking vs times actually matched.
  std::uint32_t visible_count = 1;
  std::uint32_t found_count = 1;

  double foundRatio() const { return visible_count == 0 ? 0.0 : double(found_count) / visible_count; }
};

}  // namespace modslam
