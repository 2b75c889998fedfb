#include "core/camera/stereo_rectifier.hpp"

#include <stdexcept>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace modslam {

namespace {
cv::Mat toCvIntrinsics(const PinholeCamera& c) {
  return (cv::Mat_<double>(3, 3) << c.fx(), 0, c.cx(), 0, c.fy(), c.cy(), 0, 0, 1);
}
cv::Mat toCvDistortion(const PinholeCamera& c) {
  const auto d = c.distortion().asOpenCv();
  return (cv::Mat_<double>(1, 5) << d[0], d[1], d[2], d[3], d[4]);
}
}  // namespace

StereoRectifier::StereoRectifier(const StereoRig& rig) {
  if (rig.left.width() != rig.right.width() || rig.left.height() != rig.right.height())
    throw std::invalid_argument("stereo rectification needs both cameras at the same resolution");
  // OpenCV wants R, T mapping points from the first (left) camera into the second (right) one.
  const SE3 T_right_left = rig.T_left_right.inverse();
  cv::Mat r(3, 3, CV_64F), t(3, 1, CV_64F);
  const Eigen::Matrix3d rot = T_right_left.rotationMatrix();
  for (int i = 0; i < 3; ++i) {
    t.at<double>(i) = T_right_left.translation()(i);
    for (int j = 0; j < 3; ++j)
      r.at<double>(i, j) = rot(i, j);
  }
  const cv::Size size(rig.left.width(), rig.left.height());
  cv::Mat r1, r2, p1, p2, q;
  cv::stereoRectify(toCvIntrinsics(rig.left), toCvDistortion(rig.left), toCvIntrinsics(rig.right),
                    toCvDistortion(rig.right), size, r, t, r1, r2, p1, p2, q, cv::CALIB_ZERO_DISPARITY, 0.0);
  cv::initUndistortRectifyMap(toCvIntrinsics(rig.left), toCvDistortion(rig.left), r1, p1, size, CV_16SC2,
                              map_left_x_, map_left_y_);
  cv::initUndistortRectifyMap(toCvIntrinsics(rig.right), toCvDistortion(rig.right), r2, p2, size, CV_16SC2,
                              map_right_x_, map_right_y_);
  const double fx = p1.at<double>(0, 0);
  rectified_.camera = PinholeCamera(size.width, size.height, fx, p1.at<double>(1, 1), p1.at<double>(0, 2),
                                    p1.at<double>(1, 2));
  // P2(0,3) = -fx * baseline for a horizontal rig.
  rectified_.baseline = -p2.at<double>(0, 3) / fx;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      rotation_left_(i, j) = r1.at<double>(i, j);
}

void StereoRectifier::rectify(const cv::Mat& left_raw, const cv::Mat& right_raw, cv::Mat& left_out,
                              cv::Mat& right_out) const {
  cv::remap(left_raw, left_out, map_left_x_, map_left_y_, cv::INTER_LINEAR);
  cv::remap(right_raw, right_out, map_right_x_, map_right_y_, cv::INTER_LINEAR);
}

}  // namespace modslam
