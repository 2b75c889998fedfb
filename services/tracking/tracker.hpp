// The tracking group's per-frame logic (ORB-SLAM2-style): features -> motion-model or relocalisation ->
// local-map tracking -> keyframe decision -> new landmarks, built only from the components in its slots.
// It reads the map through the DS snapshot interface and sends keyframes to the mapping group through a
// queue; the landmarks it has just created live in its own `pending` state until a map version holds them.
// Sequential and deterministic by itself; TrackingGroup runs it in its own thread.
#pragma once

#include <memory>
#include <optional>
#include <unordered_map>
#include <vector>

#include "components/features/feature_grid.hpp"
#include "components/features/feature_inputs.hpp"
#include "components/place_recognition/inverted_index_lookup.hpp"
#include "components/place_recognition/place_recognition_version.hpp"
#include "components/storage/keyframe_map.hpp"
#include "components/storage/map_change.hpp"
#include "components/tracking/depth_landmark_creator.hpp"
#include "components/tracking/keyframe_decider.hpp"
#include "components/tracking/motion_model.hpp"
#include "components/tracking/pnp_relocalizer.hpp"
#include "components/tracking/projection_matcher.hpp"
#include "components/tracking/tracking_inputs.hpp"
#include "core/camera/calibration.hpp"
#include "core/composition/component_registry.hpp"
#include "core/composition/composition.hpp"
#include "core/concurrency/bounded_queue.hpp"
#include "core/concurrency/versioned_snapshot.hpp"
#include "core/entities/id_allocator.hpp"
#include "services/tracking/frame_features.hpp"
#include "services/tracking/tracking_result.hpp"

namespace modslam {

using MapStore = DSComponent<MapChange, Versioned<KeyframeMap>>;

// The slots of the tracking group, filled from the composition's `tracking` section and, for those it shares
// with the RTAB-Map-style odometry (F, matcher, pose), from its `features` section.
struct TrackingSlots {
  FeatureSlots features;  // features.extractor, rgbd_depth / stereo_depth
  std::shared_ptr<XComponent<MotionPredictionInput>> motion;
  std::shared_ptr<CComponent<ProjectionMatchInput, C2FeatureLandmark>> matcher;  // features.matcher
  std::shared_ptr<XComponent<PoseOptimizationInput>> pose;                       // features.pose
  std::shared_ptr<XComponent<RelocalizationInput>> relocalizer;
  std::shared_ptr<XComponent<DepthLandmarkInput, LandmarkEstimates>> landmarks;
  std::shared_ptr<DMComponent<KeyframeDecisionInput>> keyframes;

  // Throws ConfigError when a slot's component refuses the extractor's descriptors (the descriptor contract).
  static TrackingSlots fromComposition(Composition& composition, const ComponentRegistry& registry,
                                       const CameraCalibration& calibration);
};

// Place recognition, when the composition has loop closing: relocalisation then tries the keyframes that look
// most like the lost frame first. The loop-closing group owns the vocabulary and the keyframe database and
// publishes immutable versions of both; tracking reads only the latest version (no lock, no shared
// component) and queries it with its own C3 lookup.
struct PlaceRecognition {
  std::shared_ptr<const PlaceRecognitionVersions> versions;
  std::shared_ptr<KeyframeIndexLookup> lookup;
};

struct TrackingSettings {
  int min_initial_depth_features = 500;
  float last_frame_radius = 7.0f;  // level-0 pixels, scaled by the octave
  float local_map_radius = 4.0f;
  int min_motion_matches = 20;
  int min_tracking_inliers = 30;
  int min_relocalised_inliers = 50;
  // When the motion model has no velocity or its prediction finds too few matches: the projection search
  // around the last pose, widened by this factor, after the descriptor matching with the last frame and the
  // reference keyframe has failed too.
  float wide_search_factor = 4.0f;
  int relocalisation_candidates = 8;
  int local_keyframes = 60;
  int min_frame_depth_features = 20;  // RGB-D: fewer features with depth than this means a depth fault
  // The keyframe decision compares tracked landmarks with the reference keyframe's landmarks that tracking
  // has found in at least this many frames. ORB-SLAM2 counts landmarks seen by 3 keyframes instead, which
  // works because its mapping thread adds observations by fusion; without fusion a landmark gains keyframe
  // observations only from the next keyframe, and that count says nothing about how trackable it is.
  int reference_min_found = 3;
  // Depth (in baselines) below which a point counts as "close" for the keyframe decision; the landmark
  // creator has its own parameter for which points to trust.
  double close_depth_baselines = 40;
  // Multi-session (ORB-SLAM3's atlas, RTAB-Map's sessions): after this many consecutive lost frames, a frame
  // that relocalisation fails on and that has the depth to start a map starts a new one, in the same store;
  // loop closing merges it into the others when it finds a loop between them. It also ends the search of a
  // loaded map the camera is not in. 0: never (stay lost until relocalised). Not in localisation mode.
  int new_map_after_lost_frames = 30;

  static TrackingSettings fromParameters(Parameters& parameters);
};

class Tracker {
 public:
  Tracker(TrackingSlots slots, TrackingSettings settings, const CameraCalibration& calibration,
          const MapStore& map, BoundedQueue<MapChange>& keyframe_queue, IdAllocator<SampleId>& sample_ids,
          IdAllocator<LandmarkId>& landmark_ids, const std::atomic<bool>& mapping_busy,
          PlaceRecognition place_recognition = {});

  TrackingResult track(TracedFrame frame);

  // The map store holds a loaded map: the first frame relocalises in it instead of starting a new map.
  void startInLoadedMap();
  // Localisation only (any thread, from the next frame on): the map is not changed. Tracking uses the map as
  // it is, a lost frame relocalises in it, and no keyframe, landmark or statistic is sent to mapping.
  void setLocalization(bool localization) { localization_.store(localization, std::memory_order_relaxed); }
  bool localization() const { return localization_.load(std::memory_order_relaxed); }
  // New maps started after a long loss (not the first map); from any thread.
  std::uint64_t mapsStarted() const { return maps_started_.load(std::memory_order_relaxed); }

  SE3 toCalibratedCamera(const SE3& T_world_tracked) const {
    return features_.toCalibratedCamera(T_world_tracked);
  }
  // The camera keyframes are tracked with, which the mapping group's geometry uses too: the ideal colour
  // camera (RGB-D) or the rectified left camera (stereo), baseline * fx (virtual for RGB-D) and baseline.
  const PinholeCamera& camera() const { return features_.camera(); }
  double bf() const { return features_.bf(); }
  double baseline() const { return features_.baseline(); }

 private:
  struct FrameState {
    double stamp = 0;
    std::shared_ptr<const FeatureSet> features;
    FeatureGrid grid;
    SE3 T_world_camera;
    std::vector<LandmarkId> landmarks;  // per feature: matched inlier landmark
  };

  // A keyframe as the tracker sees it: from the pinned snapshot, else one it has sent that has not landed.
  struct KeyframeView {
    SampleId id;
    SE3 T_world_camera;
    const FeatureSet* features = nullptr;
    const std::vector<LandmarkId>* landmarks = nullptr;  // per feature
  };
  std::optional<KeyframeView> findKeyframe(SampleId id) const;
  // Landmark as the tracker sees it now: from the pinned snapshot, else from its pending set.
  const Landmark* findLandmark(LandmarkId id) const;

  TrackingResult trackFrame(TracedFrame traced);
  // The C2 matcher and X pose-optimiser slots, timed into matching_ms_ / pose_optimisation_ms_.
  CorrespondenceSet<C2FeatureLandmark> matchByProjection(const ProjectionMatchInput& input);
  SamplePoseEstimate estimatePose(const PoseOptimizationInput& input);
  // Starts a map (the first, or a new one after a long loss) with `frame` as its first keyframe at the
  // origin; with a pose, the frame becomes the last tracked one (moved from).
  void initialise(FrameState& frame, TrackingResult& result);
  // The steps tried in turn for a frame after a tracked one, each leaving the reason it failed in `reason`.
  bool trackMotion(FrameState& frame, std::string& reason);
  bool trackLastFrame(FrameState& frame, const SE3& predicted, float radius);
  bool trackWithoutPrior(FrameState& frame, std::string& reason);
  bool relocalise(FrameState& frame);
  RelocalizationCandidate relocalisationCandidate(SampleId id, const FeatureSet& features,
                                                  const std::vector<LandmarkId>& landmarks) const;
  RelocalizationInput relocalisationInput(const FrameState& frame) const;
  // Stereo features beyond the close-depth threshold are monocular observations for the pose (see
  // PoseOptimizationInput); RGB-D depth is measured, not triangulated, and keeps its virtual right u.
  double maxStereoDepth() const;
  std::vector<SampleId> relocalisationCandidates(const FrameState& frame) const;
  void followLoopCorrections();
  void describeReference(const FrameState& frame, TrackingResult& result) const;
  int trackLocalMap(FrameState& frame, float radius, int& matches, const std::vector<SampleId>& seeds = {});
  int optimisePose(FrameState& frame, const CorrespondenceSet<C2FeatureLandmark>& matches);
  void decideKeyframe(FrameState& frame, TrackingResult& result, int inliers);
  void insertKeyframe(FrameState& frame, TrackingResult& result);
  void declareLost(TrackingResult& result, const std::string& reason);

  TrackingSlots slots_;
  TrackingSettings settings_;
  const MapStore& map_;
  BoundedQueue<MapChange>& keyframe_queue_;
  // Set while the mapping group works on a keyframe: as in ORB-SLAM2, a keyframe that is merely useful
  // waits until mapping is idle, so a busy mapper is sent fewer keyframes instead of a growing backlog.
  const std::atomic<bool>& mapping_busy_;
  IdAllocator<SampleId>& sample_ids_;
  IdAllocator<LandmarkId>& landmark_ids_;
  PlaceRecognition place_recognition_;
  double matching_ms_ = 0, pose_optimisation_ms_ = 0;  // of the frame being tracked
  // The map's loop-correction epoch the tracker's own state (last poses, pending landmarks) is expressed in.
  std::uint64_t correction_epoch_ = 0;

  // Camera as tracking sees it: the colour camera (RGB-D) or the rectified left camera (stereo).
  FrameFeatures features_;

  TrackingState state_ = TrackingState::kNotInitialised;
  std::atomic<bool> localization_{false};
  std::atomic<std::uint64_t> maps_started_{0};
  std::shared_ptr<const Versioned<KeyframeMap>> snapshot_;  // pinned for the current frame
  std::unordered_map<LandmarkId, Landmark> pending_;        // created here, not yet in a map version
  // Keyframes sent to mapping that the pinned snapshot does not hold yet. ORB-SLAM2's tracker sees its new
  // keyframe at once; reading these alongside the snapshot gives the same decisions however far behind
  // the mapping thread is (without it, the frame after a keyframe chose the previous reference keyframe).
  // Under load the mapping thread may hold several of them; the tracker's decisions (reference keyframe,
  // local map, keyframe need, relocalisation candidates) must not depend on how far behind it is.
  struct InFlightKeyframe {
    SampleId id;
    SE3 T_world_camera;  // as sent, moved by loop corrections since
    std::shared_ptr<const FeatureSet> features;
    std::vector<LandmarkId> landmarks;                    // per feature
    std::unordered_map<LandmarkId, std::uint32_t> found;  // found counts sent with it, not yet in the map's
  };
  std::vector<InFlightKeyframe> in_flight_;  // oldest first
  void forgetLandedKeyframes();
  // Frames that found the landmark: the map's count, what in-flight keyframes carry and what this tracker
  // has counted since its last keyframe.
  std::uint32_t foundCount(LandmarkId id) const;
  std::optional<FrameState> last_;
  std::optional<StampedPose> before_last_pose_;
  SampleId reference_keyframe_;
  int frames_since_keyframe_ = 0;
  int frames_since_relocalisation_ = 1000;
  int lost_frames_ = 0;  // consecutive
  std::string relocalisation_failure_;
  // Found/visible counts since the last keyframe (sent with it), dense by landmark id because ids are
  // dense: the per-candidate update is an index, not a hash. `touched` lists what to send and reset.
  struct RecentStatistics {
    std::vector<std::uint32_t> visible, found;
    std::vector<LandmarkId> touched;
    void grow(std::size_t n) {
      if (visible.size() < n) visible.resize(n, 0), found.resize(n, 0);
    }
    void touch(LandmarkId id) {
      if (visible[id.value] == 0 && found[id.value] == 0) touched.push_back(id);
    }
    void addVisible(LandmarkId id) {
      touch(id);
      ++visible[id.value];
    }
    void addFound(LandmarkId id) {
      touch(id);
      ++found[id.value];
      visible[id.value] = std::max(visible[id.value], found[id.value]);
    }
    std::uint32_t foundOf(LandmarkId id) const { return id.value < found.size() ? found[id.value] : 0; }
    void clear() {
      for (const LandmarkId id : touched)
        visible[id.value] = found[id.value] = 0;
      touched.clear();
    }
    std::vector<LandmarkStatistics> drain() {
      std::vector<LandmarkStatistics> out;
      out.reserve(touched.size());
      for (const LandmarkId id : touched)
        out.push_back({id, visible[id.value], found[id.value]});
      clear();
      return out;
    }
  };
  RecentStatistics statistics_;
  std::vector<std::uint64_t> local_mark_;  // per landmark id: frame it was last gathered
  std::uint64_t frame_counter_ = 0;
};

}  // namespace modslam
