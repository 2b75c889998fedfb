// Timestamped camera poses and the TUM trajectory file format ("timestamp tx ty tz qx qy qz qw",
// camera-to-world, quaternion w last) used for ground truth, estimates and evaluation.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <vector>

#include "core/geometry/se3.hpp"

namespace modslam {

struct StampedPose {
  double stamp = 0;
  SE3 T_world_camera;
};

using Trajectory = std::vector<StampedPose>;

class TrajectoryFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Reads a TUM trajectory; '#' comments and blank lines are skipped; commas are accepted as separators.
// A malformed line throws TrajectoryFileError naming the file and line number.
Trajectory readTumTrajectory(const std::filesystem::path& path);
void writeTumTrajectory(const Trajectory& trajectory, const std::filesystem::path& path);

// Sum of the distances between consecutive positions.
double pathLength(const Trajectory& trajectory);

}  // namespace modslam
