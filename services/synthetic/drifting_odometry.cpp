#include "services/synthetic/drifting_odometry.hpp"

#include <cmath>
#include <random>

#include "services/synthetic/seed.hpp"

namespace modslam::synthetic {

std::vector<OdometryMeasurement> simulateDriftingOdometry(const Trajectory& ground_truth,
                                                          const OdometryDrift& drift) {
  std::vector<OdometryMeasurement> measurements;
  if (ground_truth.empty()) return measurements;
  std::mt19937_64 random(mixSeed(drift.seed, 0x0D0));
  std::normal_distribution<double> unit(0.0, 1.0);
  constexpr double kDegree = M_PI / 180.0;
  // A floor so that a camera standing still still has a (tiny) positive-definite step covariance.
  constexpr double kMinTranslationSigma = 1e-4, kMinRotationSigma = 1e-5;
  SE3 T_odom_camera;
  measurements.push_back({ground_truth.front().stamp, {T_odom_camera, Matrix6d::Identity(), false}});
  for (std::size_t k = 1; k < ground_truth.size(); ++k) {
    const SE3 step = ground_truth[k - 1].T_world_camera.inverse() * ground_truth[k].T_world_camera;
    const double distance = step.translation().norm();
    const double t_sigma = drift.translation_noise * distance + kMinTranslationSigma;
    const double r_sigma = drift.rotation_noise_deg_per_metre * kDegree * distance + kMinRotationSigma;
    Vector6d error;
    error.head<3>() = drift.scale_error * step.translation();
    error.tail<3>() = Eigen::Vector3d(0, drift.turn_deg_per_metre * kDegree * distance, 0);
    for (int i = 0; i < 3; ++i)
      error(i) += t_sigma * unit(random);
    for (int i = 3; i < 6; ++i)
      error(i) += r_sigma * unit(random);
    T_odom_camera = T_odom_camera * step * SE3::exp(error);
    // The step's error per axis: the systematic part a filter cannot know plus the noise.
    const double t_total = std::hypot(drift.scale_error * distance, t_sigma);
    const double r_total = std::hypot(drift.turn_deg_per_metre * kDegree * distance, r_sigma);
    Vector6d variances;
    variances << t_total * t_total, t_total * t_total, t_total * t_total, r_total * r_total,
        r_total * r_total, r_total * r_total;
    measurements.push_back({ground_truth[k].stamp, {T_odom_camera, variances.asDiagonal(), true}});
  }
  return measurements;
}

}  // namespace modslam::synthetic
