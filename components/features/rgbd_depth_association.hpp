// RgbdDepthAssociation — role F: gives each feature of an RGB-D frame its measured depth and the virtual
// right-image coordinate that lets RGB-D frames share the stereo code paths downstream.
//
//   inputs:     RgbdDepthInput: the frame's features (raw and undistorted keypoints), the depth image
//               registered to the raw colour image (CV_16UC1 in depth units, or CV_32FC1 in metres) and the
//               RGB-D camera (image size, depth_scale, virtual baseline).
//   output:     FeatureSet: a copy of the input features with `depth` (metres) and `right_u` = u - bf / depth
//               filled for every keypoint; both are -1 where the depth is missing, not finite or out of
//               range.
//               `disparity_sigma` is set to the parameter of that name.
//   parameters: min_depth (0.1 m), max_depth (8 m), disparity_sigma (0.1 px: the standard deviation of the
//               virtual disparity bf / depth; a Kinect-like sensor's depth noise, about 1.4 mm x depth^2 in
//               metres, is bf x 1.4e-3 in disparity, i.e. 0.06 px at bf = 42 px, whatever the depth).
//
// The depth is read at the keypoint's raw pixel (rounded to the nearest one) because the depth image is
// registered to the image as captured; right_u uses the undistorted u because it feeds pinhole geometry.
// A camera with `unregistered_depth` reads depth through the depth camera. When that camera shares the
// colour camera's centre (only rotation and intrinsics differ), each keypoint's ray maps straight to one
// depth pixel. Otherwise the depth image is registered into the colour image first: every depth pixel is
// moved into the colour camera and splatted to its nearest raw colour pixel, the nearest surface winning.
#pragma once

#include "components/features/feature_inputs.hpp"
#include "core/composition/parameters.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

class ComponentRegistry;

class RgbdDepthAssociation : public FComponent<RgbdDepthInput> {
 public:
  struct Options {
    // Depth sensors report garbage below their working range and noise grows quadratically beyond it.
    double min_depth = 0.1;
    double max_depth = 8.0;
    double disparity_sigma = 0.1;
  };

  // Both throw ConfigError naming the offending key.
  explicit RgbdDepthAssociation(Parameters& parameters);
  explicit RgbdDepthAssociation(const Options& options);

  // Throws std::invalid_argument when an input is missing, the depth image has an unsupported type, or its
  // size differs from the camera's.
  FeatureSet extract(const RgbdDepthInput& input) override;

  const Options& options() const { return options_; }

  static void registerWith(ComponentRegistry& registry);

 private:
  // Depth in metres registered to the raw colour image (0 where nothing projects).
  const cv::Mat& registerDepth(const cv::Mat& depth, const RgbdCamera& camera);

  Options options_;
  // Unit-depth rays of the depth camera's pixels, computed once per depth camera, and the output buffer.
  std::vector<Eigen::Vector3f> depth_rays_;
  PinholeCamera rays_camera_;
  cv::Mat registered_;
};

}  // namespace modslam
