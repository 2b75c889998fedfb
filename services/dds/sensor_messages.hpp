// Conversions between the camera-side messages (idl/sensors.idl) and modslam's sensor types. Decoding
// validates everything a live stream can get wrong and says what, by a counter key and a sentence, so
// the daemon can count and log a bad message and carry on; it never throws on message content.
#pragma once

#include <string>
#include <variant>

#include "core/camera/calibration.hpp"
#include "core/sensor/measurement.hpp"
#include "core/sensor/odometry_stream.hpp"
#include "modslam_idl/sensors.h"

namespace modslam::dds {

struct MessageRejection {
  std::string reason;  // counter key on the status topic: size_mismatch, unknown_encoding, bad_calibration...
  std::string detail;  // for the log line
};

template <class T>
using Decoded = std::variant<T, MessageRejection>;

// The image size and depth scale decoding needs: what the calibration says.
struct FrameExpectation {
  int width = 0;
  int height = 0;
  double depth_scale = 0;  // units per metre the pipeline's 16UC1 depth is in
};

// Copies the pixels (DDS reuses the sample's buffers). 16UC1 depth in a scale other than the
// calibration's is converted to 32FC1 metres rather than rejected.
Decoded<SensorFrame> decodeRgbdFrame(const msg::RgbdFrame& message, const FrameExpectation& expected);
Decoded<SensorFrame> decodeStereoFrame(const msg::StereoFrame& message, const FrameExpectation& expected);
Decoded<CameraCalibration> decodeCalibration(const msg::CameraCalibration& message);
// An external odometry source's measurement (modslam/external_odometry): rejected as bad_odometry for a
// bad stamp, a non-finite or zero-quaternion pose, or a known covariance that is not finite and symmetric.
Decoded<OdometryMeasurement> decodeOdometryMeasurement(const msg::Odometry& message);

// Encoding, for publishers (modslam_play, camera drivers, tests). Colour must be 8UC3 (BGR) or 8UC1;
// depth 16UC1 (in `depth_scale` units per metre) or 32FC1 metres. publish_time_ns is left 0: the
// publisher stamps it just before writing.
msg::RgbdFrame encodeRgbdFrame(const RgbdFrame& frame, double depth_scale, const std::string& camera_id);
msg::StereoFrame encodeStereoFrame(const StereoFrame& frame, const std::string& camera_id);
msg::CameraCalibration encodeCalibration(const CameraCalibration& calibration, const std::string& camera_id);
msg::Odometry encodeOdometryMeasurement(const OdometryMeasurement& measurement, const std::string& frame_id);

// The size and depth scale frames of this calibration must have.
FrameExpectation expectationOf(const CameraCalibration& calibration);

}  // namespace modslam::dds
