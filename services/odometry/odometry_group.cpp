#include "services/odometry/odometry_group.hpp"

#include "components/odometry/external_odometry.hpp"
#include "core/composition/descriptor_contract.hpp"

namespace modslam {

OdometrySlots OdometrySlots::fromComposition(Composition& c, const ComponentRegistry& r,
                                             const CameraCalibration& calibration) {
  refuseGroupCopiesOfSharedSlots(c, "odometry");
  OdometrySlots s;
  s.features = FeatureSlots::fromComposition(c, r, calibration);
  s.matcher =
      r.create<CComponent<ProjectionMatchInput, C2FeatureLandmark>>(c.slot(kFeaturesSection, "matcher"));
  s.pose = r.create<XComponent<PoseOptimizationInput>>(c.slot(kFeaturesSection, "pose"));
  s.estimator = r.create<OdometryComponent>(c.slot("odometry", "estimator"));
  const auto consumer = [&](const std::string& section, const char* slot, const Component* instance) {
    return DescriptorConsumer{section + "." + slot,
                              instance ? c.slot(section, slot).component : std::string(), instance};
  };
  const SlotConfig extractor = c.slot(kFeaturesSection, "extractor");
  checkDescriptorContract(producedDescriptors(extractor.path, extractor.component, *s.features.extractor),
                          {consumer(kFeaturesSection, "stereo_depth", s.features.stereo_depth.get()),
                           consumer(kFeaturesSection, "rgbd_depth", s.features.rgbd_depth.get()),
                           consumer(kFeaturesSection, "matcher", s.matcher.get()),
                           consumer(kFeaturesSection, "pose", s.pose.get()),
                           consumer("odometry", "estimator", s.estimator.get())});
  return s;
}

OdometrySettings OdometrySettings::fromParameters(Parameters& p) {
  OdometrySettings s;
  s.detection_rate = p.get<double>(
      "detection_rate", s.detection_rate, [](const double& v) { return v > 0; }, "positive (Hz)");
  return s;
}

OdometryGroup::OdometryGroup(OdometrySlots slots, OdometrySettings settings,
                             const CameraCalibration& calibration,
                             const VersionedSnapshot<SE3>& map_correction,
                             BoundedQueue<LocationCandidate>& locations, IdAllocator<SampleId>& location_ids,
                             std::shared_ptr<const OdometryStream> external_odometry)
    : slots_(std::move(slots)),
      settings_(settings),
      features_(slots_.features, calibration),
      map_correction_(map_correction),
      locations_(locations),
      location_ids_(location_ids),
      external_odometry_(std::move(external_odometry)) {
  if (!external_odometry_ && dynamic_cast<const ExternalOdometry*>(slots_.estimator.get()))
    throw ConfigError(
        "odometry.estimator: external_odometry needs an odometry source: modslam_run --odometry FILE (or "
        "the dataset's odometry.txt), or modslamd's external odometry topic");
}

std::shared_ptr<MemoryLocation> OdometryGroup::makeLocation(std::shared_ptr<const FeatureSet> features,
                                                            double stamp, const SE3& T_odom_camera) {
  auto location = std::make_shared<MemoryLocation>();
  location->sample.id = location_ids_.next();
  location->sample.stamp = stamp;
  // The frame's features are immutable and shared, not copied: the location keeps the same set.
  const FeatureSet& set = *features;
  location->sample.features = std::move(features);
  location->sample.odometry = T_odom_camera;
  location->sample.T_world_camera = map_correction_.latest()->value * T_odom_camera;
  for (FeatureIndex i = 0; i < set.size(); ++i)
    if (set.hasDepth(i))
      location->points_camera.push_back(
          {i, features_.camera().unproject(set.keypoints[i].undistorted.cast<double>(), set.depth[i])});
  return location;
}

TrackingResult OdometryGroup::process(TracedFrame traced) {
  TrackingResult result;
  result.stamp = stampOf(traced.frame);
  result.sequence = std::visit([](const auto& f) { return f.sequence; }, traced.frame);
  result.trace = traced.trace;
  result.trace.stamp(Stage::kDequeued);

  std::string error;
  std::shared_ptr<const FeatureSet> features;
  try {
    features = features_.extract(traced.frame, error);
  } catch (const std::exception& e) {
    error = e.what();
  }
  result.trace.stamp(Stage::kFeaturesDone);
  if (!features) {
    // Unusable input is not an odometry failure: the state stays, the next good frame continues from it.
    result.state = state_;
    result.reason = "rejected frame: " + error;
    result.input_rejected = true;
    return result;
  }
  result.features = static_cast<int>(features->size());
  for (FeatureIndex i = 0; i < features->size(); ++i)
    result.depth_features += features->hasDepth(i);

  OdometryInput input;
  input.frame = &traced.frame;
  input.features = features.get();
  input.camera = features_.camera();
  input.bf = features_.bf();
  input.rgbd_camera = features_.rgbdCamera();
  input.stamp = result.stamp;
  input.matcher = slots_.matcher.get();
  input.pose_optimiser = slots_.pose.get();
  input.T_calibrated_tracked = features_.T_tracked_calibrated().inverse();
  input.external_odometry = external_odometry_.get();
  input.previous_location_stamp = last_location_stamp_;
  const SamplePoseEstimate odometry = slots_.estimator->estimate(input);
  result.trace.stamp(Stage::kMotionTracked);
  result.inliers = static_cast<int>(odometry.inliers);
  if (!odometry.valid) {
    result.state = state_ = state_ == TrackingState::kNotInitialised ? state_ : TrackingState::kLost;
    result.reason = odometry.failure_reason;
    return result;
  }
  const SE3& T_odom_camera = odometry.T_world_camera.pose;
  state_ = TrackingState::kOk;
  result.state = state_;
  result.pose_valid = true;
  const auto correction = map_correction_.latest();
  result.map_version = correction->version;
  result.T_world_camera = features_.toCalibratedCamera(correction->value * T_odom_camera);
  result.T_odom_camera = odometry.T_world_camera;

  // A location every 1 / detection_rate seconds of sensor time.
  if (!last_location_stamp_ ||
      result.stamp - *last_location_stamp_ >= 1.0 / settings_.detection_rate - 1e-6) {
    auto location = makeLocation(features, result.stamp, T_odom_camera);
    last_location_stamp_ = result.stamp;
    reference_ = {location->sample.id, T_odom_camera};
    result.keyframe = true;
    result.keyframe_id = location->sample.id;
    result.reason = "location (detection rate " + std::to_string(settings_.detection_rate) + " Hz)";
    LocationCandidate candidate{std::move(location), odometry.T_world_camera.covariance};
    locations_.push(std::move(candidate));
  }
  result.trace.stamp(Stage::kKeyframeDecided);
  if (reference_) {
    result.reference_keyframe = reference_->first;
    result.T_reference_camera = reference_->second.inverse() * T_odom_camera;
  }
  return result;
}

}  // namespace modslam
