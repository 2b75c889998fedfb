// Conversions of the shared message types (idl/common.idl): stamps and rigid transforms.
#pragma once

#include "core/geometry/se3.hpp"
#include "modslam_idl/common.h"

namespace modslam::dds {

// Sensor time in seconds <-> {sec, nanosec}; rounds to the nearest nanosecond, so a stamp survives a
// round trip exactly at the precision datasets write (microseconds).
msg::Time toTimeMessage(double seconds);
double toSeconds(const msg::Time& time);

msg::Transform toMessage(const SE3& pose);
// Renormalises the quaternion; a zero quaternion gives the identity rotation (callers validate first).
SE3 fromMessage(const msg::Transform& transform);

}  // namespace modslam::dds
