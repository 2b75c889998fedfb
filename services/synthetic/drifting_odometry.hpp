// A simulated external odometry (wheel odometry, a VIO) for a synthetic sequence: the ground truth's motion
// from frame to frame with a systematic drift (a scale error and a turn rate per metre, the way a
// mis-calibrated wheel radius or track width makes wheel odometry drift) and white noise, integrated from
// identity at the first frame. modslam_synth writes it as the sequence's odometry.txt, so that the
// RTAB-Map-style composition's external_odometry estimator has a source whose drift loop closure must fix.
// Each measurement's covariance is that of its own step (systematic and random error together, per axis),
// as RTAB-Map's odometry reports the uncertainty of each registration. Reproducible from the seed.
#pragma once

#include <cstdint>
#include <vector>

#include "core/geometry/trajectory.hpp"
#include "core/sensor/odometry_stream.hpp"

namespace modslam::synthetic {

struct OdometryDrift {
  double scale_error = 0.005;       // travelled distance over-reported by this fraction
  double turn_deg_per_metre = 0.5;  // a turn about the camera's y axis (down: yaw for a level camera)
  double translation_noise = 0.01;  // white noise, standard deviation as a fraction of each step
  double rotation_noise_deg_per_metre = 0.5;
  std::uint64_t seed = 1;
};

// One measurement per ground-truth pose (camera as calibrated), T_odom_camera(0) = identity.
std::vector<OdometryMeasurement> simulateDriftingOdometry(const Trajectory& ground_truth,
                                                          const OdometryDrift& drift);

}  // namespace modslam::synthetic
