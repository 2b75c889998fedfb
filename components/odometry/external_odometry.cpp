#include "components/odometry/external_odometry.hpp"

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/composition/component_registry.hpp"

namespace modslam {
namespace {

constexpr const char* kName = "external_odometry";

template <class KeyPath>
void validate(const ExternalOdometry::Options& o, KeyPath key) {
  if (!(o.max_stamp_gap_s > 0)) throw ConfigError(key("max_stamp_gap_s") + ": must be positive (seconds)");
  if (o.wait.count() < 0) throw ConfigError(key("wait_ms") + ": must not be negative");
  if (!(o.translation_sigma_m > 0)) throw ConfigError(key("translation_sigma_m") + ": must be positive (m)");
  if (!(o.rotation_sigma_deg > 0)) throw ConfigError(key("rotation_sigma_deg") + ": must be positive");
}

ExternalOdometry::Options readOptions(Parameters& p) {
  ExternalOdometry::Options o;
  o.max_stamp_gap_s = p.get<double>("max_stamp_gap_s", o.max_stamp_gap_s);
  o.wait = std::chrono::milliseconds(p.get<int>("wait_ms", static_cast<int>(o.wait.count())));
  o.translation_sigma_m = p.get<double>("translation_sigma_m", o.translation_sigma_m);
  o.rotation_sigma_deg = p.get<double>("rotation_sigma_deg", o.rotation_sigma_deg);
  validate(o, [&](const std::string& key) { return p.keyPath(key); });
  return o;
}

}  // namespace

ExternalOdometry::ExternalOdometry(const Options& options) : options_(options) {
  validate(options_, [](const std::string& key) { return std::string(kName) + "." + key; });
}

ExternalOdometry::ExternalOdometry(Parameters& parameters) : ExternalOdometry(readOptions(parameters)) {}

SamplePoseEstimate ExternalOdometry::estimate(const OdometryInput& in) {
  if (!in.external_odometry)
    throw std::invalid_argument(std::string(kName) +
                                ": the run has no external odometry (modslam_run --odometry FILE, or "
                                "modslamd's external odometry topic)");
  SamplePoseEstimate out;
  const OdometryStream::Lookup lookup =
      in.external_odometry->at(in.stamp, options_.max_stamp_gap_s, options_.wait);
  if (!lookup.T_odom_camera) {
    out.failure_reason = lookup.failure_reason;
    return out;
  }
  const PoseWithCovariance& calibrated = *lookup.T_odom_camera;
  const double t = options_.translation_sigma_m, r = options_.rotation_sigma_deg * M_PI / 180.0;
  Vector6d default_variances;
  default_variances << t * t, t * t, t * t, r * r, r * r, r * r;
  const auto stepCovariance = [&](const PoseWithCovariance& step) -> Matrix6d {
    return step.covariance_known ? step.covariance : Matrix6d(default_variances.asDiagonal());
  };
  // Each measurement's covariance is that of its own step. Since the previous location the steps add up,
  // each moved to the current camera: perturbing step m's end, T_m exp(d) T_mk = T_k exp(Ad(T_k^-1 T_m) d).
  std::vector<OdometryMeasurement> steps;
  if (in.previous_location_stamp)
    steps = in.external_odometry->between(*in.previous_location_stamp, in.stamp);
  Matrix6d covariance = Matrix6d::Zero();
  bool known = true;
  for (const OdometryMeasurement& step : steps) {
    const Matrix6d adjoint = (calibrated.pose.inverse() * step.T_odom_camera.pose).adjoint();
    covariance += adjoint * stepCovariance(step.T_odom_camera) * adjoint.transpose();
    known = known && step.T_odom_camera.covariance_known;
  }
  if (steps.empty()) {  // no whole step since the previous location (or none yet): the nearest one's
    covariance = stepCovariance(calibrated);
    known = calibrated.covariance_known;
  }
  out.valid = true;
  out.T_world_camera.pose = calibrated.pose * in.T_calibrated_tracked;
  out.T_world_camera.covariance_known = known;
  // T exp(d) T_ct = T T_ct exp(Ad(T_ct^-1) d): the same uncertainty seen from the tracked camera.
  const Matrix6d to_tracked = in.T_calibrated_tracked.inverse().adjoint();
  out.T_world_camera.covariance = to_tracked * covariance * to_tracked.transpose();
  return out;
}

void ExternalOdometry::registerWith(ComponentRegistry& registry) {
  registry.add<OdometryComponent, ExternalOdometry>(
      kName, "X odometry: an external source's pose and covariance (wheel odometry, VIO), matched by stamp");
}

}  // namespace modslam
