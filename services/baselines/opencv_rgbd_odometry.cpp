#include "services/baselines/opencv_rgbd_odometry.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <sys/resource.h>
#include <variant>

#include <Eigen/Core>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/rgbd/depth.hpp>

namespace modslam {
namespace {

// FastICPOdometry::prepareFrameCache rebuilds its pyramids on every call and compute() calls it for both
// frames; this reaches the alignment itself so that a frame prepared once is aligned as it is.
class CachedFastIcpOdometry : public cv::rgbd::FastICPOdometry {
 public:
  using cv::rgbd::FastICPOdometry::FastICPOdometry;

  bool computeOnCache(const cv::Ptr<cv::rgbd::OdometryFrame>& src,
                      const cv::Ptr<cv::rgbd::OdometryFrame>& dst, cv::OutputArray Rt) const {
    checkParams();
    return computeImpl(src, dst, Rt, cv::Mat());
  }
};

cv::Mat cameraMatrix(const PinholeCamera& camera) {
  cv::Mat K = cv::Mat::eye(3, 3, CV_64FC1);
  K.at<double>(0, 0) = camera.fx();
  K.at<double>(1, 1) = camera.fy();
  K.at<double>(0, 2) = camera.cx();
  K.at<double>(1, 2) = camera.cy();
  return K;
}

cv::Mat toCv(const SE3& pose) {
  const Eigen::Matrix4d m = pose.matrix();
  cv::Mat out(4, 4, CV_64FC1);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c)
      out.at<double>(r, c) = m(r, c);
  return out;
}

SE3 fromCv(const cv::Mat& Rt) {
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c)
      m(r, c) = Rt.at<double>(r, c);
  return SE3::fromMatrix(m);
}

// Undistortion remap tables of one camera, empty when it has no distortion.
struct Undistortion {
  cv::Mat map_x, map_y;

  explicit Undistortion(const PinholeCamera& camera) {
    if (camera.distortion().isZero()) return;
    const auto d = camera.distortion().asOpenCv();
    const cv::Mat coefficients = (cv::Mat_<double>(1, 5) << d[0], d[1], d[2], d[3], d[4]);
    const cv::Mat K = cameraMatrix(camera);
    cv::initUndistortRectifyMap(K, coefficients, cv::noArray(), K, cv::Size(camera.width(), camera.height()),
                                CV_32FC1, map_x, map_y);
  }
  bool active() const { return !map_x.empty(); }
  cv::Mat apply(const cv::Mat& image, int interpolation, double border) const {
    if (!active()) return image;
    cv::Mat out;
    cv::remap(image, out, map_x, map_y, interpolation, cv::BORDER_CONSTANT, cv::Scalar::all(border));
    return out;
  }
};

double processCpuSeconds() {
  rusage usage{};
  ::getrusage(RUSAGE_SELF, &usage);
  const auto seconds = [](const timeval& t) { return double(t.tv_sec) + 1e-6 * double(t.tv_usec); };
  return seconds(usage.ru_utime) + seconds(usage.ru_stime);
}

}  // namespace

std::string odometryBaselineName(OdometryBaselineKind kind) {
  switch (kind) {
    case OdometryBaselineKind::kRgbd:
      return "opencv_rgbd_odometry";
    case OdometryBaselineKind::kIcp:
      return "opencv_icp_odometry";
    case OdometryBaselineKind::kFastIcp:
      return "opencv_fast_icp_odometry";
  }
  throw std::invalid_argument("invalid OdometryBaselineKind");
}

struct OpenCvRgbdOdometry::Impl {
  OdometryBaselineKind kind;
  RgbdCamera camera;
  // The ICP kinds on a camera with unregistered depth run in the depth camera's frame.
  bool in_depth_frame = false;
  bool register_depth = false;  // kRgbd with unregistered depth: depth moved into the colour image
  PinholeCamera depth_camera;   // the camera the depth image is taken with
  SE3 T_color_depth;
  float invalid_depth = std::numeric_limits<float>::quiet_NaN();
  Undistortion color_undistortion;
  Undistortion depth_undistortion;
  cv::Mat color_K, depth_K, registration_Rt;

  cv::Ptr<cv::rgbd::Odometry> odometry;
  cv::Ptr<CachedFastIcpOdometry> fast_icp;
  cv::Ptr<cv::rgbd::OdometryFrame> previous;
  int next_id = 0;

  Impl(const RgbdCamera& camera_, OdometryBaselineKind kind_)
      : kind(kind_),
        camera(camera_),
        depth_camera(camera_.unregistered_depth ? camera_.unregistered_depth->camera : camera_.camera),
        T_color_depth(camera_.unregistered_depth ? camera_.unregistered_depth->T_color_depth : SE3()),
        color_undistortion(camera_.camera),
        depth_undistortion(depth_camera) {
    if (camera.camera.width() <= 0 || camera.camera.height() <= 0 || depth_camera.width() <= 0 ||
        depth_camera.height() <= 0)
      throw std::invalid_argument("OpenCV RGB-D odometry: the camera has no image size");
    if (!(camera.depth_scale > 0))
      throw std::invalid_argument("OpenCV RGB-D odometry: the depth scale must be positive");
    const bool unregistered = camera.unregistered_depth.has_value();
    in_depth_frame = unregistered && kind != OdometryBaselineKind::kRgbd;
    register_depth = unregistered && kind == OdometryBaselineKind::kRgbd;
    color_K = cameraMatrix(camera.camera);
    depth_K = cameraMatrix(depth_camera);
    if (register_depth) registration_Rt = toCv(T_color_depth);
    const cv::Mat& K = in_depth_frame ? depth_K : color_K;
    switch (kind) {
      case OdometryBaselineKind::kRgbd:
        odometry = cv::rgbd::RgbdOdometry::create(K);
        break;
      case OdometryBaselineKind::kIcp:
        odometry = cv::rgbd::ICPOdometry::create(K);
        break;
      case OdometryBaselineKind::kFastIcp:
        fast_icp = cv::makePtr<CachedFastIcpOdometry>(K);
        odometry = fast_icp;
        invalid_depth = 0.0f;  // kinfu reads 0 as "no depth"; NaN would pass its z != 0 test
        break;
    }
  }

  // CV_32FC1 metres, missing depth set to invalid_depth.
  cv::Mat depthInMetres(const cv::Mat& depth) const {
    cv::Mat metres;
    if (depth.type() == CV_16UC1)
      depth.convertTo(metres, CV_32FC1, 1.0 / camera.depth_scale);
    else
      metres = depth.clone();
    for (int r = 0; r < metres.rows; ++r) {
      float* row = metres.ptr<float>(r);
      for (int c = 0; c < metres.cols; ++c)
        if (!(row[c] > 0.0f) || !std::isfinite(row[c])) row[c] = invalid_depth;
    }
    return metres;
  }

  cv::Ptr<cv::rgbd::OdometryFrame> prepare(const RgbdFrame& frame) {
    const cv::Size color_size(camera.camera.width(), camera.camera.height());
    const cv::Size depth_size(depth_camera.width(), depth_camera.height());
    if (frame.depth.type() != CV_16UC1 && frame.depth.type() != CV_32FC1)
      throw std::invalid_argument("OpenCV RGB-D odometry: depth must be CV_16UC1 or CV_32FC1");
    if (frame.depth.size() != depth_size)
      throw std::invalid_argument("OpenCV RGB-D odometry: the depth image's size differs from the camera's");
    cv::Mat grey;
    if (kind == OdometryBaselineKind::kRgbd) {
      if (frame.color.type() != CV_8UC3 && frame.color.type() != CV_8UC1)
        throw std::invalid_argument("OpenCV RGB-D odometry: colour must be CV_8UC3 (BGR) or CV_8UC1");
      if (frame.color.size() != color_size)
        throw std::invalid_argument(
            "OpenCV RGB-D odometry: the colour image's size differs from the camera's");
      if (frame.color.channels() == 3)
        cv::cvtColor(frame.color, grey, cv::COLOR_BGR2GRAY);
      else
        grey = frame.color;
      grey = color_undistortion.apply(grey, cv::INTER_LINEAR, 0);
    }
    cv::Mat depth = depthInMetres(frame.depth);
    if (register_depth) {
      depth = depth_undistortion.apply(depth, cv::INTER_NEAREST, invalid_depth);
      cv::Mat registered;
      // Each depth pixel lands on the colour pixel nearest its projection (Point2f -> Point2i rounds), the
      // nearest surface winning.
      cv::rgbd::registerDepth(depth_K, color_K, cv::Mat(), registration_Rt, depth, color_size, registered);
      depth = registered;
    } else {
      // Registered depth follows the colour image's distortion; unregistered depth its own camera's.
      depth = (in_depth_frame ? depth_undistortion : color_undistortion)
                  .apply(depth, cv::INTER_NEAREST, invalid_depth);
    }
    cv::Ptr<cv::rgbd::OdometryFrame> prepared =
        cv::rgbd::OdometryFrame::create(grey, depth, cv::Mat(), cv::Mat(), next_id++);
    odometry->prepareFrameCache(prepared, cv::rgbd::OdometryFrame::CACHE_ALL);
    return prepared;
  }

  Step track(const RgbdFrame& frame) {
    cv::Ptr<cv::rgbd::OdometryFrame> current = prepare(frame);
    Step step;
    if (!previous) {
      step.first = true;
    } else {
      cv::Mat Rt;
      const bool ok = fast_icp ? fast_icp->computeOnCache(previous, current, Rt)
                               : odometry->compute(previous, current, Rt);
      if (ok && Rt.rows == 4 && Rt.cols == 4 && Rt.type() == CV_64FC1 && cv::checkRange(Rt)) {
        // p_dst = Rt p_src: Rt = T_current_previous.
        const SE3 T_previous_current = fromCv(Rt).inverse();
        step.estimated = true;
        step.T_previous_current = in_depth_frame
                                      ? T_color_depth * T_previous_current * T_color_depth.inverse()
                                      : T_previous_current;
      }
    }
    // The current frame's pyramids become the source of the next step; the previous frame's are released.
    previous = current;
    return step;
  }
};

OpenCvRgbdOdometry::OpenCvRgbdOdometry(const RgbdCamera& camera, OdometryBaselineKind kind)
    : impl_(std::make_unique<Impl>(camera, kind)) {}

OpenCvRgbdOdometry::~OpenCvRgbdOdometry() = default;

OpenCvRgbdOdometry::Step OpenCvRgbdOdometry::track(const RgbdFrame& frame) {
  return impl_->track(frame);
}

OdometryBaselineKind OpenCvRgbdOdometry::kind() const {
  return impl_->kind;
}

OdometryBaselineRun runOdometryBaseline(const Dataset& dataset, OdometryBaselineKind kind,
                                        std::size_t max_frames) {
  const auto* camera = std::get_if<RgbdCamera>(&dataset.calibration());
  if (camera == nullptr)
    throw std::invalid_argument("OpenCV RGB-D odometry needs an RGB-D dataset; " + dataset.root().string() +
                                " (" + dataset.kind() + ") is stereo");
  OpenCvRgbdOdometry odometry(*camera, kind);
  OdometryBaselineRun run;
  run.kind = kind;
  const std::size_t count = max_frames == 0 ? dataset.size() : std::min(max_frames, dataset.size());
  run.frame_ms.reserve(count);
  run.trajectory.reserve(count);
  SE3 T_world_camera;
  for (std::size_t i = 0; i < count; ++i) {
    const SensorFrame loaded = dataset.load(i);
    const auto* frame = std::get_if<RgbdFrame>(&loaded);
    if (frame == nullptr)
      throw std::invalid_argument("OpenCV RGB-D odometry: frame " + std::to_string(i) +
                                  " is not an RGB-D frame");
    const double cpu_start = processCpuSeconds();
    const auto start = std::chrono::steady_clock::now();
    const OpenCvRgbdOdometry::Step step = odometry.track(*frame);
    const auto end = std::chrono::steady_clock::now();
    run.cpu_seconds += processCpuSeconds() - cpu_start;
    run.frame_ms.push_back(std::chrono::duration<double, std::milli>(end - start).count());
    ++run.frames;
    if (step.first) {
      run.trajectory.push_back({frame->stamp, T_world_camera});
    } else if (step.estimated) {
      T_world_camera = T_world_camera * step.T_previous_current;
      run.trajectory.push_back({frame->stamp, T_world_camera});
    } else {
      ++run.failures;  // pose held: the next step chains from T_world_camera as it is
    }
  }
  return run;
}

}  // namespace modslam
