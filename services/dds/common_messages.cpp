#include "services/dds/common_messages.hpp"

#include <cmath>

namespace modslam::dds {

msg::Time toTimeMessage(double seconds) {
  const auto total = static_cast<std::int64_t>(std::llround(seconds * 1e9));
  std::int64_t sec = total / 1'000'000'000;
  std::int64_t nanosec = total % 1'000'000'000;
  if (nanosec < 0) nanosec += 1'000'000'000, --sec;
  msg::Time t;
  t.sec(static_cast<std::int32_t>(sec));
  t.nanosec(static_cast<std::uint32_t>(nanosec));
  return t;
}

double toSeconds(const msg::Time& time) {
  return double(time.sec()) + double(time.nanosec()) * 1e-9;
}

msg::Transform toMessage(const SE3& pose) {
  msg::Transform t;
  t.translation().x(pose.translation().x());
  t.translation().y(pose.translation().y());
  t.translation().z(pose.translation().z());
  t.rotation().x(pose.rotation().x());
  t.rotation().y(pose.rotation().y());
  t.rotation().z(pose.rotation().z());
  t.rotation().w(pose.rotation().w());
  return t;
}

SE3 fromMessage(const msg::Transform& t) {
  Eigen::Quaterniond q(t.rotation().w(), t.rotation().x(), t.rotation().y(), t.rotation().z());
  if (q.norm() < 1e-12) q = Eigen::Quaterniond::Identity();
  return SE3(q.normalized(), Eigen::Vector3d(t.translation().x(), t.translation().y(), t.translation().z()));
}

}  // namespace modslam::dds
