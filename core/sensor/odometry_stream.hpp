// An external odometry source's measurements (wheel odometry, a VIO, a dataset's odometry file) as a stream
// the frames are matched to by stamp. A producer (the daemon's DDS listener, or an offline runner that loads
// a whole file) adds measurements; the X component `external_odometry` looks up the pose at a frame's stamp.
//
// A lookup interpolates between the two measurements around the stamp (SE3: the relative motion's
// logarithm, scaled), as a tf lookup does; a stamp before the first or after the last measurement takes the
// nearest one when it is close enough, otherwise no pose and why. While the stream is open and no
// measurement at or after the stamp has arrived yet, a lookup may wait for one (a live odometry source runs
// a little behind the camera); close() says no more will come. Thread-safe: one or more producers, any
// number of readers.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "core/geometry/se3.hpp"

namespace modslam {

// The pose of the camera (as calibrated) in the odometry source's frame, at `stamp` (sensor time, s).
struct OdometryMeasurement {
  double stamp = 0;
  PoseWithCovariance T_odom_camera;
};

class OdometryStream {
 public:
  // Keeps the newest `capacity` measurements (at 100 Hz the default holds ten minutes).
  explicit OdometryStream(std::size_t capacity = 60000);

  // False (counted) for a non-finite stamp or pose, or a stamp not after the newest measurement's.
  bool add(const OdometryMeasurement& measurement);
  void add(const std::vector<OdometryMeasurement>& measurements);
  // A source that starts again from earlier stamps: when `stamp` is more than `gap_s` before the newest
  // measurement, drops every measurement and returns true.
  bool restartIfBefore(double stamp, double gap_s);
  // No more measurements: lookups stop waiting.
  void close();

  struct Lookup {
    std::optional<PoseWithCovariance> T_odom_camera;
    std::string failure_reason;  // when there is no pose: how far the nearest measurement is
  };
  // The pose at `stamp`: interpolated when measurements on both sides are within max_gap_s of it, else the
  // nearest one within max_gap_s (held: its pose and covariance). Waits up to `wait` for a measurement at or
  // after `stamp` while the stream is open. The covariance is the nearer measurement's.
  Lookup at(double stamp, double max_gap_s, std::chrono::milliseconds wait) const;

  // The measurements with stamps in (after, up_to], oldest first: the steps of a stretch of motion.
  std::vector<OdometryMeasurement> between(double after, double up_to) const;

  std::uint64_t accepted() const;
  std::uint64_t rejected() const;
  std::size_t size() const;

 private:
  const std::size_t capacity_;
  mutable std::mutex mutex_;
  mutable std::condition_variable arrived_;
  std::deque<OdometryMeasurement> measurements_;  // increasing stamps
  bool closed_ = false;
  std::uint64_t accepted_ = 0, rejected_ = 0;
};

}  // namespace modslam
