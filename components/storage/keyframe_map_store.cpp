#include "components/storage/keyframe_map_store.hpp"

#include <algorithm>
#include <unordered_map>
#include <unordered_set>

namespace modslam {

namespace {

using KeyframeEditor = PersistentTable<SampleId, Keyframe>::Editor;
using PointEditor = PersistentTable<LandmarkId, MapPoint>::Editor;

void addObservation(MapPoint& point, const C5LandmarkSample& observation,
                    const Eigen::Vector3d& camera_centre) {
  point.observations.push_back(observation);
  // Running mean of unit viewing directions: where the point has been seen from, for visibility checks.
  const Eigen::Vector3d direction = (point.landmark.position_world - camera_centre).normalized();
  const double n = static_cast<double>(point.observations.size());
  Eigen::Vector3d mean = point.landmark.mean_viewing_direction * ((n - 1) / n) + direction / n;
  if (mean.norm() > 1e-9) point.landmark.mean_viewing_direction = mean.normalized();
}

void linkCovisible(Keyframe& keyframe, SampleId other, int weight) {
  auto& edges = keyframe.covisible;
  auto it =
      std::find_if(edges.begin(), edges.end(), [&](const CovisibleKeyframe& e) { return e.id == other; });
  if (it != edges.end())
    it->shared_landmarks = weight;
  else
    edges.push_back({other, weight});
  std::stable_sort(edges.begin(), edges.end(), [](const CovisibleKeyframe& a, const CovisibleKeyframe& b) {
    return a.shared_landmarks > b.shared_landmarks;
  });
}

}  // namespace

KeyframeMapStore::KeyframeMapStore(const Options& options) : options_(options) {}

KeyframeMapStore::KeyframeMapStore(Parameters& p)
    : KeyframeMapStore(Options{p.get<int>(
          "min_covisibility_weight", 15, [](const int& v) { return v >= 1; }, "at least 1")}) {}

void KeyframeMapStore::apply(const MapChange& change) {
  const auto base = snapshots_.latest();
  KeyframeMap next = base->value;
  KeyframeEditor keyframes(next.keyframes);
  PointEditor points(next.points);

  for (const KeyframeInsertion& insertion : change.insertions) {
    const SampleId id = insertion.sample.id;
    const Eigen::Vector3d centre = insertion.sample.T_world_camera.translation();
    const std::size_t feature_count = insertion.sample.features ? insertion.sample.features->size() : 0;
    auto landmarks = std::make_shared<std::vector<LandmarkId>>(feature_count);
    std::unordered_set<LandmarkId> registered;  // a landmark is observed by at most one feature per keyframe

    for (const auto& match : insertion.observed) {
      if (match.feature >= feature_count || (*landmarks)[match.feature].valid()) continue;
      if (registered.count(match.landmark)) continue;
      const auto existing = points.get(match.landmark);
      if (!existing) continue;  // culled since tracking matched it
      MapPoint point = *existing;
      addObservation(point, C5LandmarkSample{match.landmark, id, match.feature}, centre);
      points.set(match.landmark, std::make_shared<const MapPoint>(std::move(point)));
      (*landmarks)[match.feature] = match.landmark;
      registered.insert(match.landmark);
    }
    for (const auto& created : insertion.created) {
      if (created.feature >= feature_count || (*landmarks)[created.feature].valid()) continue;
      if (!registered.insert(created.landmark.id).second) continue;
      MapPoint point{created.landmark, {}};
      point.landmark.reference_sample = id;
      addObservation(point, C5LandmarkSample{created.landmark.id, id, created.feature}, centre);
      points.set(created.landmark.id, std::make_shared<const MapPoint>(std::move(point)));
      (*landmarks)[created.feature] = created.landmark.id;
    }

    // Covisibility: keyframes sharing landmarks with the new one.
    std::unordered_map<SampleId, int> shared;
    for (const LandmarkId landmark : *landmarks) {
      if (!landmark.valid()) continue;
      for (const auto& observation : points.get(landmark)->observations)
        if (observation.sample != id) ++shared[observation.sample];
    }
    Keyframe keyframe{insertion.sample, landmarks, {}, SampleId()};
    SampleId strongest;
    int strongest_weight = 0;
    for (const auto& [other, weight] : shared)
      if (weight > strongest_weight || (weight == strongest_weight && other < strongest)) {
        strongest = other;
        strongest_weight = weight;
      }
    for (const auto& [other, weight] : shared) {
      if (weight < options_.min_covisibility_weight && other != strongest) continue;
      const auto neighbour = keyframes.get(other);
      if (!neighbour) continue;
      Keyframe updated = *neighbour;
      linkCovisible(updated, id, weight);
      keyframes.set(other, std::make_shared<const Keyframe>(std::move(updated)));
      linkCovisible(keyframe, other, weight);
    }
    keyframe.parent = strongest;  // spanning tree: attach to the neighbour sharing most landmarks
    keyframes.set(id, std::make_shared<const Keyframe>(std::move(keyframe)));
    if (!next.newest_keyframe.valid() || next.newest_keyframe < id) next.newest_keyframe = id;
  }

  for (const auto& statistics : change.statistics) {
    const auto existing = points.get(statistics.landmark);
    if (!existing) continue;
    MapPoint point = *existing;
    point.landmark.visible_count += statistics.visible;
    point.landmark.found_count += statistics.found;
    points.set(statistics.landmark, std::make_shared<const MapPoint>(std::move(point)));
  }

  next.keyframes = std::move(keyframes).commit();
  next.points = std::move(points).commit();
  snapshots_.publish(std::move(next));
}

void KeyframeMapStore::registerWith(ComponentRegistry& registry) {
  registry.add<DSComponent<MapChange, Versioned<KeyframeMap>>, KeyframeMapStore>(
      "keyframe_map_store", "versioned keyframe/map-point store with covisibility graph and spanning tree");
}

}  // namespace modslam
