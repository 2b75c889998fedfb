#include "services/mapping/local_mapper.hpp"

#include <algorithm>
#include <unordered_map>
#include <unordered_set>

#include "core/composition/descriptor_contract.hpp"
#include "core/logging/log.hpp"
#include "core/timing/stopwatch.hpp"
#include "services/mapping/adjustment_problem.hpp"

namespace modslam {

namespace {

bool observes(const MapPoint& point, SampleId keyframe) {
  return std::any_of(point.observations.begin(), point.observations.end(),
                     [&](const C5LandmarkSample& o) { return o.sample == keyframe; });
}

// The median depth of a keyframe's landmarks in its own camera: the scale a monocular baseline is judged by.
double medianLandmarkDepth(const Keyframe& keyframe, const KeyframeMap& map) {
  const SE3 T_camera_world = keyframe.sample.T_world_camera.inverse();
  std::vector<double> depths;
  for (const LandmarkId id : *keyframe.landmarks)
    if (const MapPoint* point = map.points.find(id))
      depths.push_back((T_camera_world * point->landmark.position_world).z());
  if (depths.empty()) return 0;
  std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
  return depths[depths.size() / 2];
}

}  // namespace

MappingSlots MappingSlots::fromComposition(Composition& c, const ComponentRegistry& r,
                                           const DescriptorKind& descriptors, bool insertion_only) {
  MappingSlots s;
  s.store = r.create<KeyframeMapStorage>(c.slot("mapping", "store"));
  const auto optional = [&]<class Interface>(std::shared_ptr<Interface>& slot, const char* name) {
    if (c.hasSlot("mapping", name)) slot = r.create<Interface>(c.slot("mapping", name));
  };
  optional(s.landmark_culler, "landmark_culling");
  optional(s.epipolar_matcher, "triangulation_matcher");
  optional(s.triangulator, "triangulator");
  optional(s.fuser, "fuser");
  optional(s.bundle_adjuster, "bundle_adjuster");
  optional(s.keyframe_culler, "keyframe_culling");
  if (bool(s.epipolar_matcher) != bool(s.triangulator))
    throw ConfigError("mapping: triangulation_matcher and triangulator come together (one has no use alone)");
  const auto consumer = [&](const char* slot, const Component* instance) {
    return DescriptorConsumer{"mapping." + std::string(slot),
                              instance ? c.slot("mapping", slot).component : std::string(), instance};
  };
  checkDescriptorContract(
      descriptors, {consumer("store", s.store.get()), consumer("landmark_culling", s.landmark_culler.get()),
                    consumer("triangulation_matcher", s.epipolar_matcher.get()),
                    consumer("triangulator", s.triangulator.get()), consumer("fuser", s.fuser.get()),
                    consumer("bundle_adjuster", s.bundle_adjuster.get()),
                    consumer("keyframe_culling", s.keyframe_culler.get())});
  if (insertion_only) s = MappingSlots{s.store, {}, {}, {}, {}, {}, {}};
  return s;
}

MappingSettings MappingSettings::fromParameters(Parameters& p) {
  MappingSettings s;
  const auto non_negative = [](const int& v) { return v >= 0; };
  s.triangulation_neighbours =
      p.get<int>("triangulation_neighbours", s.triangulation_neighbours, non_negative, "non-negative");
  s.fusion_neighbours = p.get<int>("fusion_neighbours", s.fusion_neighbours, non_negative, "non-negative");
  s.fusion_second_neighbours =
      p.get<int>("fusion_second_neighbours", s.fusion_second_neighbours, non_negative, "non-negative");
  s.local_window_keyframes =
      p.get<int>("local_window_keyframes", s.local_window_keyframes, non_negative, "non-negative");
  s.thread_priority = p.get<std::string>(
      "thread_priority", s.thread_priority,
      [](const std::string& v) { return v == "idle" || v == "low" || v == "normal"; }, "idle, low or normal");
  s.close_depth_baselines = p.get<double>(
      "close_depth_baselines", s.close_depth_baselines, [](const double& v) { return v > 0; }, "positive");
  return s;
}

LocalMapper::LocalMapper(MappingSlots slots, MappingSettings settings, MappingCamera camera,
                         IdAllocator<LandmarkId>& landmark_ids)
    : slots_(std::move(slots)), settings_(settings), camera_(camera), landmark_ids_(landmark_ids) {}

std::vector<KeyframeMappingReport> LocalMapper::reports() const {
  std::lock_guard lock(reports_mutex_);
  return {reports_.begin(), reports_.end()};
}

void LocalMapper::process(const MapChange& change, const std::function<bool()>& keyframe_waiting) {
  Stopwatch total, step;
  const double cpu_start = threadCpuMs();
  apply(change);
  for (const KeyframeInsertion& insertion : change.insertions)
    for (const NewLandmark& created : insertion.created)
      created_.emplace_back(created.landmark.id, insertion.sample.id);
  if (change.insertions.empty()) return;  // statistics only: nothing to map

  KeyframeMappingReport report;
  const SampleId keyframe = change.insertions.back().sample.id;
  report.keyframe = keyframe;
  report.stamp = change.insertions.back().sample.stamp;
  report.insertion_ms = step.lapMs();
  cullLandmarks(keyframe, report);
  report.landmark_culling_ms = step.lapMs();
  triangulate(keyframe, keyframe_waiting, report);
  report.triangulation_ms = step.lapMs();
  if (!keyframe_waiting()) {
    fuse(keyframe, report);
    report.fusion_ms = step.lapMs();
    // Reset before looking at the queue: a keyframe pushed after this check interrupts the adjustment, one
    // pushed before it is seen by the check.
    interrupt_.store(false);
    if (!keyframe_waiting()) {
      adjustLocalWindow(keyframe, report);
      report.bundle_adjustment_ms = step.lapMs();
      if (!keyframe_waiting()) cullKeyframes(keyframe, report);
      report.keyframe_culling_ms = step.lapMs();
    }
  }
  report.total_ms = total.lapMs();
  report.cpu_ms = threadCpuMs() - cpu_start;
  const auto mapped = slots_.store->snapshot();
  report.map_keyframes = mapped->value.keyframes.size();
  report.map_landmarks = mapped->value.points.size();
  log::get("mapping")->debug(
      "keyframe {}: {:.1f} ms; culled {} landmarks, triangulated {}, fused {} (+{} observations), BA {} "
      "keyframes (+{} fixed) {} landmarks {:.1f} ms{}, culled {} keyframes",
      keyframe.value, report.total_ms, report.landmarks_culled, report.landmarks_triangulated,
      report.landmarks_fused, report.observations_added, report.bundle_adjustment_keyframes,
      report.bundle_adjustment_fixed_keyframes, report.bundle_adjustment_landmarks,
      report.bundle_adjustment_ms, report.bundle_adjustment_interrupted ? " (interrupted)" : "",
      report.keyframes_culled);
  std::lock_guard lock(reports_mutex_);
  reports_.push_back(report);
  if (reports_.size() > kReportHistory) reports_.pop_front();
}

void LocalMapper::cullLandmarks(SampleId keyframe, KeyframeMappingReport& report) {
  if (!slots_.landmark_culler) {
    created_.clear();
    return;
  }
  const auto snapshot = slots_.store->snapshot();
  LandmarkCullingInput input;
  input.map = &snapshot->value;
  input.current_keyframe = keyframe;
  input.created = std::move(created_);
  created_.clear();
  const DataSetChange decision = slots_.landmark_culler->decide(input);
  if (decision.remove_landmarks.empty()) return;
  MapChange change;
  change.removed_landmarks = decision.remove_landmarks;
  apply(change);
  report.landmarks_culled = static_cast<int>(decision.remove_landmarks.size());
}

void LocalMapper::triangulate(SampleId id, const std::function<bool()>& keyframe_waiting,
                              KeyframeMappingReport& report) {
  if (!slots_.triangulator) return;
  const auto snapshot = slots_.store->snapshot();
  const KeyframeMap& map = snapshot->value;
  const auto keyframe = map.keyframe(id);
  if (!keyframe) return;
  const FeatureSet& features = *keyframe->sample.features;
  const Eigen::Vector3d centre = keyframe->sample.T_world_camera.translation();
  std::vector<bool> taken(features.size());
  for (std::size_t i = 0; i < taken.size(); ++i)
    taken[i] = (*keyframe->landmarks)[i].valid();

  MapChange change;
  const std::size_t neighbours =
      std::min<std::size_t>(settings_.triangulation_neighbours, keyframe->covisible.size());
  for (std::size_t n = 0; n < neighbours; ++n) {
    // The best neighbour is always tried; the others wait when tracking already has the next keyframe.
    if (n > 0 && keyframe_waiting()) break;
    const auto neighbour = map.keyframe(keyframe->covisible[n].id);
    if (!neighbour) continue;
    const double baseline = (neighbour->sample.T_world_camera.translation() - centre).norm();
    if (camera_.bf > 0) {
      if (baseline < camera_.baseline) continue;  // the sensor's own depth sees these points better
    } else if (baseline < 0.01 * medianLandmarkDepth(*neighbour, map)) {
      continue;  // too little parallax for anything it sees
    }
    std::vector<bool> neighbour_taken(neighbour->landmarks->size());
    for (std::size_t i = 0; i < neighbour_taken.size(); ++i)
      neighbour_taken[i] = (*neighbour->landmarks)[i].valid();

    EpipolarMatchInput match_input;
    match_input.features1 = &features;
    match_input.features2 = neighbour->sample.features.get();
    match_input.camera = &camera_.camera;
    match_input.T_world_camera1 = keyframe->sample.T_world_camera;
    match_input.T_world_camera2 = neighbour->sample.T_world_camera;
    match_input.taken1 = &taken;
    match_input.taken2 = &neighbour_taken;
    const CorrespondenceSet<C1FeatureFeature> matches = slots_.epipolar_matcher->match(match_input);
    if (matches.empty()) continue;

    TriangulationInput input;
    input.features1 = &features;
    input.features2 = neighbour->sample.features.get();
    input.camera = &camera_.camera;
    input.bf = camera_.bf;
    input.T_world_camera1 = keyframe->sample.T_world_camera;
    input.T_world_camera2 = neighbour->sample.T_world_camera;
    input.matches = &matches;
    const LandmarkEstimates estimates = slots_.triangulator->estimate(input);

    // Matches are one-to-one, so the query feature names the pair.
    std::unordered_map<FeatureIndex, FeatureIndex> train_of;
    for (const C1FeatureFeature& m : matches)
      train_of.emplace(m.query, m.train);
    const ScalePyramid& pyramid = features.pyramid;
    for (const LandmarkEstimate& estimate : estimates.landmarks) {
      if (taken[estimate.feature]) continue;
      ObservedLandmark created;
      Landmark& lm = created.landmark;
      lm.id = landmark_ids_.next();
      lm.position_world = estimate.position_world;
      lm.descriptor = features.descriptors.row(static_cast<int>(estimate.feature));
      const Eigen::Vector3d ray = estimate.position_world - centre;
      const double distance = ray.norm();
      const int octave = features.keypoints[estimate.feature].octave;
      lm.max_distance = distance * pyramid.scale[octave];
      lm.min_distance = lm.max_distance / pyramid.scale[pyramid.levels - 1];
      lm.mean_viewing_direction = ray / distance;
      lm.reference_sample = id;
      created.observations = {{lm.id, id, estimate.feature},
                              {lm.id, neighbour->sample.id, train_of.at(estimate.feature)}};
      created_.emplace_back(lm.id, id);
      change.added_landmarks.push_back(std::move(created));
      taken[estimate.feature] = true;
    }
  }
  if (change.added_landmarks.empty()) return;
  report.landmarks_triangulated = static_cast<int>(change.added_landmarks.size());
  apply(change);
}

void LocalMapper::fuse(SampleId id, KeyframeMappingReport& report) {
  if (!slots_.fuser) return;
  auto snapshot = slots_.store->snapshot();
  auto keyframe = snapshot->value.keyframe(id);
  if (!keyframe) return;

  // Targets: the best neighbours and their best neighbours (ORB-SLAM2's two rings).
  std::vector<SampleId> targets;
  const auto add_target = [&](SampleId target) {
    if (target != id && std::find(targets.begin(), targets.end(), target) == targets.end())
      targets.push_back(target);
  };
  const std::size_t first_ring =
      std::min<std::size_t>(settings_.fusion_neighbours, keyframe->covisible.size());
  for (std::size_t n = 0; n < first_ring; ++n)
    add_target(keyframe->covisible[n].id);
  for (std::size_t n = 0; n < first_ring; ++n)
    if (const auto neighbour = snapshot->value.keyframe(keyframe->covisible[n].id))
      for (std::size_t k = 0;
           k < std::min<std::size_t>(settings_.fusion_second_neighbours, neighbour->covisible.size()); ++k)
        add_target(neighbour->covisible[k].id);
  if (targets.empty()) return;

  // Turns the fuser's matches into one keyframe into observations or fusions; `kept` is the landmark with
  // more observations (the better constrained one), as ORB-SLAM2 keeps.
  const auto record = [&](const KeyframeMap& map, const Keyframe& target,
                          const CorrespondenceSet<C2FeatureLandmark>& matches, MapChange& change) {
    for (const C2FeatureLandmark& m : matches) {
      const LandmarkId existing = (*target.landmarks)[m.feature];
      if (!existing.valid()) {
        change.added_observations.push_back({m.landmark, target.sample.id, m.feature});
        ++report.observations_added;
        continue;
      }
      if (existing == m.landmark) continue;
      const MapPoint* a = map.points.find(existing);
      const MapPoint* b = map.points.find(m.landmark);
      if (!a || !b) continue;
      if (a->observations.size() >= b->observations.size())
        change.fusions.push_back({existing, m.landmark});
      else
        change.fusions.push_back({m.landmark, existing});
      ++report.landmarks_fused;
    }
  };
  const auto fuse_into = [&](const KeyframeMap& map, const Keyframe& target,
                             const std::vector<ProjectionCandidate>& candidates, MapChange& change) {
    LandmarkFusionInput input;
    input.features = target.sample.features.get();
    input.camera = &camera_.camera;
    input.bf = camera_.bf;
    input.T_world_camera = target.sample.T_world_camera;
    input.candidates = &candidates;
    record(map, target, slots_.fuser->match(input), change);
  };

  // Forward: the new keyframe's landmarks into each target.
  {
    const KeyframeMap& map = snapshot->value;
    std::vector<const MapPoint*> own;
    for (const LandmarkId lid : *keyframe->landmarks)
      if (const MapPoint* point = map.points.find(lid)) own.push_back(point);
    MapChange change;
    for (const SampleId target_id : targets) {
      const auto target = map.keyframe(target_id);
      if (!target) continue;
      std::vector<ProjectionCandidate> candidates;
      for (const MapPoint* point : own)
        if (!observes(*point, target_id)) candidates.push_back(projectionCandidate(point->landmark));
      fuse_into(map, *target, candidates, change);
    }
    if (!change.empty()) apply(change);
  }
  // Backward: the targets' landmarks into the new keyframe, on the version the forward pass made.
  snapshot = slots_.store->snapshot();
  keyframe = snapshot->value.keyframe(id);
  if (!keyframe) return;
  const KeyframeMap& map = snapshot->value;
  std::unordered_set<LandmarkId> seen;
  std::vector<ProjectionCandidate> candidates;
  for (const SampleId target_id : targets)
    if (const auto target = map.keyframe(target_id))
      for (const LandmarkId lid : *target->landmarks)
        if (const MapPoint* point = map.points.find(lid))
          if (seen.insert(lid).second && !observes(*point, id))
            candidates.push_back(projectionCandidate(point->landmark));
  MapChange change;
  fuse_into(map, *keyframe, candidates, change);
  if (!change.empty()) apply(change);
}

void LocalMapper::adjustLocalWindow(SampleId id, KeyframeMappingReport& report) {
  if (!slots_.bundle_adjuster) return;
  const auto snapshot = slots_.store->snapshot();
  const KeyframeMap& map = snapshot->value;
  const auto keyframe = map.keyframe(id);
  if (!keyframe) return;

  // The window: the new keyframe and every keyframe covisible with it; their landmarks; and, fixed, every
  // other keyframe observing those landmarks. The root stays fixed: it anchors the map's gauge.
  std::vector<SampleId> window{id};
  for (const CovisibleKeyframe& c : keyframe->covisible) {
    if (settings_.local_window_keyframes > 0 && int(window.size()) > settings_.local_window_keyframes) break;
    if (map.keyframes.contains(c.id)) window.push_back(c.id);
  }
  LocalBundleAdjustmentInput input = adjustmentProblem(map, window, camera_.camera, camera_.bf);
  input.abort = &interrupt_;
  const std::unordered_set<SampleId> in_window(window.begin(), window.end());
  const MapEstimate estimate = slots_.bundle_adjuster->optimise(input);
  report.bundle_adjusted = true;
  report.bundle_adjustment_interrupted = estimate.interrupted;
  report.bundle_adjustment_keyframes = static_cast<int>(window.size());
  report.bundle_adjustment_fixed_keyframes = static_cast<int>(input.keyframes.size() - window.size());
  report.bundle_adjustment_landmarks = static_cast<int>(input.landmarks.size());
  report.bundle_adjustment_observations = static_cast<int>(input.observations.size());
  report.rejected_observations = static_cast<int>(estimate.rejected_observations.size());
  report.bundle_adjustment_skipped_inputs = static_cast<int>(estimate.skipped_inputs);
  if (estimate.skipped_inputs > 0)
    log::get("mapping")->warn("keyframe {}: local BA left out {} invalid inputs: {}", id.value,
                              estimate.skipped_inputs, estimate.skipped_detail);

  MapChange change;
  for (const auto& [kid, pose] : estimate.sample_poses)
    if (in_window.count(kid)) change.keyframe_poses.push_back({kid, pose});
  for (const auto& [lid, position] : estimate.landmark_positions)
    change.landmark_positions.push_back({lid, position});
  change.removed_observations = estimate.rejected_observations;
  if (!change.empty()) apply(change);
}

void LocalMapper::cullKeyframes(SampleId id, KeyframeMappingReport& report) {
  if (!slots_.keyframe_culler) return;
  const auto snapshot = slots_.store->snapshot();
  KeyframeCullingInput input;
  input.map = &snapshot->value;
  input.current_keyframe = id;
  input.close_depth = camera_.bf > 0 ? settings_.close_depth_baselines * camera_.baseline : 0;
  const DataSetChange decision = slots_.keyframe_culler->decide(input);
  if (decision.remove_samples.empty()) return;
  MapChange change;
  change.removed_keyframes = decision.remove_samples;
  apply(change);
  report.keyframes_culled = static_cast<int>(decision.remove_samples.size());
}

}  // namespace modslam
