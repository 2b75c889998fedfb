#include "services/loop_closing/loop_closer.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <unordered_map>
#include <unordered_set>

#include "components/tracking/projection_matcher.hpp"
#include "core/composition/descriptor_contract.hpp"
#include "core/logging/log.hpp"
#include "core/timing/stopwatch.hpp"
#include "services/mapping/adjustment_problem.hpp"

namespace modslam {

namespace {

// Length of the keyframe trajectory from `first` to `last` (ids in creation order; culled ones skipped).
double keyframePathLength(const KeyframeMap& map, SampleId first, SampleId last) {
  if (last < first) std::swap(first, last);
  double length = 0;
  std::optional<Eigen::Vector3d> previous;
  for (std::uint64_t id = first.value; id <= last.value; ++id)
    if (const auto keyframe = map.keyframe(SampleId(id))) {
      const Eigen::Vector3d centre = keyframe->sample.T_world_camera.translation();
      if (previous) length += (centre - *previous).norm();
      previous = centre;
    }
  return length;
}
constexpr std::size_t kKeptReports = 20000;  // a service runs for days; benchmarks read far fewer

template <class Report>
void keep(std::vector<Report>& reports, Report report) {
  if (reports.size() >= kKeptReports) reports.erase(reports.begin(), reports.begin() + kKeptReports / 10);
  reports.push_back(std::move(report));
}
}  // namespace

std::optional<LoopClosingSlots> LoopClosingSlots::fromComposition(Composition& c, const ComponentRegistry& r,
                                                                  const DescriptorKind& descriptors) {
  if (!c.hasSlot("loop_closing", "vocabulary")) return std::nullopt;
  LoopClosingSlots s;
  s.vocabulary = r.create<VisualVocabulary>(c.slot("loop_closing", "vocabulary"));
  s.database = r.create<KeyframeIndexStorage>(c.slot("loop_closing", "database"));
  s.database_query = r.create<KeyframeIndexLookup>(c.slot("loop_closing", "database_query"));
  s.published = std::make_shared<PlaceRecognitionVersions>(
      PlaceRecognitionVersion{s.vocabulary->version(), s.database->snapshot()});
  s.detector = r.create<CComponent<LoopDetectionInput, C6SampleSample>>(c.slot("loop_closing", "detector"));
  s.verifier =
      r.create<CComponent<LoopVerificationInput, C6SampleSample>>(c.slot("loop_closing", "verifier"));
  if (c.hasSlot("loop_closing", "fuser"))
    s.fuser = r.create<CComponent<LandmarkFusionInput, C2FeatureLandmark>>(c.slot("loop_closing", "fuser"));
  s.graph_optimizer = r.create<OEComponent<EssentialGraphInput>>(c.slot("loop_closing", "graph_optimizer"));
  if (c.hasSlot("loop_closing", "global_bundle_adjuster"))
    s.global_bundle_adjuster =
        r.create<OEComponent<LocalBundleAdjustmentInput>>(c.slot("loop_closing", "global_bundle_adjuster"));
  const auto consumer = [&](const char* slot, const Component* instance) {
    return DescriptorConsumer{"loop_closing." + std::string(slot),
                              instance ? c.slot("loop_closing", slot).component : std::string(), instance};
  };
  // The vocabulary too: a trained (DBoW2) vocabulary of another descriptor length is refused here, not at
  // the first keyframe.
  checkDescriptorContract(descriptors,
                          {consumer("vocabulary", s.vocabulary.get()), consumer("verifier", s.verifier.get()),
                           consumer("fuser", s.fuser.get())});
  return s;
}

LoopClosingSettings LoopClosingSettings::fromParameters(Parameters& p) {
  LoopClosingSettings s;
  const auto non_negative = [](const int& v) { return v >= 0; };
  s.min_map_keyframes = p.get<int>("min_map_keyframes", s.min_map_keyframes, non_negative, "non-negative");
  s.min_keyframes_between_loops =
      p.get<int>("min_keyframes_between_loops", s.min_keyframes_between_loops, non_negative, "non-negative");
  s.min_loop_edge_matches = p.get<int>(
      "min_loop_edge_matches", s.min_loop_edge_matches, [](const int& v) { return v > 0; }, "positive");
  const auto non_negative_d = [](const double& v) { return v >= 0; };
  s.max_drift_m = p.get<double>("max_drift_m", s.max_drift_m, non_negative_d, "non-negative");
  s.max_drift_ratio = p.get<double>("max_drift_ratio", s.max_drift_ratio, non_negative_d, "non-negative");
  s.max_drift_deg = p.get<double>("max_drift_deg", s.max_drift_deg, non_negative_d, "non-negative");
  s.max_drift_deg_per_m =
      p.get<double>("max_drift_deg_per_m", s.max_drift_deg_per_m, non_negative_d, "non-negative");
  s.thread_priority = p.get<std::string>(
      "thread_priority", s.thread_priority,
      [](const std::string& v) { return v == "idle" || v == "low" || v == "normal"; }, "idle, low or normal");
  return s;
}

LoopCloser::LoopCloser(LoopClosingSlots slots, LoopClosingSettings settings, MappingCamera camera,
                       std::shared_ptr<const KeyframeMapStorage> store,
                       std::function<void(MapChange)> submit_correction)
    : slots_(std::move(slots)),
      settings_(std::move(settings)),
      camera_(camera),
      store_(std::move(store)),
      submit_correction_(std::move(submit_correction)) {
  if (!slots_.published)
    slots_.published = std::make_shared<PlaceRecognitionVersions>(
        PlaceRecognitionVersion{slots_.vocabulary->version(), slots_.database->snapshot()});
}

void LoopCloser::restore(const SavedMap& saved) {
  if (!saved.vocabulary.empty()) slots_.vocabulary->restore(saved.vocabulary);
  std::unordered_map<SampleId, const BowVector*> bags;
  for (const auto& [id, bow] : saved.keyframe_bags)
    bags.emplace(id, &bow);
  KeyframeIndexChange change;
  saved.map.keyframes.forEach([&](const std::shared_ptr<const Keyframe>& keyframe) {
    const SampleId id = keyframe->sample.id;
    if (const auto bag = bags.find(id); bag != bags.end())
      change.added.emplace_back(id, *bag->second);
    else if (keyframe->sample.features)
      change.added.emplace_back(
          id, slots_.vocabulary->bagOfWords(slots_.vocabulary->learn(*keyframe->sample.features)));
  });
  slots_.database->apply(change);
  {
    std::lock_guard lock(reports_mutex_);
    loop_constraints_ = saved.loop_edges;
  }
  if (!saved.loop_edges.empty()) last_loop_ = saved.loop_edges.back().from;
  publishPlaceRecognition();
}

std::vector<C6SampleSample> LoopCloser::loopEdges() const {
  std::lock_guard lock(reports_mutex_);
  return loop_constraints_;
}

void LoopCloser::publishPlaceRecognition() {
  slots_.published->publish(
      PlaceRecognitionVersion{slots_.vocabulary->version(), slots_.database->snapshot()});
}

bool LoopCloser::process(SampleId id) {
  Stopwatch total, step;
  const double cpu_start = threadCpuMs();
  const auto snapshot = store_->snapshot();
  const KeyframeMap& map = snapshot->value;
  if (last_seen_) {
    const MapDifference changed = difference(last_seen_->value, map);
    if (!changed.keyframes_removed.empty()) slots_.database->apply({changed.keyframes_removed, {}});
  }
  last_seen_ = snapshot;
  const auto keyframe = map.keyframe(id);
  if (!keyframe || !keyframe->sample.features) {  // culled before it got here
    publishPlaceRecognition();
    return false;
  }

  PlaceRecognitionReport place;
  place.keyframe = id;
  const FeatureSet words = slots_.vocabulary->learn(*keyframe->sample.features);
  const BowVector bow = slots_.vocabulary->bagOfWords(words);
  place.words_ms = step.lapMs();

  CorrespondenceSet<C6SampleSample> hypotheses;
  const bool far_from_last_loop =
      !last_loop_ || id.value >= last_loop_->value + std::uint64_t(settings_.min_keyframes_between_loops);
  if (int(map.keyframes.size()) >= settings_.min_map_keyframes && far_from_last_loop) {
    const auto index = slots_.database->snapshot();
    const auto shared = slots_.database_query->match({&index->value, &bow});
    hypotheses = slots_.detector->match({&map, &index->value, id, &bow, &shared});
  }
  place.hypotheses = static_cast<int>(hypotheses.size());
  place.detection_ms = step.lapMs();
  slots_.database->apply({{}, {{id, bow}}});
  publishPlaceRecognition();
  place.total_ms = total.lapMs();
  place.cpu_ms = threadCpuMs() - cpu_start;
  {
    std::lock_guard lock(reports_mutex_);
    keep(place_reports_, place);
  }
  if (hypotheses.empty()) return false;

  Stopwatch correction;
  LoopVerificationInput verification{&map, id, {}, camera_.camera, camera_.bf};
  for (const auto& hypothesis : hypotheses)
    verification.candidates.push_back(hypothesis.to);
  const auto constraints = slots_.verifier->match(verification);
  LoopClosureReport report;
  report.current = id;
  report.stamp = keyframe->sample.stamp;
  report.verification_ms = correction.lapMs();
  if (constraints.empty()) {
    log::get("loop_closing")
        ->debug("keyframe {}: {} loop hypotheses, none verified", id.value, hypotheses.size());
    return false;
  }
  if (!close(map, constraints.items.front(), report)) return false;
  report.total_ms = report.verification_ms + report.fusion_ms + report.optimisation_ms;
  log::get("loop_closing")
      ->info(
          "{}: keyframe {} <-> {} ({} inliers); moved {:.3f} m / {:.2f} deg; fused {} landmarks, "
          "{} loop edges; essential graph of {} keyframes {:.1f} ms, total {:.1f} ms",
          report.merged_maps ? "maps merged" : "loop closed", id.value, report.loop.value, report.inliers,
          report.correction_m, report.correction_deg, report.landmarks_fused, report.loop_edges,
          report.keyframes, report.optimisation_ms, report.total_ms);
  std::lock_guard lock(reports_mutex_);
  keep(loop_reports_, report);
  return true;
}

bool LoopCloser::close(const KeyframeMap& map, const C6SampleSample& constraint, LoopClosureReport& report) {
  Stopwatch step;
  const auto current = map.keyframe(constraint.from);
  const auto loop = map.keyframe(constraint.to);
  if (!current || !loop || !constraint.T_from_to) return false;
  report.loop = constraint.to;
  report.inliers = static_cast<int>(constraint.weight);
  report.keyframes = map.keyframes.size();

  // Feed-forward: the current keyframe where the loop says it is, its neighbourhood moved rigidly with it.
  const SE3 corrected_current = loop->sample.T_world_camera * constraint.T_from_to->inverse();
  const SE3 delta = corrected_current * current->sample.T_world_camera.inverse();
  report.correction_m =
      (corrected_current.translation() - current->sample.T_world_camera.translation()).norm();
  report.correction_deg = delta.rotationAngle() * 180 / M_PI;
  // A loop between two maps (sessions) merges them: the current one is moved rigidly into the loop side's
  // frame by the loop's transform, then corrected as any loop. No drift bounds such a move: the maps' frames
  // are unrelated.
  const auto maps = mapIdsOf(map, loop_constraints_);
  const SampleId current_map = maps.at(constraint.from);
  report.merged_maps = current_map != maps.at(constraint.to);
  const double path = keyframePathLength(map, constraint.to, constraint.from);
  const double max_m = settings_.max_drift_m + settings_.max_drift_ratio * path;
  const double max_deg = settings_.max_drift_deg + settings_.max_drift_deg_per_m * path;
  if (!report.merged_maps && (report.correction_m > max_m || report.correction_deg > max_deg)) {
    log::get("loop_closing")
        ->warn(
            "loop keyframe {} <-> {} refused: it would move the keyframe {:.3f} m / {:.2f} deg, more than "
            "{:.3f} m / {:.2f} deg the map can have drifted over the {:.2f} m between them",
            constraint.from.value, constraint.to.value, report.correction_m, report.correction_deg, max_m,
            max_deg, path);
    ++implausible_loops_;
    return false;
  }
  std::vector<SampleId> neighbourhood{constraint.from};
  for (const CovisibleKeyframe& neighbour : current->covisible)
    neighbourhood.push_back(neighbour.id);
  std::unordered_set<SampleId> in_neighbourhood(neighbourhood.begin(), neighbourhood.end());
  EssentialGraphInput graph;
  graph.map = &map;
  graph.fixed = constraint.to;
  for (const SampleId k : neighbourhood)
    if (const auto keyframe = map.keyframe(k))
      graph.corrected_poses[k] = delta * keyframe->sample.T_world_camera;
  if (report.merged_maps)
    map.keyframes.forEach([&](const std::shared_ptr<const Keyframe>& keyframe) {
      if (maps.at(keyframe->sample.id) == current_map)
        graph.corrected_poses[keyframe->sample.id] = delta * keyframe->sample.T_world_camera;
    });

  // Loop fusion: the loop side's landmarks projected into each corrected neighbourhood keyframe. A match is
  // the same point seen before the drift: the neighbourhood's landmark is replaced by the loop side's, or
  // the feature gains the observation; the pairs of keyframes it links become loop edges.
  //
  // Where the neighbourhood already reaches the loop side (the current keyframe's neighbours tracked the
  // old landmarks for a while before the loop was detected, more so when loop closing lags behind on a busy
  // machine and reads a later map version), some neighbourhood keyframes observe loop-side landmarks
  // themselves. Those landmarks are not offered to such a keyframe (the fuser's input contract), and a link
  // is only counted to a keyframe outside the neighbourhood: an edge is measured as corrected(from)^-1 *
  // map(to), right only for a keyframe the feed-forward correction did not move. Without both, a landmark a
  // keyframe observes, matched to another of its features (the same corner at a second octave), linked the
  // keyframe to itself: a self edge, on which Ceres aborted the process.
  MapChange change;
  change.loop_correction = true;
  std::vector<SampleId> loop_side{constraint.to};
  for (const CovisibleKeyframe& neighbour : loop->covisible)
    if (!in_neighbourhood.count(neighbour.id)) loop_side.push_back(neighbour.id);
  std::vector<ProjectionCandidate> candidates;
  std::unordered_set<LandmarkId> gathered;
  for (const SampleId k : loop_side)
    if (const auto keyframe = map.keyframe(k))
      for (const LandmarkId lid : *keyframe->landmarks)
        if (const MapPoint* point = map.points.find(lid); point && gathered.insert(lid).second)
          candidates.push_back(projectionCandidate(point->landmark));
  std::map<std::pair<SampleId, SampleId>, int>
      links;  // (neighbourhood keyframe, loop-side keyframe) -> matches
  std::unordered_set<LandmarkId> replaced;
  std::vector<ProjectionCandidate> unobserved;  // the candidates one target does not observe yet
  if (slots_.fuser)
    for (const SampleId k : neighbourhood) {
      const auto target = map.keyframe(k);
      if (!target) continue;
      const std::unordered_set<LandmarkId> observed(target->landmarks->begin(), target->landmarks->end());
      unobserved.clear();
      for (const ProjectionCandidate& c : candidates)
        if (!observed.count(c.landmark)) unobserved.push_back(c);
      LandmarkFusionInput input;
      input.features = target->sample.features.get();
      input.camera = &camera_.camera;
      input.bf = camera_.bf;
      input.T_world_camera = graph.corrected_poses.at(k);
      input.candidates = &unobserved;
      for (const C2FeatureLandmark& m : slots_.fuser->match(input)) {
        const MapPoint* loop_point = map.points.find(m.landmark);
        if (!loop_point) continue;
        const LandmarkId existing = (*target->landmarks)[m.feature];
        if (!existing.valid()) {
          change.added_observations.push_back({m.landmark, k, m.feature});
          ++report.observations_added;
        } else if (!gathered.count(existing) && replaced.insert(existing).second) {
          change.fusions.push_back({m.landmark, existing});
          ++report.landmarks_fused;
        } else {
          continue;
        }
        for (const auto& observation : loop_point->observations)
          if (!in_neighbourhood.count(observation.sample)) ++links[{k, observation.sample}];
      }
    }
  report.fusion_ms = step.lapMs();

  std::vector<C6SampleSample> edges = loop_constraints_;
  edges.push_back(constraint);
  for (const auto& [pair, matches] : links) {
    const auto& [from, to] = pair;
    if (matches < settings_.min_loop_edge_matches || (from == constraint.from && to == constraint.to))
      continue;
    const auto other = map.keyframe(to);
    if (!other) continue;
    C6SampleSample edge{from,
                        to,
                        C6SampleSample::Kind::kLoopConstraint,
                        double(matches),
                        graph.corrected_poses.at(from).inverse() * other->sample.T_world_camera,
                        std::nullopt};
    edges.push_back(edge);
    ++report.loop_edges;
  }
  graph.loop_constraints = edges;
  const MapEstimate estimate = slots_.graph_optimizer->optimise(graph);
  report.optimisation_ms = step.lapMs();
  report.optimisation_skipped_inputs = estimate.skipped_inputs;
  if (estimate.skipped_inputs > 0)
    log::get("loop_closing")
        ->warn("keyframe {} <-> {}: the essential graph left out {} invalid inputs: {}",
               constraint.from.value, constraint.to.value, estimate.skipped_inputs, estimate.skipped_detail);
  for (const auto& [k, pose] : estimate.sample_poses)
    change.keyframe_poses.push_back({k, pose});
  for (const auto& [l, position] : estimate.landmark_positions)
    if (!replaced.count(l)) change.landmark_positions.push_back({l, position});
  {
    std::lock_guard lock(reports_mutex_);
    loop_constraints_.push_back(constraint);
  }
  if (report.merged_maps) ++maps_merged_;
  last_loop_ = constraint.from;
  if (slots_.global_bundle_adjuster) global_adjustment_epoch_ = map.correction_epoch + 1;
  submit_correction_(std::move(change));
  return true;
}

bool LoopCloser::globalAdjustmentDue() const {
  return global_adjustment_epoch_ && store_->snapshot()->value.correction_epoch >= *global_adjustment_epoch_;
}

void LoopCloser::adjustGlobally() {
  if (!globalAdjustmentDue()) return;
  global_adjustment_epoch_.reset();
  Stopwatch watch;
  const auto snapshot = store_->snapshot();
  const KeyframeMap& map = snapshot->value;
  std::vector<SampleId> all;
  map.keyframes.forEach([&](const auto& keyframe) { all.push_back(keyframe->sample.id); });
  LocalBundleAdjustmentInput input = adjustmentProblem(map, all, camera_.camera, camera_.bf);
  input.abort = &interrupt_;
  const MapEstimate estimate = slots_.global_bundle_adjuster->optimise(input);
  MapChange change;
  change.loop_correction = true;
  for (const auto& [k, pose] : estimate.sample_poses)
    change.keyframe_poses.push_back({k, pose});
  for (const auto& [l, position] : estimate.landmark_positions)
    change.landmark_positions.push_back({l, position});
  change.removed_observations = estimate.rejected_observations;
  const double ms = watch.lapMs();
  log::get("loop_closing")
      ->info("global BA of {} keyframes, {} landmarks: {:.0f} ms{}", all.size(), input.landmarks.size(), ms,
             estimate.interrupted ? " (interrupted)" : "");
  if (estimate.skipped_inputs > 0)
    log::get("loop_closing")
        ->warn("global BA left out {} invalid inputs: {}", estimate.skipped_inputs, estimate.skipped_detail);
  {
    std::lock_guard lock(reports_mutex_);
    if (!loop_reports_.empty()) {
      LoopClosureReport& report = loop_reports_.back();
      report.global_adjustment_ms = ms;
      report.global_adjustment_keyframes = all.size();
      report.global_adjustment_landmarks = input.landmarks.size();
      report.global_adjustment_interrupted = estimate.interrupted;
      report.global_adjustment_skipped_inputs = estimate.skipped_inputs;
    }
  }
  submit_correction_(std::move(change));
}

void LoopCloser::cancelGlobalAdjustment() {
  if (!global_adjustment_epoch_) return;
  log::get("loop_closing")->warn("the loop correction did not reach the map; no global BA after it");
  global_adjustment_epoch_.reset();
}

std::vector<PlaceRecognitionReport> LoopCloser::placeRecognitionReports() const {
  std::lock_guard lock(reports_mutex_);
  return place_reports_;
}

std::vector<LoopClosureReport> LoopCloser::loopClosureReports() const {
  std::lock_guard lock(reports_mutex_);
  return loop_reports_;
}

}  // namespace modslam
