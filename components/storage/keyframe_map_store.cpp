#include "components/storage/keyframe_map_store.hpp"

#include <algorithm>
#include <optional>
#include <unordered_map>
#include <unordered_set>

#include "components/features/descriptor_matching.hpp"

namespace modslam {

namespace {

using KeyframeEditor = PersistentTable<SampleId, Keyframe>::Editor;
using PointEditor = PersistentTable<LandmarkId, MapPoint>::Editor;
using Weights = std::unordered_map<SampleId, int>;

// A covisibility partner with its weight. Partners are ranked by weight, then by the lower id, so a
// keyframe's strongest partner is unique and every list has one order.
struct Rank {
  SampleId id;
  int weight = 0;
};
bool stronger(const Rank& a, const Rank& b) {
  return a.weight != b.weight ? a.weight > b.weight : a.id < b.id;
}

Rank strongestOf(const Weights& weights) {
  Rank best;
  for (const auto& [id, weight] : weights)
    if (weight > 0 && (!best.id.valid() || stronger({id, weight}, best))) best = {id, weight};
  return best;
}

void insertSorted(std::vector<SampleId>& ids, SampleId id) {
  ids.insert(std::lower_bound(ids.begin(), ids.end(), id), id);
}
void eraseSorted(std::vector<SampleId>& ids, SampleId id) {
  const auto it = std::lower_bound(ids.begin(), ids.end(), id);
  if (it != ids.end() && *it == id) ids.erase(it);
}

// One batch under construction. Each keyframe, per-feature table and point it edits is copied once into an
// object only this batch owns (held by the table editors but not yet published), so later edits in the same
// batch change that copy in place instead of copying again.
class MapBatch {
 public:
  explicit MapBatch(const KeyframeMap& base) : keyframes_(base.keyframes), points_(base.points) {}

  const Keyframe* keyframe(SampleId id) const { return keyframes_.find(id); }
  const MapPoint* point(LandmarkId id) const { return points_.find(id); }

  // A feature of an existing keyframe that observes no landmark yet.
  bool freeFeature(SampleId sample, FeatureIndex feature) const {
    const Keyframe* k = keyframe(sample);
    return k && k->landmarks && feature < k->landmarks->size() && !(*k->landmarks)[feature].valid();
  }
  static const C5LandmarkSample* observationBy(const MapPoint& point, SampleId sample) {
    for (const auto& observation : point.observations)
      if (observation.sample == sample) return &observation;
    return nullptr;
  }

  Keyframe& editKeyframe(SampleId id) {
    if (const auto it = owned_keyframes_.find(id); it != owned_keyframes_.end()) return *it->second;
    auto copy = std::make_shared<Keyframe>(*keyframes_.find(id));
    Keyframe* raw = copy.get();
    keyframes_.set(id, std::move(copy));
    owned_keyframes_.emplace(id, raw);
    return *raw;
  }
  // The keyframe's per-feature landmarks, to edit; the keyframe's covisibility is recomputed at the end.
  std::vector<LandmarkId>& editObservations(SampleId id) {
    reobserved_.insert(id);
    if (const auto it = owned_tables_.find(id); it != owned_tables_.end()) return *it->second;
    Keyframe& k = editKeyframe(id);
    auto table = std::make_shared<std::vector<LandmarkId>>(*k.landmarks);
    std::vector<LandmarkId>* raw = table.get();
    k.landmarks = std::move(table);
    owned_tables_.emplace(id, raw);
    return *raw;
  }
  MapPoint& editPoint(LandmarkId id) {
    if (const auto it = owned_points_.find(id); it != owned_points_.end()) return *it->second;
    auto copy = std::make_shared<MapPoint>(*points_.find(id));
    MapPoint* raw = copy.get();
    points_.set(id, std::move(copy));
    owned_points_.emplace(id, raw);
    return *raw;
  }
  // The point, to edit its observations (its descriptor is then recomputed) or only its position.
  MapPoint& reobservePoint(LandmarkId id) {
    refresh_[id] = true;
    return editPoint(id);
  }
  MapPoint& movePoint(LandmarkId id) {
    refresh_.try_emplace(id, false);
    return editPoint(id);
  }

  void addKeyframe(Keyframe keyframe, std::shared_ptr<std::vector<LandmarkId>> table) {
    const SampleId id = keyframe.sample.id;
    owned_tables_[id] = table.get();
    keyframe.landmarks = std::move(table);
    auto owned = std::make_shared<Keyframe>(std::move(keyframe));
    owned_keyframes_[id] = owned.get();
    keyframes_.set(id, std::move(owned));
    reobserved_.insert(id);
  }
  void addPoint(MapPoint point) {
    const LandmarkId id = point.landmark.id;
    auto owned = std::make_shared<MapPoint>(std::move(point));
    owned_points_[id] = owned.get();
    points_.set(id, std::move(owned));
    refresh_[id] = true;
  }

  // Registers the observation on both sides; the caller checked that the feature is free and that the
  // keyframe does not observe the landmark yet.
  void link(LandmarkId landmark, SampleId sample, FeatureIndex feature) {
    editObservations(sample)[feature] = landmark;
    reobservePoint(landmark).observations.push_back({landmark, sample, feature});
  }
  void clearFeature(SampleId sample, FeatureIndex feature, LandmarkId landmark) {
    const Keyframe* k = keyframe(sample);
    if (!k || feature >= k->landmarks->size() || (*k->landmarks)[feature] != landmark) return;
    editObservations(sample)[feature] = LandmarkId();
  }

  void eraseKeyframe(SampleId id) {
    owned_keyframes_.erase(id);
    owned_tables_.erase(id);
    keyframes_.erase(id);
  }
  void erasePoint(LandmarkId id) {
    owned_points_.erase(id);
    points_.erase(id);
  }

  // Keyframes whose observations changed, and points whose observations (true) or position changed.
  const std::unordered_set<SampleId>& reobserved() const { return reobserved_; }
  const std::unordered_map<LandmarkId, bool>& refresh() const { return refresh_; }

  void commit(KeyframeMap& next) && {
    next.keyframes = std::move(keyframes_).commit();
    next.points = std::move(points_).commit();
  }

 private:
  KeyframeEditor keyframes_;
  PointEditor points_;
  std::unordered_map<SampleId, Keyframe*> owned_keyframes_;
  std::unordered_map<SampleId, std::vector<LandmarkId>*> owned_tables_;
  std::unordered_map<LandmarkId, MapPoint*> owned_points_;
  std::unordered_set<SampleId> reobserved_;
  std::unordered_map<LandmarkId, bool> refresh_;
};

// Shared landmarks with every other keyframe, counted from the keyframe's observations.
Weights countShared(const MapBatch& batch, SampleId id) {
  Weights weights;
  for (const LandmarkId landmark : *batch.keyframe(id)->landmarks) {
    const MapPoint* point = landmark.valid() ? batch.point(landmark) : nullptr;
    if (!point) continue;
    for (const auto& observation : point->observations)
      if (observation.sample != id) ++weights[observation.sample];
  }
  return weights;
}

void insertKeyframe(MapBatch& batch, const KeyframeInsertion& insertion) {
  const SampleId id = insertion.sample.id;
  if (!id.valid() || batch.keyframe(id)) return;
  const std::size_t feature_count = insertion.sample.features ? insertion.sample.features->size() : 0;
  auto table = std::make_shared<std::vector<LandmarkId>>(feature_count);
  std::vector<LandmarkId>& landmarks = *table;
  std::unordered_set<LandmarkId> registered;  // a landmark is observed by at most one feature per keyframe
  std::vector<C5LandmarkSample> observed;
  for (const auto& match : insertion.observed) {
    if (match.feature >= feature_count || landmarks[match.feature].valid()) continue;
    if (registered.count(match.landmark) || !batch.point(match.landmark)) continue;  // culled since matched
    landmarks[match.feature] = match.landmark;
    registered.insert(match.landmark);
    observed.push_back({match.landmark, id, match.feature});
  }
  std::vector<MapPoint> created;
  for (const auto& c : insertion.created) {
    const LandmarkId landmark = c.landmark.id;
    if (c.feature >= feature_count || landmarks[c.feature].valid()) continue;
    if (!landmark.valid() || batch.point(landmark) || !registered.insert(landmark).second) continue;
    landmarks[c.feature] = landmark;
    created.push_back({c.landmark, {{landmark, id, c.feature}}});
    created.back().landmark.reference_sample = id;
  }

  batch.addKeyframe(Keyframe{insertion.sample, nullptr, {}, SampleId(), {}}, std::move(table));
  for (const auto& observation : observed)
    batch.reobservePoint(observation.landmark).observations.push_back(observation);
  for (MapPoint& point : created)
    batch.addPoint(std::move(point));

  // Spanning tree: attached once, to the keyframe sharing most landmarks now (ORB-SLAM2 does not move it
  // later, except around a removed keyframe).
  const SampleId parent = strongestOf(countShared(batch, id)).id;
  if (!parent.valid()) return;
  batch.editKeyframe(id).parent = parent;
  insertSorted(batch.editKeyframe(parent).children, id);
}

void addLandmark(MapBatch& batch, const ObservedLandmark& added) {
  const LandmarkId id = added.landmark.id;
  if (!id.valid() || batch.point(id)) return;
  std::vector<C5LandmarkSample> valid;
  for (const auto& observation : added.observations) {
    if (!batch.freeFeature(observation.sample, observation.feature)) continue;
    const auto same_keyframe = [&](const C5LandmarkSample& o) { return o.sample == observation.sample; };
    if (std::none_of(valid.begin(), valid.end(), same_keyframe))
      valid.push_back({id, observation.sample, observation.feature});
  }
  if (valid.empty()) return;
  MapPoint point{added.landmark, {}};
  if (!point.landmark.reference_sample.valid()) point.landmark.reference_sample = valid.front().sample;
  batch.addPoint(std::move(point));
  for (const auto& observation : valid)
    batch.link(id, observation.sample, observation.feature);
}

void addObservation(MapBatch& batch, const C5LandmarkSample& observation) {
  const MapPoint* point = batch.point(observation.landmark);
  if (!point || !batch.freeFeature(observation.sample, observation.feature)) return;
  if (MapBatch::observationBy(*point, observation.sample)) return;
  batch.link(observation.landmark, observation.sample, observation.feature);
}

// `merged_into` records this batch's fusions, so a later fusion into a replaced landmark lands in the
// landmark that absorbed it.
void fuse(MapBatch& batch, const C4LandmarkLandmark& fusion,
          std::unordered_map<LandmarkId, LandmarkId>& merged_into) {
  LandmarkId kept = fusion.kept;
  for (auto it = merged_into.find(kept); it != merged_into.end(); it = merged_into.find(kept))
    kept = it->second;
  if (kept == fusion.replaced || !batch.point(kept) || !batch.point(fusion.replaced)) return;
  const MapPoint replaced = *batch.point(fusion.replaced);
  for (const auto& observation : replaced.observations) {
    batch.clearFeature(observation.sample, observation.feature, fusion.replaced);
    if (!MapBatch::observationBy(*batch.point(kept), observation.sample))
      batch.link(kept, observation.sample, observation.feature);
  }
  MapPoint& point = batch.reobservePoint(kept);
  point.landmark.visible_count += replaced.landmark.visible_count;
  point.landmark.found_count += replaced.landmark.found_count;
  batch.erasePoint(fusion.replaced);
  merged_into[fusion.replaced] = kept;
}

void removeObservation(MapBatch& batch, const C5LandmarkSample& removed) {
  const MapPoint* point = batch.point(removed.landmark);
  const C5LandmarkSample* observation = point ? MapBatch::observationBy(*point, removed.sample) : nullptr;
  if (!observation) return;
  batch.clearFeature(removed.sample, observation->feature, removed.landmark);
  auto& observations = batch.reobservePoint(removed.landmark).observations;
  observations.erase(std::find_if(observations.begin(), observations.end(),
                                  [&](const C5LandmarkSample& o) { return o.sample == removed.sample; }));
}

void removeLandmark(MapBatch& batch, LandmarkId id) {
  const MapPoint* point = batch.point(id);
  if (!point) return;
  for (const auto& observation : point->observations)
    batch.clearFeature(observation.sample, observation.feature, id);
  batch.erasePoint(id);
}

// Removes a keyframe that has a parent and hands its children to other keyframes as ORB-SLAM2's
// KeyFrame::SetBadFlag does. `lost_neighbours` collects its covisible keyframes, whose edges to it go.
void removeKeyframe(MapBatch& batch, SampleId id, std::unordered_set<SampleId>& lost_neighbours,
                    std::vector<std::pair<SampleId, RetiredKeyframe>>& retired) {
  const Keyframe* found = batch.keyframe(id);
  if (!found || !found->parent.valid() || !batch.keyframe(found->parent)) return;
  const Keyframe removed = *found;
  retired.emplace_back(
      id, RetiredKeyframe{removed.parent, batch.keyframe(removed.parent)->sample.T_world_camera.inverse() *
                                              removed.sample.T_world_camera});
  for (const auto& edge : removed.covisible)
    lost_neighbours.insert(edge.id);
  for (const LandmarkId landmark : *removed.landmarks) {
    if (!landmark.valid() || !batch.point(landmark)) continue;
    auto& observations = batch.reobservePoint(landmark).observations;
    std::erase_if(observations, [&](const C5LandmarkSample& o) { return o.sample == id; });
  }
  batch.eraseKeyframe(id);
  eraseSorted(batch.editKeyframe(removed.parent).children, id);

  // Weights recounted now (the removed keyframe's observations are gone), not read from the covisible
  // lists, which this batch only brings up to date at its end.
  std::vector<std::pair<SampleId, Weights>> children;
  for (const SampleId child : removed.children)
    if (batch.keyframe(child)) children.emplace_back(child, countShared(batch, child));
  std::vector<SampleId> candidates{removed.parent};
  while (!children.empty()) {
    // The strongest (child, candidate) pair; ties go to the lower child id, then the lower candidate id.
    std::size_t best_child = 0;
    Rank best;
    for (std::size_t c = 0; c < children.size(); ++c)
      for (const SampleId candidate : candidates) {
        const auto it = children[c].second.find(candidate);
        if (it == children[c].second.end()) continue;
        const Rank rank{candidate, it->second};
        const bool better = !best.id.valid() || rank.weight > best.weight ||
                            (rank.weight == best.weight && children[c].first < children[best_child].first) ||
                            (rank.weight == best.weight && c == best_child && candidate < best.id);
        if (better) {
          best = rank;
          best_child = c;
        }
      }
    if (!best.id.valid()) break;
    const SampleId child = children[best_child].first;
    batch.editKeyframe(child).parent = best.id;
    insertSorted(batch.editKeyframe(best.id).children, child);
    candidates.push_back(child);
    children.erase(children.begin() + static_cast<std::ptrdiff_t>(best_child));
  }
  for (const auto& [child, weights] : children) {
    batch.editKeyframe(child).parent = removed.parent;
    insertSorted(batch.editKeyframe(removed.parent).children, child);
  }
}

// Viewing direction, scale-invariance distances and (after observation changes) the representative
// descriptor, from the point's observations as they are at the end of the batch.
void refreshPoint(const MapBatch& batch, MapPoint& point, bool observations_changed) {
  Landmark& landmark = point.landmark;
  Eigen::Vector3d directions = Eigen::Vector3d::Zero();
  const C5LandmarkSample* reference = nullptr;
  for (const auto& observation : point.observations) {
    const Keyframe& keyframe = *batch.keyframe(observation.sample);
    directions += (landmark.position_world - keyframe.sample.T_world_camera.translation()).normalized();
    if (observation.sample == landmark.reference_sample) reference = &observation;
  }
  if (directions.norm() > 1e-9) landmark.mean_viewing_direction = directions.normalized();
  if (!reference) reference = &point.observations.front();
  landmark.reference_sample = reference->sample;

  // As tracking sets them for a new landmark: from the finest to the coarsest pyramid level.
  const Sample& sample = batch.keyframe(reference->sample)->sample;
  if (sample.features && reference->feature < sample.features->size()) {
    const ScalePyramid& pyramid = sample.features->pyramid;
    const int octave = sample.features->keypoints[reference->feature].octave;
    if (octave >= 0 && octave < pyramid.levels && pyramid.levels <= static_cast<int>(pyramid.scale.size())) {
      const double distance = (landmark.position_world - sample.T_world_camera.translation()).norm();
      landmark.max_distance = distance * pyramid.scale[octave];
      landmark.min_distance = landmark.max_distance / pyramid.scale[pyramid.levels - 1];
    }
  }

  if (!observations_changed || point.observations.size() < 2) return;
  // ORB-SLAM2's distinctive descriptor over the observers' binary descriptors, of any length. All come from
  // one extractor; an observer with another kind (or malformed rows) cannot be compared and is left out.
  std::vector<const std::uint8_t*> rows;
  std::vector<cv::Mat> headers;
  const DescriptorKind* kind = nullptr;
  for (const auto& observation : point.observations) {
    const auto& features = batch.keyframe(observation.sample)->sample.features;
    if (!features || observation.feature >= features->size() || !binaryDescriptorProblem(*features).empty())
      continue;
    if (!kind) kind = &features->descriptor_kind;
    if (features->descriptor_kind != *kind) continue;
    headers.push_back(features->descriptors.row(static_cast<int>(observation.feature)));
    rows.push_back(headers.back().ptr<std::uint8_t>());
  }
  if (rows.size() < 2) return;
  // A row header of the FeatureSet's matrix, not a clone: the features are immutable and the header keeps
  // their buffer alive for as long as the landmark does.
  landmark.descriptor = headers[distinctiveDescriptorIndex(rows, kind->bytes())];
}

void updateCovisibility(MapBatch& batch, const std::unordered_set<SampleId>& lost_neighbours,
                        int min_weight) {
  // The covisible lists hold edge set E: a pair sharing w > 0 landmarks is linked iff w >= min_weight or one
  // of the two is the other's strongest partner. Before this step every list still describes the map at the
  // start of the batch, where E held; its weights changed only for pairs with a keyframe whose observations
  // changed (recounted here) or a removed keyframe.
  std::unordered_map<SampleId, Weights> exact;
  for (const SampleId id : batch.reobserved())
    if (batch.keyframe(id)) exact.emplace(id, countShared(batch, id));

  // Keyframes whose strongest partner may have changed: those with a changed weight to a recounted one,
  // and the neighbours of removed keyframes.
  std::unordered_map<SampleId, Weights> to_recounted;
  std::unordered_set<SampleId> neighbours;
  for (const SampleId id : lost_neighbours)
    if (batch.keyframe(id) && !exact.count(id)) neighbours.insert(id);
  for (const auto& [a, weights] : exact) {
    for (const auto& [x, w] : weights)
      if (!exact.count(x)) {
        to_recounted[x][a] = w;
        neighbours.insert(x);
      }
    for (const auto& edge : batch.keyframe(a)->covisible)
      if (!exact.count(edge.id) && batch.keyframe(edge.id)) neighbours.insert(edge.id);
  }

  // Their new strongest partner, found from their list when it is decisive: a partner they do not list
  // shares fewer than min_weight landmarks and ranks below their previous strongest.
  std::unordered_map<SampleId, SampleId> strongest, previous_strongest;
  std::unordered_map<SampleId, Weights> recounted;
  for (const SampleId x : neighbours) {
    Rank before, now;
    for (const auto& edge : batch.keyframe(x)->covisible) {
      const Rank rank{edge.id, edge.shared_landmarks};
      if (!before.id.valid() || stronger(rank, before)) before = rank;
      if (exact.count(edge.id) || !batch.keyframe(edge.id)) continue;
      if (!now.id.valid() || stronger(rank, now)) now = rank;
    }
    for (const auto& [a, w] : to_recounted[x])
      if (w > 0 && (!now.id.valid() || stronger({a, w}, now))) now = {a, w};
    previous_strongest[x] = before.id;
    if (!before.id.valid() || (now.id.valid() && (now.weight >= min_weight || !stronger(before, now)))) {
      strongest[x] = now.id;
    } else {
      Weights weights = countShared(batch, x);
      strongest[x] = strongestOf(weights).id;
      recounted.emplace(x, std::move(weights));
    }
  }
  for (const auto& [a, weights] : exact)
    strongest[a] = strongestOf(weights).id;
  exact.merge(recounted);

  const auto weightOf = [&](SampleId a, SampleId b) {
    for (const auto& [from, to] : {std::pair{a, b}, std::pair{b, a}}) {
      if (const auto it = exact.find(from); it != exact.end()) {
        const auto w = it->second.find(to);
        return w == it->second.end() ? 0 : w->second;
      }
    }
    for (const auto& edge : batch.keyframe(a)->covisible)  // unchanged, and linked if it matters
      if (edge.id == b) return edge.shared_landmarks;
    return 0;
  };
  const auto strongestOfKeyframe = [&](SampleId id) {
    if (const auto it = strongest.find(id); it != strongest.end()) return it->second;
    Rank best;  // unchanged, and always listed
    for (const auto& edge : batch.keyframe(id)->covisible)
      if (!best.id.valid() || stronger({edge.id, edge.shared_landmarks}, best))
        best = {edge.id, edge.shared_landmarks};
    return best.id;
  };

  std::unordered_map<SampleId, Weights> edits;  // per keyframe, partner -> new weight (0: no edge)
  const auto settle = [&](SampleId a, SampleId b) {
    const int w = weightOf(a, b);
    const bool linked =
        w > 0 && (w >= min_weight || strongestOfKeyframe(a) == b || strongestOfKeyframe(b) == a);
    edits[a][b] = edits[b][a] = linked ? w : 0;
  };
  for (const auto& [a, weights] : exact) {
    edits[a];
    for (const auto& [b, w] : weights)
      settle(a, b);
    for (const auto& edge : batch.keyframe(a)->covisible)
      if (batch.keyframe(edge.id)) settle(a, edge.id);
  }
  for (const SampleId x : neighbours) {
    if (exact.count(x)) continue;  // recounted: settled with the keyframes whose observations changed
    edits[x];                      // drops edges to removed keyframes
    if (previous_strongest[x] == strongest[x]) continue;
    if (previous_strongest[x].valid() && batch.keyframe(previous_strongest[x]))
      settle(x, previous_strongest[x]);
    if (strongest[x].valid()) settle(x, strongest[x]);
  }

  for (const auto& [id, changes] : edits) {
    const Keyframe* keyframe = batch.keyframe(id);
    if (!keyframe) continue;
    std::vector<CovisibleKeyframe> edges;
    for (const auto& edge : keyframe->covisible)
      if (!changes.count(edge.id) && batch.keyframe(edge.id)) edges.push_back(edge);
    for (const auto& [other, w] : changes)
      if (w > 0) edges.push_back({other, w});
    std::sort(edges.begin(), edges.end(), [](const CovisibleKeyframe& a, const CovisibleKeyframe& b) {
      return stronger({a.id, a.shared_landmarks}, {b.id, b.shared_landmarks});
    });
    const bool same =
        std::equal(edges.begin(), edges.end(), keyframe->covisible.begin(), keyframe->covisible.end(),
                   [](const CovisibleKeyframe& a, const CovisibleKeyframe& b) {
                     return a.id == b.id && a.shared_landmarks == b.shared_landmarks;
                   });
    if (!same) batch.editKeyframe(id).covisible = std::move(edges);
  }
}

}  // namespace

namespace {

// A keyframe built against a map from before one or more loop corrections: its pose and the landmarks it
// creates are moved by what each correction did to the keyframe it shares most landmarks with (the parent
// it is about to get), and that motion is recorded so its own children can follow it. `map` is edited only
// in its correction records.
KeyframeInsertion catchUp(const KeyframeInsertion& built, KeyframeMap& map) {
  KeyframeInsertion moved = built;
  std::unordered_map<SampleId, int> shared;
  for (const auto& match : built.observed)
    if (const MapPoint* point = map.points.find(match.landmark))
      for (const auto& observation : point->observations)
        ++shared[observation.sample];
  SampleId partner;
  int most = 0;
  for (const auto& [id, count] : shared)
    if (count > most || (count == most && id < partner)) partner = id, most = count;
  for (auto& record : map.corrections) {
    if (record->epoch <= built.correction_epoch) continue;
    const SE3 delta = record->deltaOf(partner, map);
    moved.sample.T_world_camera = delta * moved.sample.T_world_camera;
    for (NewLandmark& created : moved.created)
      created.landmark.position_world = delta * created.landmark.position_world;
    auto extended = std::make_shared<LoopCorrectionRecord>(*record);
    extended->deltas[built.sample.id] = delta;
    record = std::move(extended);
  }
  return moved;
}

// The batch's keyframe poses and landmark positions are a correction computed on an earlier version: every
// keyframe and landmark it does not name moves rigidly with the keyframe it hangs from (spanning-tree
// parent; reference keyframe), and the correction is recorded as a new epoch.
void applyLoopCorrection(MapBatch& batch, KeyframeMap& next, const MapChange& change) {
  auto record = std::make_shared<LoopCorrectionRecord>();
  record->epoch = next.correction_epoch + 1;
  for (const auto& pose : change.keyframe_poses)
    if (const Keyframe* k = batch.keyframe(pose.keyframe))
      record->deltas[pose.keyframe] = pose.T_world_camera * k->sample.T_world_camera.inverse();
  // Parent chains are read from the version before this batch (a correction batch inserts no keyframes).
  std::vector<std::pair<SampleId, SE3>> unnamed;
  next.keyframes.forEach([&](const auto& keyframe) {
    const SampleId id = keyframe->sample.id;
    if (!record->deltas.count(id)) unnamed.emplace_back(id, record->deltaOf(id, next));
  });
  for (const auto& [id, delta] : unnamed)
    record->deltas.emplace(id, delta);
  for (const auto& [id, delta] : record->deltas)
    if (batch.keyframe(id)) {
      SE3& pose = batch.editKeyframe(id).sample.T_world_camera;
      pose = delta * pose;
    }
  std::unordered_set<LandmarkId> named;
  for (const auto& position : change.landmark_positions)
    if (batch.point(position.landmark)) {
      named.insert(position.landmark);
      batch.movePoint(position.landmark).landmark.position_world = position.position_world;
    }
  std::vector<std::pair<LandmarkId, SE3>> moved;
  next.points.forEach([&](const auto& value) {
    const MapPoint& point = *value;
    const LandmarkId id = point.landmark.id;
    if (named.count(id) || point.observations.empty()) return;
    const SampleId anchor = next.keyframes.contains(point.landmark.reference_sample)
                                ? point.landmark.reference_sample
                                : point.observations.front().sample;
    moved.emplace_back(id, record->deltaOf(anchor, next));
  });
  for (const auto& [id, delta] : moved)
    if (batch.point(id)) {
      Eigen::Vector3d& position = batch.movePoint(id).landmark.position_world;
      position = delta * position;
    }
  next.correction_epoch = record->epoch;
  next.corrections.push_back(std::move(record));
  if (next.corrections.size() > KeyframeMap::kKeptCorrections)
    next.corrections.erase(next.corrections.begin());
}

}  // namespace

KeyframeMapStore::KeyframeMapStore(const Options& options) : options_(options) {}

KeyframeMapStore::KeyframeMapStore(Parameters& p)
    : KeyframeMapStore(Options{p.get<int>(
          "min_covisibility_weight", 15, [](const int& v) { return v >= 1; }, "at least 1")}) {}

void KeyframeMapStore::apply(const MapChange& change) {
  const auto base = snapshots_.latest();
  KeyframeMap next = base->value;
  MapBatch batch(next);

  for (const KeyframeInsertion& built : change.insertions) {
    std::optional<KeyframeInsertion> moved;
    if (built.correction_epoch < next.correction_epoch) moved = catchUp(built, next);
    const KeyframeInsertion& insertion = moved ? *moved : built;
    insertKeyframe(batch, insertion);
    const SampleId id = insertion.sample.id;
    if (batch.keyframe(id) && (!next.newest_keyframe.valid() || next.newest_keyframe < id))
      next.newest_keyframe = id;
  }
  for (const auto& statistics : change.statistics) {
    if (!batch.point(statistics.landmark)) continue;
    Landmark& landmark = batch.editPoint(statistics.landmark).landmark;
    landmark.visible_count += statistics.visible;
    landmark.found_count += statistics.found;
  }
  for (const auto& added : change.added_landmarks)
    addLandmark(batch, added);
  for (const auto& observation : change.added_observations)
    addObservation(batch, observation);
  std::unordered_map<LandmarkId, LandmarkId> merged_into;
  for (const auto& fusion : change.fusions)
    fuse(batch, fusion, merged_into);
  for (const auto& observation : change.removed_observations)
    removeObservation(batch, observation);
  for (const LandmarkId id : change.removed_landmarks)
    removeLandmark(batch, id);
  std::unordered_set<SampleId> lost_neighbours;
  std::vector<std::pair<SampleId, RetiredKeyframe>> retired;
  for (const SampleId id : change.removed_keyframes)
    removeKeyframe(batch, id, lost_neighbours, retired);
  if (!retired.empty()) {
    PersistentTable<SampleId, RetiredKeyframe>::Editor editor(next.retired);
    for (auto& [id, entry] : retired)
      editor.set(id, std::make_shared<const RetiredKeyframe>(entry));
    next.retired = std::move(editor).commit();
  }
  if (change.loop_correction) {
    applyLoopCorrection(batch, next, change);
  } else {
    for (const auto& pose : change.keyframe_poses)
      if (batch.keyframe(pose.keyframe))
        batch.editKeyframe(pose.keyframe).sample.T_world_camera = pose.T_world_camera;
    for (const auto& position : change.landmark_positions)
      if (batch.point(position.landmark))
        batch.movePoint(position.landmark).landmark.position_world = position.position_world;
  }

  for (const auto& [id, observations_changed] : batch.refresh()) {
    const MapPoint* point = batch.point(id);
    if (!point) continue;
    if (point->observations.empty())
      batch.erasePoint(id);
    else
      refreshPoint(batch, batch.editPoint(id), observations_changed);
  }
  updateCovisibility(batch, lost_neighbours, options_.min_covisibility_weight);

  std::move(batch).commit(next);
  snapshots_.publish(std::move(next));
}

void KeyframeMapStore::restore(KeyframeMap map) {
  snapshots_.publish(std::move(map));
  snapshots_.releaseWriter();
}

void KeyframeMapStore::registerWith(ComponentRegistry& registry) {
  registry.add<KeyframeMapStorage, KeyframeMapStore>(
      "keyframe_map_store", "versioned keyframe/map-point store with covisibility graph and spanning tree");
}

}  // namespace modslam
