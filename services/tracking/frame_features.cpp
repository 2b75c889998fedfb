#include "services/tracking/frame_features.hpp"

#include <future>

#include <opencv2/imgproc.hpp>

namespace modslam {

namespace {

std::string checkImage(const cv::Mat& image, const PinholeCamera& camera, const char* what) {
  if (image.empty()) return std::string(what) + " image is empty";
  if (image.cols != camera.width() || image.rows != camera.height())
    return std::string(what) + " image is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
           " but the calibration says " + std::to_string(camera.width()) + "x" +
           std::to_string(camera.height());
  return "";
}

}  // namespace

void refuseGroupCopiesOfSharedSlots(const Composition& c, const std::string& section) {
  for (const char* slot : {"extractor", "rgbd_depth", "stereo_depth", "matcher", "pose"})
    if (c.hasSlot(section, slot))
      throw ConfigError(c.origin() + ": " + section + "." + slot + ": moved to " + kFeaturesSection + "." +
                        slot + ", the block both compositions read (bringup/compositions/features.yaml)");
}

FeatureSlots FeatureSlots::fromComposition(Composition& c, const ComponentRegistry& r,
                                           const CameraCalibration& calibration) {
  const std::string section = kFeaturesSection;
  FeatureSlots s;
  s.extractor = r.create<FComponent<ImageFeatureInput>>(c.slot(section, "extractor"));
  if (std::holds_alternative<StereoCalibration>(calibration)) {
    s.right_extractor = r.create<FComponent<ImageFeatureInput>>(c.slot(section, "extractor"));
    s.stereo_depth = r.create<FComponent<StereoDepthInput>>(c.slot(section, "stereo_depth"));
    if (c.hasSlot(section, "rgbd_depth")) c.slot(section, "rgbd_depth");  // shared config: unused here
  } else {
    s.rgbd_depth = r.create<FComponent<RgbdDepthInput>>(c.slot(section, "rgbd_depth"));
    if (c.hasSlot(section, "stereo_depth")) c.slot(section, "stereo_depth");
  }
  return s;
}

FrameFeatures::FrameFeatures(FeatureSlots slots, const CameraCalibration& calibration)
    : slots_(std::move(slots)) {
  if (const auto* rgbd = std::get_if<RgbdCamera>(&calibration)) {
    rgbd_ = *rgbd;
    camera_ = rgbd->camera;
    bf_ = rgbd->bf();
    baseline_ = rgbd->baseline;
  } else {
    const auto& stereo = std::get<StereoCalibration>(calibration);
    stereo_ = true;
    if (!stereo.rectified) {
      rectifier_.emplace(stereo.rig);
      T_tracked_calibrated_ =
          SE3(Eigen::Matrix3d(rectifier_->leftRectificationRotation()), Eigen::Vector3d::Zero());
    }
    stereo_camera_ = rectifiedStereoCamera(stereo);
    camera_ = stereo_camera_->camera;
    bf_ = stereo_camera_->bf();
    baseline_ = stereo_camera_->baseline;
  }
}

std::shared_ptr<const FeatureSet> FrameFeatures::extract(const SensorFrame& sensor,
                                                         std::string& error) const {
  if (const auto* rgbd = std::get_if<RgbdFrame>(&sensor)) {
    if (stereo_) return error = "RGB-D frame sent to a stereo configuration", nullptr;
    if (error = checkImage(rgbd->color, camera_, "colour"); !error.empty()) return nullptr;
    const PinholeCamera& depth_camera =
        rgbd_->unregistered_depth ? rgbd_->unregistered_depth->camera : camera_;
    if (error = checkImage(rgbd->depth, depth_camera, "depth"); !error.empty()) return nullptr;
    if (rgbd->depth.type() != CV_16UC1 && rgbd->depth.type() != CV_32FC1)
      return error = "depth must be 16UC1 or 32FC1", nullptr;
    cv::Mat grey;
    if (rgbd->color.type() == CV_8UC3)
      cv::cvtColor(rgbd->color, grey, cv::COLOR_BGR2GRAY);
    else if (rgbd->color.type() == CV_8UC1)
      grey = rgbd->color;
    else
      return error = "colour must be 8UC3 (BGR) or 8UC1", nullptr;
    const FeatureSet features = slots_.extractor->extract({grey, &camera_});
    return std::make_shared<const FeatureSet>(slots_.rgbd_depth->extract({&features, rgbd->depth, &*rgbd_}));
  }
  const auto& stereo = std::get<StereoFrame>(sensor);
  if (!stereo_) return error = "stereo frame sent to an RGB-D configuration", nullptr;
  if (error = checkImage(stereo.left, camera_, "left"); !error.empty()) return nullptr;
  if (error = checkImage(stereo.right, camera_, "right"); !error.empty()) return nullptr;
  if (stereo.left.type() != CV_8UC1 || stereo.right.type() != CV_8UC1)
    return error = "stereo images must be 8UC1", nullptr;
  cv::Mat left = stereo.left, right = stereo.right;
  if (rectifier_) rectifier_->rectify(stereo.left, stereo.right, left, right);
  // Both images at once: the right extraction is the other half of the frame's feature work.
  auto right_features = std::async(std::launch::async, [&] {
    return slots_.right_extractor->extract({right, &camera_});
  });
  const FeatureSet left_features = slots_.extractor->extract({left, &camera_});
  const FeatureSet right_set = right_features.get();
  return std::make_shared<const FeatureSet>(
      slots_.stereo_depth->extract({&left_features, &right_set, left, right, &*stereo_camera_}));
}

}  // namespace modslam
