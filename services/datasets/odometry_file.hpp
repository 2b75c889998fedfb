// A recorded external odometry (wheel odometry, a VIO) as a text file beside a dataset: `odometry.txt` in
// the dataset folder, or any file modslam_run --odometry names. One measurement per line, TUM trajectory
// order, optionally followed by its covariance:
//
//   stamp tx ty tz qx qy qz qw [c00 c01 ... c55]
//
// the pose of the camera (as calibrated) in the odometry frame, and 36 numbers: the row-major 6x6
// covariance over the tangent [rho, phi] of a right perturbation (as on the Odometry topic). Without them
// the covariance is unknown. Stamps increase line by line; '#' starts a comment. modslam_synth writes one.
#pragma once

#include <filesystem>
#include <vector>

#include "core/sensor/odometry_stream.hpp"

namespace modslam {

// Throws DatasetError "path:line: ..." for a malformed line (field count, a number, a zero quaternion, a
// covariance that is not symmetric positive semi-definite) or a stamp that does not increase.
std::vector<OdometryMeasurement> readOdometryFile(const std::filesystem::path& path);
// Writes with the covariance of the measurements that know theirs.
void writeOdometryFile(const std::vector<OdometryMeasurement>& measurements,
                       const std::filesystem::path& path);

}  // namespace modslam
