// The RTAB-Map-style composition's frame-rate group: the shared F components (extractor, depth / stereo
// association), then the X odometry slot, then the published pose: odometry composed with the memory
// group's latest map correction (map <- odom). At the detection rate, measured in sensor time so that an
// offline run makes the same locations on any machine, the frame becomes a location for the memory group.
// Sequential and deterministic by itself; RtabmapPipeline runs it in its own thread.
#pragma once

#include <memory>
#include <optional>

#include "components/memory/memory_location.hpp"
#include "components/odometry/odometry_inputs.hpp"
#include "core/composition/component_registry.hpp"
#include "core/composition/composition.hpp"
#include "core/concurrency/bounded_queue.hpp"
#include "core/concurrency/versioned_snapshot.hpp"
#include "core/entities/id_allocator.hpp"
#include "services/tracking/frame_features.hpp"
#include "services/tracking/tracking_result.hpp"

namespace modslam {

// The slots of the `odometry` section and of the `features` section it shares with the ORB-SLAM2-style
// tracking group.
struct OdometrySlots {
  FeatureSlots features;  // features.extractor, rgbd_depth / stereo_depth: the same F as tracking's
  std::shared_ptr<CComponent<ProjectionMatchInput, C2FeatureLandmark>> matcher;  // features.matcher
  std::shared_ptr<XComponent<PoseOptimizationInput>> pose;                       // features.pose
  std::shared_ptr<OdometryComponent> estimator;

  // Throws ConfigError when a slot refuses the extractor's descriptors (the descriptor contract).
  static OdometrySlots fromComposition(Composition& composition, const ComponentRegistry& registry,
                                       const CameraCalibration& calibration);
};

struct OdometrySettings {
  // Locations per second of sensor time (RTAB-Map's Rtabmap/DetectionRate, default 1 Hz).
  double detection_rate = 1.0;
  static OdometrySettings fromParameters(Parameters& parameters);
};

// A location on its way to the memory group, with the odometry covariance of its pose.
struct LocationCandidate {
  std::shared_ptr<const MemoryLocation> location;
  Matrix6d odometry_covariance = Matrix6d::Identity();
};

class OdometryGroup {
 public:
  // `external_odometry` (may be null) is the run's external odometry source; an `external_odometry`
  // estimator without one is a ConfigError.
  OdometryGroup(OdometrySlots slots, OdometrySettings settings, const CameraCalibration& calibration,
                const VersionedSnapshot<SE3>& map_correction, BoundedQueue<LocationCandidate>& locations,
                IdAllocator<SampleId>& location_ids, std::shared_ptr<const OdometryStream> external_odometry);

  TrackingResult process(TracedFrame frame);

  const FrameFeatures& features() const { return features_; }

 private:
  std::shared_ptr<MemoryLocation> makeLocation(std::shared_ptr<const FeatureSet> features, double stamp,
                                               const SE3& T_odom_camera);

  OdometrySlots slots_;
  OdometrySettings settings_;
  FrameFeatures features_;
  const VersionedSnapshot<SE3>& map_correction_;
  BoundedQueue<LocationCandidate>& locations_;
  IdAllocator<SampleId>& location_ids_;
  std::shared_ptr<const OdometryStream> external_odometry_;
  // The latest location made, the frames after it are expressed relative to (odom frame).
  std::optional<std::pair<SampleId, SE3>> reference_;
  std::optional<double> last_location_stamp_;
  TrackingState state_ = TrackingState::kNotInitialised;
};

}  // namespace modslam
