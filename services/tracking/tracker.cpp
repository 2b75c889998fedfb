#include "services/tracking/tracker.hpp"

#include <algorithm>
#include <cmath>
#include <future>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "components/place_recognition/place_scoring.hpp"
#include "core/composition/descriptor_contract.hpp"
#include "core/logging/log.hpp"
#include "core/timing/stopwatch.hpp"

namespace modslam {

namespace {

bool inFrustum(const Landmark& lm, const SE3& T_camera_world, const Eigen::Vector3d& centre,
               const PinholeCamera& camera) {
  const Eigen::Vector3d p = T_camera_world * lm.position_world;
  const auto pixel = camera.project(p);
  if (!pixel || !camera.isInImage(*pixel)) return false;
  const Eigen::Vector3d ray = lm.position_world - centre;
  const double distance = ray.norm();
  if (lm.max_distance > 0 && (distance > 1.2 * lm.max_distance || distance < 0.8 * lm.min_distance))
    return false;
  return ray.dot(lm.mean_viewing_direction) >= 0.5 * distance;
}

}  // namespace

TrackingSlots TrackingSlots::fromComposition(Composition& c, const ComponentRegistry& r,
                                             const CameraCalibration& calibration) {
  refuseGroupCopiesOfSharedSlots(c, "tracking");
  TrackingSlots s;
  s.features = FeatureSlots::fromComposition(c, r, calibration);
  s.motion = r.create<XComponent<MotionPredictionInput>>(c.slot("tracking", "motion"));
  s.matcher =
      r.create<CComponent<ProjectionMatchInput, C2FeatureLandmark>>(c.slot(kFeaturesSection, "matcher"));
  s.pose = r.create<XComponent<PoseOptimizationInput>>(c.slot(kFeaturesSection, "pose"));
  s.relocalizer = r.create<XComponent<RelocalizationInput>>(c.slot("tracking", "relocalizer"));
  s.landmarks = r.create<XComponent<DepthLandmarkInput, LandmarkEstimates>>(c.slot("tracking", "landmarks"));
  s.keyframes = r.create<DMComponent<KeyframeDecisionInput>>(c.slot("tracking", "keyframes"));

  // The descriptor contract, before any frame: every slot is asked, those that compare no descriptors
  // accept any kind.
  const auto consumer = [&](const std::string& section, const char* slot, const Component* instance) {
    return DescriptorConsumer{section + "." + slot,
                              instance ? c.slot(section, slot).component : std::string(), instance};
  };
  const SlotConfig extractor = c.slot(kFeaturesSection, "extractor");
  checkDescriptorContract(
      producedDescriptors(extractor.path, extractor.component, *s.features.extractor),
      {consumer(kFeaturesSection, "stereo_depth", s.features.stereo_depth.get()),
       consumer(kFeaturesSection, "rgbd_depth", s.features.rgbd_depth.get()),
       consumer("tracking", "motion", s.motion.get()), consumer(kFeaturesSection, "matcher", s.matcher.get()),
       consumer(kFeaturesSection, "pose", s.pose.get()),
       consumer("tracking", "relocalizer", s.relocalizer.get()),
       consumer("tracking", "landmarks", s.landmarks.get()),
       consumer("tracking", "keyframes", s.keyframes.get())});
  return s;
}

TrackingSettings TrackingSettings::fromParameters(Parameters& p) {
  TrackingSettings s;
  const auto positive = [](const int& v) { return v > 0; };
  const auto positive_f = [](const float& v) { return v > 0; };
  s.min_initial_depth_features =
      p.get<int>("min_initial_depth_features", s.min_initial_depth_features, positive, "positive");
  s.last_frame_radius = p.get<float>("last_frame_radius", s.last_frame_radius, positive_f, "positive");
  s.local_map_radius = p.get<float>("local_map_radius", s.local_map_radius, positive_f, "positive");
  s.wide_search_factor = p.get<float>(
      "wide_search_factor", s.wide_search_factor, [](const float& v) { return v >= 1; }, "at least 1");
  s.min_motion_matches = p.get<int>("min_motion_matches", s.min_motion_matches, positive, "positive");
  s.min_tracking_inliers = p.get<int>("min_tracking_inliers", s.min_tracking_inliers, positive, "positive");
  s.min_relocalised_inliers =
      p.get<int>("min_relocalised_inliers", s.min_relocalised_inliers, positive, "positive");
  s.relocalisation_candidates =
      p.get<int>("relocalisation_candidates", s.relocalisation_candidates, positive, "positive");
  s.local_keyframes = p.get<int>("local_keyframes", s.local_keyframes, positive, "positive");
  s.reference_min_found = p.get<int>("reference_min_found", s.reference_min_found, positive, "positive");
  s.min_frame_depth_features =
      p.get<int>("min_frame_depth_features", s.min_frame_depth_features, positive, "positive");
  s.close_depth_baselines = p.get<double>(
      "close_depth_baselines", s.close_depth_baselines, [](const double& v) { return v > 0; }, "positive");
  s.new_map_after_lost_frames = p.get<int>(
      "new_map_after_lost_frames", s.new_map_after_lost_frames, [](const int& v) { return v >= 0; },
      "non-negative");
  return s;
}

Tracker::Tracker(TrackingSlots slots, TrackingSettings settings, const CameraCalibration& calibration,
                 const MapStore& map, BoundedQueue<MapChange>& keyframe_queue,
                 IdAllocator<SampleId>& sample_ids, IdAllocator<LandmarkId>& landmark_ids,
                 const std::atomic<bool>& mapping_busy, PlaceRecognition place_recognition)
    : slots_(std::move(slots)),
      settings_(settings),
      map_(map),
      keyframe_queue_(keyframe_queue),
      mapping_busy_(mapping_busy),
      sample_ids_(sample_ids),
      landmark_ids_(landmark_ids),
      place_recognition_(std::move(place_recognition)),
      features_(slots_.features, calibration) {}

const Landmark* Tracker::findLandmark(LandmarkId id) const {
  if (snapshot_)
    if (const MapPoint* point = snapshot_->value.points.find(id)) return &point->landmark;
  const auto it = pending_.find(id);
  return it == pending_.end() ? nullptr : &it->second;
}

std::optional<Tracker::KeyframeView> Tracker::findKeyframe(SampleId id) const {
  if (!id.valid()) return std::nullopt;
  if (snapshot_)
    if (const auto keyframe = snapshot_->value.keyframe(id))
      // The snapshot holds the keyframe for as long as the tracker pins it.
      return KeyframeView{id, keyframe->sample.T_world_camera, keyframe->sample.features.get(),
                          keyframe->landmarks.get()};
  for (const InFlightKeyframe& keyframe : in_flight_)
    if (keyframe.id == id)
      return KeyframeView{id, keyframe.T_world_camera, keyframe.features.get(), &keyframe.landmarks};
  return std::nullopt;
}

std::uint32_t Tracker::foundCount(LandmarkId id) const {
  std::uint32_t found = statistics_.foundOf(id);
  // The landmark's own count as created or last stored: from the map once it has landed, else from the
  // waiting keyframe that created it (without it, a keyframe decision made while mapping lags would see
  // every new landmark found once less than a prompt mapper shows it).
  const MapPoint* point = snapshot_ ? snapshot_->value.points.find(id) : nullptr;
  if (point)
    found += point->landmark.found_count;
  else if (const auto pending = pending_.find(id); pending != pending_.end())
    found += pending->second.found_count;
  for (const InFlightKeyframe& keyframe : in_flight_)
    if (const auto it = keyframe.found.find(id); it != keyframe.found.end()) found += it->second;
  return found;
}

// A keyframe has landed once the map's newest keyframe is it or a later one (mapping applies them in order).
void Tracker::forgetLandedKeyframes() {
  const SampleId landed = snapshot_->value.newest_keyframe;
  if (!landed.valid()) return;
  std::erase_if(in_flight_, [&](const InFlightKeyframe& keyframe) { return keyframe.id <= landed; });
  // A pending landmark is done with once its keyframe has landed: the map holds it, or mapping has already
  // culled or fused it away.
  std::erase_if(pending_, [&](const auto& entry) { return entry.second.reference_sample <= landed; });
}

double Tracker::maxStereoDepth() const {
  return features_.stereo() ? settings_.close_depth_baselines * features_.baseline()
                            : std::numeric_limits<double>::infinity();
}

int Tracker::optimisePose(FrameState& frame, const CorrespondenceSet<C2FeatureLandmark>& matches) {
  PoseOptimizationInput input;
  input.features = frame.features.get();
  input.matches = &matches;
  input.camera = features_.camera();
  input.bf = features_.bf();
  input.max_stereo_depth = maxStereoDepth();
  input.initial_T_world_camera = frame.T_world_camera;
  input.landmark_positions.reserve(matches.size());
  for (const auto& m : matches)
    input.landmark_positions.push_back(findLandmark(m.landmark)->position_world);
  const SamplePoseEstimate estimate = estimatePose(input);
  std::fill(frame.landmarks.begin(), frame.landmarks.end(), LandmarkId());
  if (!estimate.valid) return 0;
  frame.T_world_camera = estimate.T_world_camera.pose;
  for (std::size_t i = 0; i < matches.size(); ++i)
    if (estimate.inlier_mask[i]) frame.landmarks[matches.items[i].feature] = matches.items[i].landmark;
  return static_cast<int>(estimate.inliers);
}

bool Tracker::trackMotion(FrameState& frame, std::string& reason) {
  const auto prediction = slots_.motion->estimate(
      {StampedPose{last_->stamp, last_->T_world_camera}, before_last_pose_, frame.stamp});
  if (prediction.valid) {
    if (trackLastFrame(frame, prediction.T_world_camera.pose, settings_.last_frame_radius)) return true;
    reason = "too few matches with the last frame";
  } else {
    reason = prediction.failure_reason;
  }
  // No usable motion prior (just initialised or relocalised, or a sudden turn or jolt): match descriptors
  // with the last frame and the reference keyframe, as ORB-SLAM2 tracks its reference keyframe.
  std::string without_prior;
  if (trackWithoutPrior(frame, without_prior)) {
    log::get("tracking")->debug("{:.3f} s: {}; tracked by descriptor matching", frame.stamp, reason);
    return true;
  }
  reason += "; " + without_prior;
  log::get("tracking")->debug("{:.3f} s: {}", frame.stamp, reason);
  // Then the projection search around the last pose (or the prediction), widened.
  const SE3 centre = prediction.valid ? prediction.T_world_camera.pose : last_->T_world_camera;
  if (trackLastFrame(frame, centre, settings_.last_frame_radius * settings_.wide_search_factor)) return true;
  reason += "; too few matches in the widened search";
  return false;
}

bool Tracker::trackWithoutPrior(FrameState& frame, std::string& reason) {
  RelocalizationInput input = relocalisationInput(frame);
  input.candidates.push_back(
      relocalisationCandidate(SampleId(), *last_->features, last_->landmarks));  // the last frame
  const auto reference = findKeyframe(reference_keyframe_);
  if (reference)
    input.candidates.push_back(
        relocalisationCandidate(reference->id, *reference->features, *reference->landmarks));
  const SamplePoseEstimate estimate = slots_.relocalizer->estimate(input);
  if (!estimate.valid) {
    reason = "descriptor matching with the last frame and reference keyframe: " + estimate.failure_reason;
    return false;
  }
  frame.T_world_camera = estimate.T_world_camera.pose;
  std::fill(frame.landmarks.begin(), frame.landmarks.end(), LandmarkId());
  return true;
}

bool Tracker::trackLastFrame(FrameState& frame, const SE3& predicted, float radius) {
  std::vector<ProjectionCandidate> candidates;
  for (FeatureIndex i = 0; i < last_->landmarks.size(); ++i) {
    const Landmark* lm = last_->landmarks[i].valid() ? findLandmark(last_->landmarks[i]) : nullptr;
    if (!lm) continue;
    ProjectionCandidate c = projectionCandidate(*lm);
    c.previous_octave = last_->features->keypoints[i].octave;
    c.previous_angle_deg = last_->features->keypoints[i].angle_deg;
    candidates.push_back(c);
  }
  frame.T_world_camera = predicted;
  ProjectionMatchInput input{frame.features.get(),
                             &frame.grid,
                             &features_.camera(),
                             features_.bf(),
                             predicted,
                             &candidates,
                             nullptr,
                             radius};
  auto matches = matchByProjection(input);
  if (static_cast<int>(matches.size()) < settings_.min_motion_matches) {
    input.radius *= 2;  // a sudden acceleration: search wider before giving up
    matches = matchByProjection(input);
  }
  if (static_cast<int>(matches.size()) < settings_.min_motion_matches) return false;
  return optimisePose(frame, matches) >= 10;
}

int Tracker::trackLocalMap(FrameState& frame, float radius, int& match_count,
                           const std::vector<SampleId>& seeds) {
  const KeyframeMap& map = snapshot_->value;
  ++frame_counter_;
  if (local_mark_.size() < landmark_ids_.allocated()) local_mark_.resize(landmark_ids_.allocated() + 1024, 0);
  statistics_.grow(local_mark_.size());

  // Local keyframes: those observing what the frame already tracks, then their strongest neighbours.
  std::unordered_map<SampleId, int> observing;
  for (const LandmarkId id : frame.landmarks) {
    if (!id.valid()) continue;
    local_mark_[id.value] = frame_counter_;
    if (const MapPoint* point = map.points.find(id))
      for (const auto& obs : point->observations)
        ++observing[obs.sample];
  }
  // Keyframes on their way into the map observe what they were sent with.
  for (const InFlightKeyframe& keyframe : in_flight_)
    for (const LandmarkId id : keyframe.landmarks)
      if (id.valid() && id.value < local_mark_.size() && local_mark_[id.value] == frame_counter_)
        ++observing[keyframe.id];
  std::vector<std::pair<int, SampleId>> ranked;
  for (const auto& [id, count] : observing)
    ranked.emplace_back(count, id);
  std::sort(ranked.begin(), ranked.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : a.second < b.second;
  });
  std::vector<SampleId> local;
  for (const auto& [count, id] : ranked)
    local.push_back(id);
  // Without tracked landmarks (just relocalised, or posed by descriptor matching) the neighbourhood starts
  // from the keyframes given, else from the reference keyframe.
  if (local.empty()) local = seeds;
  if (local.empty() && reference_keyframe_.valid()) local.push_back(reference_keyframe_);
  if (!ranked.empty()) reference_keyframe_ = ranked.front().second;
  const std::size_t direct = local.size();
  for (std::size_t k = 0; k < direct && int(local.size()) < settings_.local_keyframes; ++k) {
    const auto keyframe = map.keyframe(local[k]);
    if (!keyframe) continue;
    for (std::size_t n = 0; n < std::min<std::size_t>(10, keyframe->covisible.size()); ++n) {
      const SampleId neighbour = keyframe->covisible[n].id;
      if (std::find(local.begin(), local.end(), neighbour) == local.end()) local.push_back(neighbour);
    }
    if (keyframe->parent.valid() && std::find(local.begin(), local.end(), keyframe->parent) == local.end())
      local.push_back(keyframe->parent);
  }
  if (local.size() > std::size_t(settings_.local_keyframes)) local.resize(settings_.local_keyframes);

  const SE3 T_camera_world = frame.T_world_camera.inverse();
  const Eigen::Vector3d centre = frame.T_world_camera.translation();
  std::vector<ProjectionCandidate> candidates;
  const auto consider = [&](const Landmark& lm) {
    if (lm.id.value >= local_mark_.size() || local_mark_[lm.id.value] == frame_counter_) return;
    local_mark_[lm.id.value] = frame_counter_;
    if (!inFrustum(lm, T_camera_world, centre, features_.camera())) return;
    statistics_.addVisible(lm.id);
    candidates.push_back(projectionCandidate(lm));
  };
  for (const SampleId id : local) {
    const auto keyframe = findKeyframe(id);
    if (!keyframe) continue;
    for (const LandmarkId lid : *keyframe->landmarks)
      if (lid.valid())
        if (const Landmark* landmark = findLandmark(lid)) consider(*landmark);
  }
  for (const auto& [id, lm] : pending_)
    consider(lm);

  std::vector<bool> taken(frame.features->size(), false);
  CorrespondenceSet<C2FeatureLandmark> all;
  for (FeatureIndex i = 0; i < frame.landmarks.size(); ++i)
    if (frame.landmarks[i].valid()) {
      taken[i] = true;
      all.items.push_back({i, frame.landmarks[i], 0});
    }
  const ProjectionMatchInput input{frame.features.get(),
                                   &frame.grid,
                                   &features_.camera(),
                                   features_.bf(),
                                   frame.T_world_camera,
                                   &candidates,
                                   &taken,
                                   radius};
  const auto found = matchByProjection(input);
  all.items.insert(all.items.end(), found.items.begin(), found.items.end());
  match_count = static_cast<int>(all.size());
  const int inliers = optimisePose(frame, all);
  for (const LandmarkId id : frame.landmarks)
    if (id.valid()) {
      statistics_.addFound(id);
    }
  return inliers;
}

std::vector<SampleId> Tracker::relocalisationCandidates(const FrameState& frame) const {
  const KeyframeMap& map = snapshot_->value;
  std::vector<SampleId> out;
  const auto add = [&](SampleId id) {
    if (int(out.size()) < settings_.relocalisation_candidates && findKeyframe(id) &&
        std::find(out.begin(), out.end(), id) == out.end())
      out.push_back(id);
  };
  if (place_recognition_.versions) {
    const auto published = place_recognition_.versions->latest();
    const VocabularyVersion& vocabulary = *published->value.vocabulary;
    const KeyframeIndex& index = published->value.index->value;
    const BowVector bow = vocabulary.bagOfWords(vocabulary.quantise(*frame.features));
    const auto shared = place_recognition_.lookup->match({&index, &bow});
    for (const PlaceCandidate& candidate : scorePlaces(map, index, bow, shared, {}, {}))
      add(candidate.keyframe);
  }
  // The newest keyframes as well, those still on their way into the map first: loop closing adds a
  // keyframe to its database only after mapping, so the place just left may not be in it yet.
  for (auto it = in_flight_.rbegin(); it != in_flight_.rend(); ++it)
    add(it->id);
  for (std::uint64_t id = map.newest_keyframe.value + 1;
       id-- > 0 && int(out.size()) < settings_.relocalisation_candidates;)
    add(SampleId(id));
  return out;
}

RelocalizationCandidate Tracker::relocalisationCandidate(SampleId id, const FeatureSet& features,
                                                         const std::vector<LandmarkId>& landmarks) const {
  RelocalizationCandidate candidate;
  candidate.id = id;
  candidate.features = &features;
  candidate.landmark_world.resize(landmarks.size());
  for (std::size_t i = 0; i < landmarks.size(); ++i)
    if (landmarks[i].valid())
      if (const Landmark* landmark = findLandmark(landmarks[i]))
        candidate.landmark_world[i] = landmark->position_world;
  return candidate;
}

RelocalizationInput Tracker::relocalisationInput(const FrameState& frame) const {
  RelocalizationInput input;
  input.frame = frame.features.get();
  input.camera = features_.camera();
  input.bf = features_.bf();
  input.max_stereo_depth = maxStereoDepth();
  return input;
}

bool Tracker::relocalise(FrameState& frame) {
  if (!snapshot_->value.newest_keyframe.valid() && in_flight_.empty()) return false;
  RelocalizationInput input = relocalisationInput(frame);
  std::vector<SampleId> seeds;
  for (const SampleId id : relocalisationCandidates(frame)) {
    // The views point into the pinned snapshot or in_flight_, both unchanged until the next frame.
    const auto keyframe = findKeyframe(id);
    seeds.push_back(id);
    input.candidates.push_back(relocalisationCandidate(id, *keyframe->features, *keyframe->landmarks));
  }
  const SamplePoseEstimate estimate = slots_.relocalizer->estimate(input);
  if (!estimate.valid) {
    relocalisation_failure_ = estimate.failure_reason;
    return false;
  }
  frame.T_world_camera = estimate.T_world_camera.pose;
  std::fill(frame.landmarks.begin(), frame.landmarks.end(), LandmarkId());
  int matches = 0;
  const int inliers = trackLocalMap(frame, settings_.local_map_radius * 3, matches, seeds);
  if (inliers >= settings_.min_relocalised_inliers) return true;
  relocalisation_failure_ = "pose found, but only " + std::to_string(inliers) + " local-map inliers";
  return false;
}

void Tracker::insertKeyframe(FrameState& frame, TrackingResult& result) {
  std::vector<bool> taken(frame.features->size());
  for (std::size_t i = 0; i < taken.size(); ++i)
    taken[i] = frame.landmarks[i].valid();
  const LandmarkEstimates created = slots_.landmarks->estimate(
      {frame.features.get(), &features_.camera(), features_.baseline(), frame.T_world_camera, &taken});

  KeyframeInsertion insertion;
  insertion.sample.id = sample_ids_.next();
  insertion.sample.stamp = frame.stamp;
  insertion.sample.features = frame.features;
  insertion.sample.T_world_camera = frame.T_world_camera;
  insertion.correction_epoch = correction_epoch_;
  for (FeatureIndex i = 0; i < frame.landmarks.size(); ++i)
    if (frame.landmarks[i].valid()) insertion.observed.push_back({i, frame.landmarks[i], 0});

  const Eigen::Vector3d centre = frame.T_world_camera.translation();
  const ScalePyramid& pyramid = frame.features->pyramid;
  for (const auto& estimate : created.landmarks) {
    Landmark lm;
    lm.id = landmark_ids_.next();
    lm.position_world = estimate.position_world;
    lm.descriptor = frame.features->descriptors.row(static_cast<int>(estimate.feature));
    const Eigen::Vector3d ray = estimate.position_world - centre;
    const double distance = ray.norm();
    const int octave = frame.features->keypoints[estimate.feature].octave;
    // The distances at which the pyramid can re-detect it: from the finest to the coarsest level.
    lm.max_distance = distance * pyramid.scale[octave];
    lm.min_distance = lm.max_distance / pyramid.scale[pyramid.levels - 1];
    lm.mean_viewing_direction = ray / distance;
    lm.reference_sample = insertion.sample.id;
    insertion.created.push_back({lm, estimate.feature});
    pending_.emplace(lm.id, lm);
    frame.landmarks[estimate.feature] = lm.id;
  }

  MapChange change;
  change.insertions.push_back(std::move(insertion));
  change.statistics = statistics_.drain();
  const SampleId id = change.insertions.front().sample.id;
  InFlightKeyframe in_flight{id, frame.T_world_camera, frame.features, frame.landmarks, {}};
  for (const LandmarkStatistics& statistics : change.statistics)
    if (statistics.found > 0) in_flight.found.emplace(statistics.landmark, statistics.found);
  if (!keyframe_queue_.push(std::move(change))) {
    log::get("tracking")->warn("keyframe {} not sent: the mapping queue is closed", id.value);
    return;
  }
  in_flight_.push_back(std::move(in_flight));
  reference_keyframe_ = id;
  frames_since_keyframe_ = 0;
  result.keyframe = true;
  result.keyframe_id = id;
}

void Tracker::decideKeyframe(FrameState& frame, TrackingResult& result, int inliers) {
  KeyframeDecisionInput input;
  input.frames_since_keyframe = frames_since_keyframe_;
  input.tracked_landmarks = inliers;
  input.mapping_idle = keyframe_queue_.depth() == 0 && !mapping_busy_.load(std::memory_order_relaxed);
  const auto reference = findKeyframe(reference_keyframe_);
  if (!reference) return;  // culled between two frames: the next local map names another reference
  for (const LandmarkId id : *reference->landmarks)
    if (id.valid() && findLandmark(id) && foundCount(id) >= std::uint32_t(settings_.reference_min_found))
      ++input.reference_tracked_landmarks;
  const double close = settings_.close_depth_baselines * features_.baseline();
  for (FeatureIndex i = 0; i < frame.features->size(); ++i)
    if (frame.features->hasDepth(i) && frame.features->depth[i] < close)
      (frame.landmarks[i].valid() ? input.close_tracked : input.close_untracked)++;
  const DataSetChange decision = slots_.keyframes->decide(input);
  if (decision.insert_current_sample) {
    insertKeyframe(frame, result);
    if (result.keyframe) result.reason = decision.reason;
  }
}

void Tracker::initialise(FrameState& frame, TrackingResult& result) {
  const int with_depth = result.depth_features;
  if (with_depth < settings_.min_initial_depth_features) {
    result.reason = "waiting for a frame with " + std::to_string(settings_.min_initial_depth_features) +
                    " features with depth (this one has " + std::to_string(with_depth) + ")";
    return;
  }
  frame.T_world_camera = SE3();
  insertKeyframe(frame, result);
  result.state = state_;
  if (!result.keyframe) return;
  state_ = result.state = TrackingState::kOk;
  result.pose_valid = true;
  result.inliers = with_depth;
  result.T_world_camera = features_.toCalibratedCamera(frame.T_world_camera);
  describeReference(frame, result);
  before_last_pose_.reset();
  last_ = std::move(frame);
}

void Tracker::startInLoadedMap() {
  state_ = TrackingState::kLost;
  relocalisation_failure_ = "not yet relocalised in the loaded map";
}

void Tracker::declareLost(TrackingResult& result, const std::string& reason) {
  // Log the transition, not every lost frame, so a long outage does not flood the log.
  if (state_ != TrackingState::kLost)
    log::get("tracking")->warn("frame {} ({:.3f} s): LOST: {}", result.sequence, result.stamp, reason);
  state_ = result.state = TrackingState::kLost;
  result.reason = reason;
  before_last_pose_.reset();
  ++lost_frames_;
}

void Tracker::describeReference(const FrameState& frame, TrackingResult& result) const {
  const auto reference = findKeyframe(reference_keyframe_);
  if (!reference) return;
  result.reference_keyframe = reference_keyframe_;
  result.T_reference_camera = reference->T_world_camera.inverse() * frame.T_world_camera;
}

// A loop correction moved the map: the tracker's own state moves with the keyframe it tracks against, so
// the next frame is predicted in the corrected map (its pose jumps by the correction, and only by it).
void Tracker::followLoopCorrections() {
  const KeyframeMap& map = snapshot_->value;
  if (map.correction_epoch == correction_epoch_) return;
  for (const auto& record : map.corrections) {
    if (record->epoch <= correction_epoch_) continue;
    const SE3 delta =
        record->deltaOf(reference_keyframe_.valid() ? reference_keyframe_ : map.newest_keyframe, map);
    double moved = 0;
    if (last_) {
      const SE3 corrected = delta * last_->T_world_camera;
      moved = (corrected.translation() - last_->T_world_camera.translation()).norm();
      last_->T_world_camera = corrected;
    }
    if (before_last_pose_) before_last_pose_->T_world_camera = delta * before_last_pose_->T_world_camera;
    for (auto& [id, landmark] : pending_)
      landmark.position_world = delta * landmark.position_world;
    for (InFlightKeyframe& keyframe : in_flight_)
      keyframe.T_world_camera = delta * keyframe.T_world_camera;
    log::get("tracking")
        ->info("following loop correction {}: the tracked pose moves {:.3f} m", record->epoch, moved);
  }
  correction_epoch_ = map.correction_epoch;
}

TrackingResult Tracker::track(TracedFrame traced) {
  matching_ms_ = pose_optimisation_ms_ = 0;
  TrackingResult result = trackFrame(std::move(traced));
  result.matching_ms = matching_ms_;
  result.pose_optimisation_ms = pose_optimisation_ms_;
  return result;
}

CorrespondenceSet<C2FeatureLandmark> Tracker::matchByProjection(const ProjectionMatchInput& input) {
  Stopwatch watch;
  auto matches = slots_.matcher->match(input);
  matching_ms_ += watch.lapMs();
  return matches;
}

SamplePoseEstimate Tracker::estimatePose(const PoseOptimizationInput& input) {
  Stopwatch watch;
  auto estimate = slots_.pose->estimate(input);
  pose_optimisation_ms_ += watch.lapMs();
  return estimate;
}

TrackingResult Tracker::trackFrame(TracedFrame traced) {
  TrackingResult result;
  result.stamp = stampOf(traced.frame);
  result.sequence = std::visit([](const auto& f) { return f.sequence; }, traced.frame);
  result.trace = traced.trace;
  snapshot_ = map_.snapshot();
  result.map_version = snapshot_->version;
  followLoopCorrections();
  forgetLandedKeyframes();

  std::string error;
  FrameState frame;
  frame.stamp = result.stamp;
  try {
    frame.features = features_.extract(traced.frame, error);
  } catch (const std::exception& e) {
    error = e.what();
  }
  result.trace.stamp(Stage::kFeaturesDone);
  if (!frame.features) {
    // Unusable input is not a tracking failure: the state stays, the next good frame continues from it.
    result.state = state_;
    result.reason = "rejected frame: " + error;
    result.input_rejected = true;
    return result;
  }
  result.features = static_cast<int>(frame.features->size());
  for (FeatureIndex i = 0; i < frame.features->size(); ++i)
    result.depth_features += frame.features->hasDepth(i);
  if (state_ != TrackingState::kNotInitialised && result.features < settings_.min_motion_matches) {
    declareLost(result, "only " + std::to_string(result.features) + " features (dark or texture-less image)");
    return result;
  }
  // An RGB-D frame without depth is a sensor fault; tracking it monocularly would let keyframes without new
  // landmarks into the map, so the frame is declared lost instead.
  if (state_ != TrackingState::kNotInitialised && !features_.stereo() &&
      result.depth_features < settings_.min_frame_depth_features) {
    declareLost(result, "only " + std::to_string(result.depth_features) + " features have valid depth");
    return result;
  }
  frame.grid = FeatureGrid(*frame.features, features_.camera().width(), features_.camera().height());
  frame.landmarks.assign(frame.features->size(), LandmarkId());

  if (state_ == TrackingState::kNotInitialised && localization()) {
    result.state = state_;
    result.reason = "localisation mode: no map to localise in (load one, or switch to mapping)";
    return result;
  }
  if (state_ == TrackingState::kNotInitialised) {
    initialise(frame, result);
    return result;
  }

  bool tracked = false;
  bool relocalised = false;
  if (state_ == TrackingState::kOk || state_ == TrackingState::kRelocalised)
    tracked = trackMotion(frame, result.reason);
  if (!tracked) {
    relocalised = relocalise(frame);
    tracked = relocalised;
    if (!relocalised)
      result.reason +=
          (result.reason.empty() ? "" : "; ") + ("relocalisation failed: " + relocalisation_failure_);
  }
  result.trace.stamp(Stage::kMotionTracked);

  int inliers = 0;
  if (tracked) {
    int matches = 0;
    const float radius =
        frames_since_relocalisation_ < 2 ? settings_.local_map_radius * 2 : settings_.local_map_radius;
    inliers = trackLocalMap(frame, radius, matches);
    result.matches = matches;
    const int needed = frames_since_relocalisation_ < 30 ? settings_.min_relocalised_inliers
                                                         : settings_.min_tracking_inliers;
    if (inliers < needed) {
      tracked = false;
      result.reason = "only " + std::to_string(inliers) + " inliers after local-map tracking (need " +
                      std::to_string(needed) + ")";
    }
  }
  result.trace.stamp(Stage::kLocalMapTracked);
  result.inliers = inliers;

  if (!tracked && !relocalised && settings_.new_map_after_lost_frames > 0 && !localization() &&
      lost_frames_ + 1 >= settings_.new_map_after_lost_frames &&
      result.depth_features >= settings_.min_initial_depth_features) {
    log::get("tracking")
        ->warn(
            "frame {} ({:.3f} s): lost for {} frames and not relocalised ({}): a new map starts here; loop "
            "closing merges it with the others where it finds a loop between them",
            result.sequence, result.stamp, lost_frames_ + 1, result.reason);
    frame.landmarks.assign(frame.features->size(), LandmarkId());
    initialise(frame, result);
    if (result.pose_valid) {
      result.reason = "new map: lost for " + std::to_string(lost_frames_ + 1) + " frames";
      maps_started_.fetch_add(1, std::memory_order_relaxed);
      lost_frames_ = 0;
      return result;
    }
  }
  if (!tracked) {
    declareLost(result, result.reason);
    return result;
  }
  lost_frames_ = 0;
  if (relocalised) {
    log::get("tracking")
        ->info("frame {} ({:.3f} s): relocalised with {} inliers", result.sequence, result.stamp, inliers);
    frames_since_relocalisation_ = 0;
  } else {
    ++frames_since_relocalisation_;
  }
  state_ = relocalised ? TrackingState::kRelocalised : TrackingState::kOk;
  ++frames_since_keyframe_;
  result.reason.clear();
  if (localization())
    statistics_.clear();  // the map's statistics are the map's: localising does not change them
  else
    decideKeyframe(frame, result, inliers);
  result.trace.stamp(Stage::kKeyframeDecided);

  result.state = state_;
  result.pose_valid = true;
  result.T_world_camera = features_.toCalibratedCamera(frame.T_world_camera);
  describeReference(frame, result);
  before_last_pose_ = StampedPose{last_->stamp, last_->T_world_camera};
  if (relocalised) before_last_pose_.reset();
  last_ = std::move(frame);
  return result;
}

}  // namespace modslam
