#include "services/dds/sensor_messages.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <opencv2/imgproc.hpp>

#include "services/dds/common_messages.hpp"

namespace modslam::dds {

namespace {

MessageRejection reject(std::string reason, std::string detail) {
  return {std::move(reason), std::move(detail)};
}

std::string sizeText(std::size_t bytes, std::size_t expected) {
  return std::to_string(bytes) + " bytes where " + std::to_string(expected) + " were expected";
}

// Checks the stamp and the declared size against the calibration; empty when fine.
std::optional<MessageRejection> checkHeader(const msg::Time& stamp, std::uint32_t width, std::uint32_t height,
                                            const FrameExpectation& expected) {
  if (stamp.nanosec() >= 1'000'000'000u)
    return reject("invalid_stamp", "stamp nanosec " + std::to_string(stamp.nanosec()) + " is not below 1e9");
  if (int(width) != expected.width || int(height) != expected.height)
    return reject("size_mismatch", "frame is " + std::to_string(width) + "x" + std::to_string(height) +
                                       " but the calibration says " + std::to_string(expected.width) + "x" +
                                       std::to_string(expected.height));
  return std::nullopt;
}

cv::Mat copyImage(const std::vector<std::uint8_t>& bytes, int width, int height, int type) {
  cv::Mat image(height, width, type);
  std::memcpy(image.data, bytes.data(), image.total() * image.elemSize());
  return image;
}

void copyIntrinsics(const PinholeCamera& camera, msg::Intrinsics& out) {
  out.width(camera.width());
  out.height(camera.height());
  out.fx(camera.fx());
  out.fy(camera.fy());
  out.cx(camera.cx());
  out.cy(camera.cy());
  out.distortion(camera.distortion().asOpenCv());
}

std::optional<PinholeCamera> intrinsicsFrom(const msg::Intrinsics& in, const char* which,
                                            std::string& error) {
  const bool finite =
      std::isfinite(in.fx()) && std::isfinite(in.fy()) && std::isfinite(in.cx()) && std::isfinite(in.cy());
  if (in.width() == 0 || in.height() == 0 || in.width() > 16384 || in.height() > 16384) {
    error = std::string(which) + " image size " + std::to_string(in.width()) + "x" +
            std::to_string(in.height()) + " is not usable";
    return std::nullopt;
  }
  if (!finite || !(in.fx() > 0) || !(in.fy() > 0)) {
    error = std::string(which) + " focal lengths must be positive and finite";
    return std::nullopt;
  }
  for (const double d : in.distortion())
    if (!std::isfinite(d)) {
      error = std::string(which) + " distortion is not finite";
      return std::nullopt;
    }
  const auto& d = in.distortion();
  return PinholeCamera(int(in.width()), int(in.height()), in.fx(), in.fy(), in.cx(), in.cy(),
                       RadTanDistortion{d[0], d[1], d[2], d[3], d[4]});
}

}  // namespace

FrameExpectation expectationOf(const CameraCalibration& calibration) {
  if (const auto* rgbd = std::get_if<RgbdCamera>(&calibration))
    return {rgbd->camera.width(), rgbd->camera.height(), rgbd->depth_scale};
  const auto& stereo = std::get<StereoCalibration>(calibration);
  return {stereo.rig.left.width(), stereo.rig.left.height(), 0};
}

Decoded<SensorFrame> decodeRgbdFrame(const msg::RgbdFrame& m, const FrameExpectation& expected) {
  if (auto bad = checkHeader(m.stamp(), m.width(), m.height(), expected)) return *bad;
  const std::size_t pixels = std::size_t(m.width()) * m.height();
  int color_type = 0;
  switch (m.color_encoding()) {
    case msg::COLOR_BGR8:
    case msg::COLOR_RGB8:
      color_type = CV_8UC3;
      break;
    case msg::COLOR_MONO8:
      color_type = CV_8UC1;
      break;
    default:
      return reject("unknown_encoding", "colour encoding " + std::to_string(int(m.color_encoding())));
  }
  const std::size_t color_bytes = pixels * (color_type == CV_8UC3 ? 3 : 1);
  if (m.color().size() != color_bytes)
    return reject("size_mismatch", "colour has " + sizeText(m.color().size(), color_bytes));
  int depth_type = 0;
  switch (m.depth_encoding()) {
    case msg::DEPTH_16UC1:
      depth_type = CV_16UC1;
      if (!(m.depth_scale() > 0) || !std::isfinite(m.depth_scale()))
        return reject("bad_depth_scale",
                      "16UC1 depth needs a positive depth_scale, got " + std::to_string(m.depth_scale()));
      break;
    case msg::DEPTH_32FC1:
      depth_type = CV_32FC1;
      break;
    default:
      return reject("unknown_encoding", "depth encoding " + std::to_string(int(m.depth_encoding())));
  }
  const std::size_t depth_bytes = pixels * (depth_type == CV_16UC1 ? 2 : 4);
  if (m.depth().size() != depth_bytes)
    return reject("size_mismatch", "depth has " + sizeText(m.depth().size(), depth_bytes));

  RgbdFrame frame;
  frame.stamp = toSeconds(m.stamp());
  frame.sequence = m.frame_number();
  frame.color = copyImage(m.color(), int(m.width()), int(m.height()), color_type);
  if (m.color_encoding() == msg::COLOR_RGB8) cv::cvtColor(frame.color, frame.color, cv::COLOR_RGB2BGR);
  frame.depth = copyImage(m.depth(), int(m.width()), int(m.height()), depth_type);
  if (depth_type == CV_16UC1 && m.depth_scale() != expected.depth_scale)
    frame.depth.convertTo(frame.depth, CV_32FC1, 1.0 / m.depth_scale());
  return SensorFrame(std::move(frame));
}

Decoded<SensorFrame> decodeStereoFrame(const msg::StereoFrame& m, const FrameExpectation& expected) {
  if (auto bad = checkHeader(m.stamp(), m.width(), m.height(), expected)) return *bad;
  const std::size_t pixels = std::size_t(m.width()) * m.height();
  if (m.left().size() != pixels)
    return reject("size_mismatch", "left has " + sizeText(m.left().size(), pixels));
  if (m.right().size() != pixels)
    return reject("size_mismatch", "right has " + sizeText(m.right().size(), pixels));
  StereoFrame frame;
  frame.stamp = toSeconds(m.stamp());
  frame.sequence = m.frame_number();
  frame.left = copyImage(m.left(), int(m.width()), int(m.height()), CV_8UC1);
  frame.right = copyImage(m.right(), int(m.width()), int(m.height()), CV_8UC1);
  return SensorFrame(std::move(frame));
}

Decoded<CameraCalibration> decodeCalibration(const msg::CameraCalibration& m) {
  std::string error;
  const auto left =
      intrinsicsFrom(m.left(), m.kind() == msg::CAMERA_RGBD ? "colour camera" : "left camera", error);
  if (!left) return reject("bad_calibration", error);
  if (m.kind() == msg::CAMERA_RGBD) {
    if (!(m.depth_scale() > 0) || !std::isfinite(m.depth_scale()))
      return reject("bad_calibration", "depth_scale must be positive");
    if (!(m.baseline() > 0) || !std::isfinite(m.baseline()))
      return reject("bad_calibration", "baseline must be positive");
    RgbdCamera rgbd{*left, m.depth_scale(), m.baseline()};
    if (m.depth_unregistered()) {
      const auto depth = intrinsicsFrom(m.depth(), "depth camera", error);
      if (!depth) return reject("bad_calibration", error);
      rgbd.unregistered_depth = DepthSensor{*depth, fromMessage(m.T_color_depth())};
    }
    return CameraCalibration(rgbd);
  }
  if (m.kind() != msg::CAMERA_STEREO)
    return reject("bad_calibration", "camera kind " + std::to_string(int(m.kind())) + " is unknown");
  const auto right = intrinsicsFrom(m.right(), "right camera", error);
  if (!right) return reject("bad_calibration", error);
  if (right->width() != left->width() || right->height() != left->height())
    return reject("bad_calibration", "left and right images differ in size");
  const auto& q = m.T_left_right().rotation();
  if (!(std::abs(std::sqrt(q.x() * q.x() + q.y() * q.y() + q.z() * q.z() + q.w() * q.w()) - 1.0) < 1e-3))
    return reject("bad_calibration", "T_left_right rotation is not a unit quaternion");
  StereoCalibration stereo;
  stereo.rig = StereoRig{*left, *right, fromMessage(m.T_left_right())};
  stereo.rectified = m.rectified();
  if (!(stereo.rig.T_left_right.translation().norm() > 0))
    return reject("bad_calibration", "stereo baseline is zero");
  return CameraCalibration(stereo);
}

Decoded<OdometryMeasurement> decodeOdometryMeasurement(const msg::Odometry& m) {
  if (m.stamp().nanosec() >= 1000000000u)
    return reject("bad_odometry",
                  "stamp nanosec " + std::to_string(m.stamp().nanosec()) + " is not below 1e9");
  const msg::Transform& t = m.pose().pose();
  const Eigen::Vector3d translation(t.translation().x(), t.translation().y(), t.translation().z());
  const Eigen::Vector4d rotation(t.rotation().x(), t.rotation().y(), t.rotation().z(), t.rotation().w());
  if (!translation.allFinite() || !rotation.allFinite() || rotation.norm() < 1e-9)
    return reject("bad_odometry", "pose is not finite or its quaternion is zero");
  OdometryMeasurement measurement;
  measurement.stamp = toSeconds(m.stamp());
  measurement.T_odom_camera.pose = fromMessage(t);
  measurement.T_odom_camera.covariance_known = m.pose().covariance_known();
  if (measurement.T_odom_camera.covariance_known) {
    Matrix6d& c = measurement.T_odom_camera.covariance;
    for (int i = 0; i < 36; ++i)
      c(i / 6, i % 6) = m.pose().covariance()[i];
    if (!c.allFinite() ||
        (c - c.transpose()).cwiseAbs().maxCoeff() > 1e-9 * std::max(1.0, c.cwiseAbs().maxCoeff()))
      return reject("bad_odometry", "covariance is not finite and symmetric");
  }
  return measurement;
}

msg::RgbdFrame encodeRgbdFrame(const RgbdFrame& frame, double depth_scale, const std::string& camera_id) {
  msg::RgbdFrame m;
  m.stamp(toTimeMessage(frame.stamp));
  m.camera_id(camera_id);
  m.frame_number(frame.sequence);
  m.width(frame.color.cols);
  m.height(frame.color.rows);
  const cv::Mat color = frame.color.isContinuous() ? frame.color : frame.color.clone();
  m.color_encoding(color.type() == CV_8UC1 ? msg::COLOR_MONO8 : msg::COLOR_BGR8);
  m.color().assign(color.data, color.data + color.total() * color.elemSize());
  const cv::Mat depth = frame.depth.isContinuous() ? frame.depth : frame.depth.clone();
  m.depth_encoding(depth.type() == CV_32FC1 ? msg::DEPTH_32FC1 : msg::DEPTH_16UC1);
  m.depth_scale(depth.type() == CV_32FC1 ? 1.0 : depth_scale);
  m.depth().assign(depth.data, depth.data + depth.total() * depth.elemSize());
  return m;
}

msg::StereoFrame encodeStereoFrame(const StereoFrame& frame, const std::string& camera_id) {
  msg::StereoFrame m;
  m.stamp(toTimeMessage(frame.stamp));
  m.camera_id(camera_id);
  m.frame_number(frame.sequence);
  m.width(frame.left.cols);
  m.height(frame.left.rows);
  const cv::Mat left = frame.left.isContinuous() ? frame.left : frame.left.clone();
  const cv::Mat right = frame.right.isContinuous() ? frame.right : frame.right.clone();
  m.left().assign(left.data, left.data + left.total());
  m.right().assign(right.data, right.data + right.total());
  return m;
}

msg::CameraCalibration encodeCalibration(const CameraCalibration& calibration, const std::string& camera_id) {
  msg::CameraCalibration m;
  m.camera_id(camera_id);
  if (const auto* rgbd = std::get_if<RgbdCamera>(&calibration)) {
    m.kind(msg::CAMERA_RGBD);
    copyIntrinsics(rgbd->camera, m.left());
    m.depth_scale(rgbd->depth_scale);
    m.baseline(rgbd->baseline);
    m.T_left_right(toMessage(SE3()));
    m.depth_unregistered(rgbd->unregistered_depth.has_value());
    if (rgbd->unregistered_depth) {
      copyIntrinsics(rgbd->unregistered_depth->camera, m.depth());
      m.T_color_depth(toMessage(rgbd->unregistered_depth->T_color_depth));
    } else {
      m.T_color_depth(toMessage(SE3()));
    }
    return m;
  }
  const auto& stereo = std::get<StereoCalibration>(calibration);
  m.kind(msg::CAMERA_STEREO);
  copyIntrinsics(stereo.rig.left, m.left());
  copyIntrinsics(stereo.rig.right, m.right());
  m.T_left_right(toMessage(stereo.rig.T_left_right));
  m.rectified(stereo.rectified);
  return m;
}

msg::Odometry encodeOdometryMeasurement(const OdometryMeasurement& measurement, const std::string& frame_id) {
  msg::Odometry m;
  m.stamp(toTimeMessage(measurement.stamp));
  m.frame_id(frame_id);
  m.pose().pose(toMessage(measurement.T_odom_camera.pose));
  m.pose().covariance_known(measurement.T_odom_camera.covariance_known);
  for (int i = 0; i < 36; ++i)
    m.pose().covariance()[i] = measurement.T_odom_camera.covariance(i / 6, i % 6);
  return m;
}

}  // namespace modslam::dds
