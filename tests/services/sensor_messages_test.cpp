// Camera-side messages: frames and calibrations survive encode -> decode exactly, and every way a live
// message can be wrong is rejected with its counter key instead of reaching tracking.
#include "services/dds/sensor_messages.hpp"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "services/dds/common_messages.hpp"

namespace modslam::dds {
namespace {

constexpr int kWidth = 64;
constexpr int kHeight = 48;
constexpr double kDepthScale = 5000.0;

RgbdFrame makeRgbdFrame() {
  RgbdFrame frame;
  frame.stamp = 1305031102.175304;
  frame.sequence = 17;
  frame.color = cv::Mat(kHeight, kWidth, CV_8UC3);
  cv::randu(frame.color, cv::Scalar::all(0), cv::Scalar::all(256));
  frame.depth = cv::Mat(kHeight, kWidth, CV_16UC1);
  cv::randu(frame.depth, cv::Scalar::all(0), cv::Scalar::all(40000));
  return frame;
}

StereoFrame makeStereoFrame() {
  StereoFrame frame;
  frame.stamp = 42.5;
  frame.sequence = 3;
  frame.left = cv::Mat(kHeight, kWidth, CV_8UC1);
  frame.right = cv::Mat(kHeight, kWidth, CV_8UC1);
  cv::randu(frame.left, cv::Scalar::all(0), cv::Scalar::all(256));
  cv::randu(frame.right, cv::Scalar::all(0), cv::Scalar::all(256));
  return frame;
}

RgbdCamera rgbdCamera() {
  return RgbdCamera{
      PinholeCamera(kWidth, kHeight, 52.5, 52.0, 31.5, 23.5, RadTanDistortion{0.1, -0.2, 0.001, 0.002, 0.05}),
      kDepthScale, 0.08};
}

StereoCalibration stereoCalibration() {
  StereoCalibration stereo;
  const PinholeCamera left(kWidth, kHeight, 50, 50, 32, 24, RadTanDistortion{-0.28, 0.07, 0, 0, 0});
  const PinholeCamera right(kWidth, kHeight, 51, 51, 31, 25, RadTanDistortion{-0.27, 0.06, 0, 0, 0});
  const Eigen::Quaterniond rotation(Eigen::AngleAxisd(0.01, Eigen::Vector3d::UnitY()));
  stereo.rig = StereoRig{left, right, SE3(rotation, Eigen::Vector3d(0.11, 0.001, -0.002))};
  stereo.rectified = false;
  return stereo;
}

const FrameExpectation kExpected{kWidth, kHeight, kDepthScale};

bool sameImage(const cv::Mat& a, const cv::Mat& b) {
  return a.type() == b.type() && a.size() == b.size() && cv::norm(a, b, cv::NORM_INF) == 0;
}

template <class T>
std::string rejectionOf(const Decoded<T>& decoded) {
  const auto* rejection = std::get_if<MessageRejection>(&decoded);
  if (!rejection) return "accepted";
  EXPECT_FALSE(rejection->detail.empty()) << rejection->reason;
  return rejection->reason;
}

TEST(SensorMessages, StampsRoundTripAtNanosecondPrecision) {
  for (const double seconds : {0.0, 1305031102.175304, 1.000000001, 59.999999999}) {
    const msg::Time t = toTimeMessage(seconds);
    EXPECT_LT(t.nanosec(), 1'000'000'000u);
    EXPECT_NEAR(toSeconds(t), seconds, 1e-9 * std::max(1.0, seconds * 1e-6)) << seconds;
  }
  const msg::Time negative = toTimeMessage(-0.25);
  EXPECT_EQ(negative.sec(), -1);
  EXPECT_EQ(negative.nanosec(), 750'000'000u);
}

TEST(SensorMessages, TransformRoundTripAndZeroQuaternionIsIdentity) {
  const SE3 pose(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized())),
                 Eigen::Vector3d(1.5, -2, 0.25));
  const SE3 back = fromMessage(toMessage(pose));
  EXPECT_LT((back.translation() - pose.translation()).norm(), 1e-12);
  EXPECT_LT(back.rotation().angularDistance(pose.rotation()), 1e-12);
  msg::Transform zero;
  EXPECT_LT(fromMessage(zero).rotation().angularDistance(Eigen::Quaterniond::Identity()), 1e-12);
}

TEST(SensorMessages, RgbdFrameRoundTripIsExact) {
  const RgbdFrame frame = makeRgbdFrame();
  const msg::RgbdFrame message = encodeRgbdFrame(frame, kDepthScale, "kinect");
  EXPECT_EQ(message.camera_id(), "kinect");
  EXPECT_EQ(message.color_encoding(), msg::COLOR_BGR8);
  EXPECT_EQ(message.depth_encoding(), msg::DEPTH_16UC1);
  EXPECT_EQ(message.publish_time_ns(), 0);
  const auto decoded = decodeRgbdFrame(message, kExpected);
  ASSERT_EQ(rejectionOf(decoded), "accepted");
  const auto& back = std::get<RgbdFrame>(std::get<SensorFrame>(decoded));
  EXPECT_DOUBLE_EQ(back.stamp, frame.stamp);
  EXPECT_EQ(back.sequence, frame.sequence);
  EXPECT_TRUE(sameImage(back.color, frame.color));
  EXPECT_TRUE(sameImage(back.depth, frame.depth));
}

TEST(SensorMessages, RgbColourIsConvertedToBgrAndMonoIsKept) {
  const RgbdFrame frame = makeRgbdFrame();
  msg::RgbdFrame message = encodeRgbdFrame(frame, kDepthScale, "cam");
  cv::Mat rgb;
  cv::cvtColor(frame.color, rgb, cv::COLOR_BGR2RGB);
  message.color().assign(rgb.data, rgb.data + rgb.total() * rgb.elemSize());
  message.color_encoding(msg::COLOR_RGB8);
  const auto decoded = decodeRgbdFrame(message, kExpected);
  ASSERT_EQ(rejectionOf(decoded), "accepted");
  EXPECT_TRUE(sameImage(std::get<RgbdFrame>(std::get<SensorFrame>(decoded)).color, frame.color));

  RgbdFrame grey = makeRgbdFrame();
  cv::cvtColor(grey.color, grey.color, cv::COLOR_BGR2GRAY);
  const msg::RgbdFrame mono = encodeRgbdFrame(grey, kDepthScale, "cam");
  EXPECT_EQ(mono.color_encoding(), msg::COLOR_MONO8);
  const auto decoded_mono = decodeRgbdFrame(mono, kExpected);
  ASSERT_EQ(rejectionOf(decoded_mono), "accepted");
  EXPECT_TRUE(sameImage(std::get<RgbdFrame>(std::get<SensorFrame>(decoded_mono)).color, grey.color));
}

TEST(SensorMessages, DepthInAnotherScaleBecomesMetresAndFloatDepthIsKept) {
  RgbdFrame frame = makeRgbdFrame();
  const msg::RgbdFrame millimetres = encodeRgbdFrame(frame, 1000.0, "cam");
  const auto decoded = decodeRgbdFrame(millimetres, kExpected);
  ASSERT_EQ(rejectionOf(decoded), "accepted");
  const cv::Mat& depth = std::get<RgbdFrame>(std::get<SensorFrame>(decoded)).depth;
  ASSERT_EQ(depth.type(), CV_32FC1);
  EXPECT_FLOAT_EQ(depth.at<float>(5, 7), float(frame.depth.at<std::uint16_t>(5, 7)) / 1000.0f);

  frame.depth.convertTo(frame.depth, CV_32FC1, 1.0 / kDepthScale);
  const msg::RgbdFrame metres = encodeRgbdFrame(frame, kDepthScale, "cam");
  EXPECT_EQ(metres.depth_encoding(), msg::DEPTH_32FC1);
  const auto decoded_metres = decodeRgbdFrame(metres, kExpected);
  ASSERT_EQ(rejectionOf(decoded_metres), "accepted");
  EXPECT_TRUE(sameImage(std::get<RgbdFrame>(std::get<SensorFrame>(decoded_metres)).depth, frame.depth));
}

TEST(SensorMessages, StereoFrameRoundTripIsExact) {
  const StereoFrame frame = makeStereoFrame();
  const msg::StereoFrame message = encodeStereoFrame(frame, "rig");
  const auto decoded = decodeStereoFrame(message, FrameExpectation{kWidth, kHeight, 0});
  ASSERT_EQ(rejectionOf(decoded), "accepted");
  const auto& back = std::get<StereoFrame>(std::get<SensorFrame>(decoded));
  EXPECT_DOUBLE_EQ(back.stamp, frame.stamp);
  EXPECT_EQ(back.sequence, frame.sequence);
  EXPECT_TRUE(sameImage(back.left, frame.left));
  EXPECT_TRUE(sameImage(back.right, frame.right));
}

TEST(SensorMessages, EveryBadRgbdFrameIsRejectedByReason) {
  const msg::RgbdFrame good = encodeRgbdFrame(makeRgbdFrame(), kDepthScale, "cam");
  const auto rejected = [&](auto&& change) {
    msg::RgbdFrame message = good;
    change(message);
    return rejectionOf(decodeRgbdFrame(message, kExpected));
  };
  EXPECT_EQ(rejected([](msg::RgbdFrame&) {}), "accepted");
  EXPECT_EQ(rejected([](msg::RgbdFrame& m) { m.width(kWidth * 2); }), "size_mismatch");
  EXPECT_EQ(rejected([](msg::RgbdFrame& m) { m.height(kHeight - 1); }), "size_mismatch");
  EXPECT_EQ(rejected([](msg::RgbdFrame& m) { m.color().pop_back(); }), "size_mismatch");
  EXPECT_EQ(rejected([](msg::RgbdFrame& m) { m.depth().resize(m.depth().size() * 2); }), "size_mismatch");
  // MONO8 declared over BGR8 bytes: the byte count no longer fits.
  EXPECT_EQ(rejected([](msg::RgbdFrame& m) { m.color_encoding(msg::COLOR_MONO8); }), "size_mismatch");
  EXPECT_EQ(rejected([](msg::RgbdFrame& m) { m.color_encoding(static_cast<msg::ColorEncoding>(7)); }),
            "unknown_encoding");
  EXPECT_EQ(rejected([](msg::RgbdFrame& m) { m.depth_encoding(static_cast<msg::DepthEncoding>(9)); }),
            "unknown_encoding");
  EXPECT_EQ(rejected([](msg::RgbdFrame& m) { m.depth_scale(0); }), "bad_depth_scale");
  EXPECT_EQ(rejected([](msg::RgbdFrame& m) { m.depth_scale(-5000); }), "bad_depth_scale");
  EXPECT_EQ(rejected([](msg::RgbdFrame& m) { m.depth_scale(std::numeric_limits<double>::quiet_NaN()); }),
            "bad_depth_scale");
  EXPECT_EQ(rejected([](msg::RgbdFrame& m) { m.depth_scale(std::numeric_limits<double>::infinity()); }),
            "bad_depth_scale");
  EXPECT_EQ(rejected([](msg::RgbdFrame& m) { m.stamp().nanosec(1'000'000'000u); }), "invalid_stamp");
}

TEST(SensorMessages, EveryBadStereoFrameIsRejectedByReason) {
  const msg::StereoFrame good = encodeStereoFrame(makeStereoFrame(), "rig");
  const FrameExpectation expected{kWidth, kHeight, 0};
  const auto rejected = [&](auto&& change) {
    msg::StereoFrame message = good;
    change(message);
    return rejectionOf(decodeStereoFrame(message, expected));
  };
  EXPECT_EQ(rejected([](msg::StereoFrame&) {}), "accepted");
  EXPECT_EQ(rejected([](msg::StereoFrame& m) { m.width(kWidth + 1); }), "size_mismatch");
  EXPECT_EQ(rejected([](msg::StereoFrame& m) { m.left().pop_back(); }), "size_mismatch");
  EXPECT_EQ(rejected([](msg::StereoFrame& m) { m.right().clear(); }), "size_mismatch");
  EXPECT_EQ(rejected([](msg::StereoFrame& m) { m.stamp().nanosec(2'000'000'000u); }), "invalid_stamp");
}

TEST(SensorMessages, CalibrationsRoundTrip) {
  const RgbdCamera rgbd = rgbdCamera();
  const auto decoded_rgbd = decodeCalibration(encodeCalibration(rgbd, "kinect"));
  ASSERT_EQ(rejectionOf(decoded_rgbd), "accepted");
  const auto& back_rgbd = std::get<RgbdCamera>(std::get<CameraCalibration>(decoded_rgbd));
  EXPECT_EQ(back_rgbd.camera.width(), kWidth);
  EXPECT_EQ(back_rgbd.camera.fx(), rgbd.camera.fx());
  EXPECT_EQ(back_rgbd.camera.cy(), rgbd.camera.cy());
  EXPECT_EQ(back_rgbd.camera.distortion().asOpenCv(), rgbd.camera.distortion().asOpenCv());
  EXPECT_EQ(back_rgbd.depth_scale, rgbd.depth_scale);
  EXPECT_EQ(back_rgbd.baseline, rgbd.baseline);
  EXPECT_EQ(expectationOf(back_rgbd).depth_scale, kDepthScale);

  const StereoCalibration stereo = stereoCalibration();
  const auto decoded_stereo = decodeCalibration(encodeCalibration(stereo, "rig"));
  ASSERT_EQ(rejectionOf(decoded_stereo), "accepted");
  const auto& back = std::get<StereoCalibration>(std::get<CameraCalibration>(decoded_stereo));
  EXPECT_EQ(back.rectified, false);
  EXPECT_EQ(back.rig.right.fx(), stereo.rig.right.fx());
  EXPECT_EQ(back.rig.left.distortion().asOpenCv(), stereo.rig.left.distortion().asOpenCv());
  EXPECT_LT((back.rig.T_left_right.translation() - stereo.rig.T_left_right.translation()).norm(), 1e-15);
  EXPECT_LT(back.rig.T_left_right.rotation().angularDistance(stereo.rig.T_left_right.rotation()), 1e-12);
  const FrameExpectation expected = expectationOf(CameraCalibration(back));
  EXPECT_EQ(expected.width, kWidth);
  EXPECT_EQ(expected.height, kHeight);
}

TEST(SensorMessages, UnregisteredDepthSensorRoundTrips) {
  RgbdCamera rgbd = rgbdCamera();
  const Eigen::Quaterniond rotation(Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitX()));
  rgbd.unregistered_depth = DepthSensor{PinholeCamera(kWidth, kHeight, 58, 58, 32, 24),
                                        SE3(rotation, Eigen::Vector3d(-0.025, 0.001, 0))};
  msg::CameraCalibration message = encodeCalibration(rgbd, "kinect");
  EXPECT_TRUE(message.depth_unregistered());
  const auto decoded = decodeCalibration(message);
  ASSERT_EQ(rejectionOf(decoded), "accepted");
  const auto& back = std::get<RgbdCamera>(std::get<CameraCalibration>(decoded));
  ASSERT_TRUE(back.unregistered_depth);
  EXPECT_EQ(back.unregistered_depth->camera.fx(), 58);
  EXPECT_LT((back.unregistered_depth->T_color_depth.translation() - Eigen::Vector3d(-0.025, 0.001, 0)).norm(),
            1e-15);
  EXPECT_LT(back.unregistered_depth->T_color_depth.rotation().angularDistance(rotation), 1e-12);

  message.depth().fx(0);
  EXPECT_EQ(rejectionOf(decodeCalibration(message)), "bad_calibration");
  EXPECT_FALSE(std::get<RgbdCamera>(
                   std::get<CameraCalibration>(decodeCalibration(encodeCalibration(rgbdCamera(), "k"))))
                   .unregistered_depth);
}

TEST(SensorMessages, EveryBadCalibrationIsRejected) {
  const msg::CameraCalibration rgbd = encodeCalibration(rgbdCamera(), "kinect");
  const msg::CameraCalibration stereo = encodeCalibration(stereoCalibration(), "rig");
  const auto rejected = [](msg::CameraCalibration message, auto&& change) {
    change(message);
    return rejectionOf(decodeCalibration(message));
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const auto& good : {rgbd, stereo}) {
    EXPECT_EQ(rejected(good, [](msg::CameraCalibration&) {}), "accepted");
    EXPECT_EQ(rejected(good, [](msg::CameraCalibration& m) { m.left().width(0); }), "bad_calibration");
    EXPECT_EQ(rejected(good, [](msg::CameraCalibration& m) { m.left().height(20000); }), "bad_calibration");
    EXPECT_EQ(rejected(good, [](msg::CameraCalibration& m) { m.left().fx(0); }), "bad_calibration");
    EXPECT_EQ(rejected(good, [&](msg::CameraCalibration& m) { m.left().cy(nan); }), "bad_calibration");
    EXPECT_EQ(rejected(good, [&](msg::CameraCalibration& m) { m.left().distortion()[2] = nan; }),
              "bad_calibration");
  }
  EXPECT_EQ(rejected(rgbd, [](msg::CameraCalibration& m) { m.depth_scale(0); }), "bad_calibration");
  EXPECT_EQ(rejected(rgbd, [](msg::CameraCalibration& m) { m.baseline(-0.1); }), "bad_calibration");
  EXPECT_EQ(rejected(rgbd, [](msg::CameraCalibration& m) { m.kind(static_cast<msg::CameraKind>(5)); }),
            "bad_calibration");
  EXPECT_EQ(rejected(stereo, [](msg::CameraCalibration& m) { m.right().fy(-1); }), "bad_calibration");
  EXPECT_EQ(rejected(stereo, [](msg::CameraCalibration& m) { m.right().width(kWidth + 2); }),
            "bad_calibration");
  EXPECT_EQ(rejected(stereo, [](msg::CameraCalibration& m) { m.T_left_right().rotation().w(2.0); }),
            "bad_calibration");
  EXPECT_EQ(rejected(stereo,
                     [](msg::CameraCalibration& m) {
                       m.T_left_right().translation().x(0);
                       m.T_left_right().translation().y(0);
                       m.T_left_right().translation().z(0);
                     }),
            "bad_calibration");
}

}  // namespace
}  // namespace modslam::dds
