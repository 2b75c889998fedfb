#include "core/sensor/odometry_stream.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace modslam {
namespace {

bool finite(const OdometryMeasurement& m) {
  const PoseWithCovariance& p = m.T_odom_camera;
  return std::isfinite(m.stamp) && p.pose.translation().allFinite() &&
         p.pose.rotation().coeffs().allFinite() && (!p.covariance_known || p.covariance.allFinite());
}

SE3 interpolate(const SE3& a, const SE3& b, double s) {
  return a * SE3::exp(s * (a.inverse() * b).log());
}

std::string milliseconds(double seconds) {
  std::ostringstream text;
  text.precision(3);
  text << seconds * 1e3 << " ms";
  return text.str();
}

}  // namespace

OdometryStream::OdometryStream(std::size_t capacity) : capacity_(std::max<std::size_t>(capacity, 2)) {}

bool OdometryStream::add(const OdometryMeasurement& measurement) {
  {
    std::lock_guard lock(mutex_);
    if (!finite(measurement) || (!measurements_.empty() && measurement.stamp <= measurements_.back().stamp)) {
      ++rejected_;
      return false;
    }
    measurements_.push_back(measurement);
    if (measurements_.size() > capacity_) measurements_.pop_front();
    ++accepted_;
  }
  arrived_.notify_all();
  return true;
}

void OdometryStream::add(const std::vector<OdometryMeasurement>& measurements) {
  for (const OdometryMeasurement& m : measurements)
    add(m);
}

bool OdometryStream::restartIfBefore(double stamp, double gap_s) {
  std::lock_guard lock(mutex_);
  if (measurements_.empty() || !(stamp < measurements_.back().stamp - gap_s)) return false;
  measurements_.clear();
  return true;
}

void OdometryStream::close() {
  {
    std::lock_guard lock(mutex_);
    closed_ = true;
  }
  arrived_.notify_all();
}

OdometryStream::Lookup OdometryStream::at(double stamp, double max_gap_s,
                                          std::chrono::milliseconds wait) const {
  std::unique_lock lock(mutex_);
  arrived_.wait_for(
      lock, wait, [&] { return closed_ || (!measurements_.empty() && measurements_.back().stamp >= stamp); });
  Lookup lookup;
  if (measurements_.empty()) {
    lookup.failure_reason = "no external odometry received";
    return lookup;
  }
  const auto after = std::lower_bound(measurements_.begin(), measurements_.end(), stamp,
                                      [](const OdometryMeasurement& m, double t) { return m.stamp < t; });
  const OdometryMeasurement* next = after != measurements_.end() ? &*after : nullptr;
  const OdometryMeasurement* previous = after != measurements_.begin() ? &*std::prev(after) : nullptr;
  const double to_next = next ? next->stamp - stamp : INFINITY;
  const double from_previous = previous ? stamp - previous->stamp : INFINITY;
  if (to_next <= max_gap_s && from_previous <= max_gap_s) {
    const double s = from_previous / (from_previous + to_next);
    lookup.T_odom_camera = (s < 0.5 ? previous : next)->T_odom_camera;
    lookup.T_odom_camera->pose = interpolate(previous->T_odom_camera.pose, next->T_odom_camera.pose, s);
  } else if (std::min(to_next, from_previous) <= max_gap_s) {
    lookup.T_odom_camera = (to_next < from_previous ? next : previous)->T_odom_camera;
  } else {
    lookup.failure_reason = "no external odometry within " + milliseconds(max_gap_s) +
                            " of the frame (nearest " + milliseconds(std::min(to_next, from_previous)) +
                            " away)";
  }
  return lookup;
}

std::vector<OdometryMeasurement> OdometryStream::between(double after, double up_to) const {
  std::lock_guard lock(mutex_);
  const auto first = std::upper_bound(measurements_.begin(), measurements_.end(), after,
                                      [](double t, const OdometryMeasurement& m) { return t < m.stamp; });
  std::vector<OdometryMeasurement> stretch;
  for (auto it = first; it != measurements_.end() && it->stamp <= up_to; ++it)
    stretch.push_back(*it);
  return stretch;
}

std::uint64_t OdometryStream::accepted() const {
  std::lock_guard lock(mutex_);
  return accepted_;
}

std::uint64_t OdometryStream::rejected() const {
  std::lock_guard lock(mutex_);
  return rejected_;
}

std::size_t OdometryStream::size() const {
  std::lock_guard lock(mutex_);
  return measurements_.size();
}

}  // namespace modslam
