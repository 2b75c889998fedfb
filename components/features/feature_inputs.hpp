// Inputs of the F slots. Extractors of one kind share an input type so that they are interchangeable.
#pragma once

#include <opencv2/core.hpp>

#include "core/camera/pinhole_camera.hpp"
#include "core/entities/feature.hpp"

namespace modslam {

// A grey image (CV_8UC1) and the camera that took it; extractors return undistorted keypoints with it.
struct ImageFeatureInput {
  cv::Mat grey;
  const PinholeCamera* camera = nullptr;
};

// RGB-D depth association: the frame's features plus its registered depth image.
struct RgbdDepthInput {
  const FeatureSet* features = nullptr;
  cv::Mat depth;  // CV_16UC1 in depth units, or CV_32FC1 in metres
  const RgbdCamera* camera = nullptr;
};

// Rectified stereo association: features of both images plus the images (for sub-pixel refinement).
struct StereoDepthInput {
  const FeatureSet* left = nullptr;
  const FeatureSet* right = nullptr;
  cv::Mat left_grey;
  cv::Mat right_grey;
  const StereoCamera* camera = nullptr;
};

}  // namespace modslam
