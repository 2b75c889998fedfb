#include "components/memory/working_memory_store.hpp"

#include <algorithm>
#include <set>

#include "core/logging/log.hpp"

namespace modslam {

namespace {

using KeyframeEditor = PersistentTable<SampleId, Keyframe>::Editor;
using PointEditor = PersistentTable<LandmarkId, MapPoint>::Editor;
using RetiredEditor = PersistentTable<SampleId, RetiredKeyframe>::Editor;

LandmarkId pointId(SampleId location, std::size_t index) {
  return LandmarkId(location.value * WorkingMemoryStore::kPointsPerLocation + index);
}

// A location's own point as a landmark seen from its pose, with the scale range tracking gives a new one.
Landmark landmarkOf(const MemoryLocation& location, std::size_t index) {
  const Sample& sample = location.sample;
  const auto& [feature, point_camera] = location.points_camera[index];
  Landmark landmark;
  landmark.id = pointId(sample.id, index);
  landmark.position_world = sample.T_world_camera * point_camera;
  landmark.reference_sample = sample.id;
  const double distance = point_camera.norm();
  if (distance > 1e-9)
    landmark.mean_viewing_direction = sample.T_world_camera.rotation() * (point_camera / distance);
  if (sample.features && feature < sample.features->size()) {
    const FeatureSet& features = *sample.features;
    landmark.descriptor = features.descriptors.row(static_cast<int>(feature));
    const ScalePyramid& pyramid = features.pyramid;
    const int octave = features.keypoints[feature].octave;
    if (octave >= 0 && octave < pyramid.levels && pyramid.levels <= static_cast<int>(pyramid.scale.size())) {
      landmark.max_distance = distance * pyramid.scale[octave];
      landmark.min_distance = landmark.max_distance / pyramid.scale[pyramid.levels - 1];
    }
  }
  return landmark;
}

std::size_t keptPoints(const MemoryLocation& location) {
  return std::min<std::size_t>(location.points_camera.size(), WorkingMemoryStore::kPointsPerLocation);
}

void erasePoints(const Keyframe& keyframe, PointEditor& points) {
  if (!keyframe.landmarks) return;
  for (const LandmarkId& id : *keyframe.landmarks)
    if (id.valid()) points.erase(id);
}

// The location as a keyframe observing its own points, the points written at its current pose;
// `parent` is the spanning-tree parent.
void putKeyframe(const MemoryLocation& location, SampleId parent, KeyframeEditor& keyframes,
                 PointEditor& points) {
  if (const auto previous = keyframes.get(location.sample.id)) erasePoints(*previous, points);
  auto observed = std::make_shared<std::vector<LandmarkId>>(
      location.sample.features ? location.sample.features->size() : 0, LandmarkId());
  for (std::size_t i = 0; i < keptPoints(location); ++i) {
    const FeatureIndex feature = location.points_camera[i].first;
    if (feature >= observed->size()) continue;
    auto point = std::make_shared<MapPoint>();
    point->landmark = landmarkOf(location, i);
    point->observations.push_back({point->landmark.id, location.sample.id, feature});
    const LandmarkId id = point->landmark.id;
    (*observed)[feature] = id;
    points.set(id, std::move(point));
  }
  auto keyframe = std::make_shared<Keyframe>();
  keyframe->sample = location.sample;
  keyframe->landmarks = std::move(observed);
  keyframe->parent = parent;
  keyframes.set(location.sample.id, std::move(keyframe));
}

// The keyframe with the location's sample as now (weight, bag) but the pose its points were written at, so
// that the keyframe and its points stay one rigid body.
void updateKeyframe(const MemoryLocation& location, SampleId parent, const Keyframe& previous,
                    KeyframeEditor& keyframes) {
  auto keyframe = std::make_shared<Keyframe>(previous);
  const SE3 written = previous.sample.T_world_camera;
  keyframe->sample = location.sample;
  keyframe->sample.T_world_camera = written;
  keyframe->parent = parent;
  keyframes.set(location.sample.id, std::move(keyframe));
}

// An upper bound of how far any of the location's points moves from pose `from` to pose `to`: a point p
// moves by |dt + (dR - I) p| <= |dt| + angle(dR) |p|.
double largestPointMotion(const SE3& from, const SE3& to, double farthest_point) {
  const SE3 delta = to * from.inverse();
  return delta.translation().norm() + Eigen::AngleAxisd(delta.rotation()).angle() * farthest_point;
}

double farthestPoint(const MemoryLocation& location) {
  double farthest = 0;
  for (const auto& [feature, point] : location.points_camera)
    farthest = std::max(farthest, point.norm());
  return farthest;
}

bool sameLink(const MemoryLink& link, SampleId from, SampleId to) {
  return link.from == from && link.to == to;
}

}  // namespace

namespace {
WorkingMemory emptyMemory(std::shared_ptr<const Versioned<KeyframeMap>> map) {
  WorkingMemory memory;
  memory.map = std::move(map);
  return memory;
}
}  // namespace

WorkingMemoryStore::WorkingMemoryStore() : WorkingMemoryStore(Options{}) {}

WorkingMemoryStore::WorkingMemoryStore(const Options& options)
    : options_(options), snapshots_(emptyMemory(maps_.latest())) {
  if (!(options_.point_tolerance_m >= 0))
    throw ConfigError("working_memory_store.point_tolerance_m: must be >= 0 (metres)");
}

WorkingMemoryStore::WorkingMemoryStore(Parameters& parameters)
    : WorkingMemoryStore(Options{parameters.get<double>("point_tolerance_m", Options{}.point_tolerance_m)}) {}

void WorkingMemoryStore::apply(const WorkingMemoryChange& change) {
  const auto previous = snapshots_.latest();
  WorkingMemory memory = previous->value;
  const KeyframeMap& previous_map = memory.map ? memory.map->value : KeyframeMap{};
  KeyframeEditor keyframes(previous_map.keyframes);
  PointEditor points(previous_map.points);
  RetiredEditor retired(previous_map.retired);
  // Locations whose keyframe (pose, points) must be rewritten, with their location as now.
  std::set<SampleId> rewrite;
  std::set<SampleId> inserted;  // written whole: new, or retrieved (their points were erased at transfer)
  const auto edit = [&](SampleId id) -> MemoryLocation* {
    const auto it = memory.locations.find(id);
    if (it == memory.locations.end()) return nullptr;
    auto copy = std::make_shared<MemoryLocation>(*it->second);
    MemoryLocation* raw = copy.get();
    it->second = std::move(copy);
    return raw;
  };

  for (const auto& location : change.insertions) {
    if (!location || !location->sample.id.valid()) continue;
    if (location->points_camera.size() > kPointsPerLocation)
      log::get("memory")->warn("location {} has {} points; working memory keeps {}",
                               location->sample.id.value, location->points_camera.size(), kPointsPerLocation);
    memory.locations[location->sample.id] = location;
    retired.erase(location->sample.id);  // a retrieved location is in working memory again
    inserted.insert(location->sample.id);
    rewrite.insert(location->sample.id);
  }
  for (const SampleId id : change.weight_increments)
    if (MemoryLocation* location = edit(id)) {
      location->sample.weight += 1;
      rewrite.insert(id);
    }
  // The keyframe view does not show bags (nothing reading it compares them), so it is not rewritten.
  for (const auto& [id, bag] : change.bags)
    if (MemoryLocation* location = edit(id)) location->sample.bow = bag;
  for (const auto& [id, pose] : change.optimised_poses)
    if (MemoryLocation* location = edit(id)) {
      location->sample.T_world_camera = pose;
      rewrite.insert(id);
    }
  for (const MemoryLink& link : change.added_links) {
    if (link.from == link.to || !memory.locations.count(link.from) || !memory.locations.count(link.to))
      continue;
    std::erase_if(memory.links, [&](const MemoryLink& l) { return sameLink(l, link.from, link.to); });
    memory.links.push_back(link);
  }
  for (const auto& [from, to] : change.removed_links)
    std::erase_if(memory.links, [&](const MemoryLink& l) { return sameLink(l, from, to); });

  for (const SampleId id : rewrite) {
    const auto it = memory.locations.find(id);
    if (it == memory.locations.end()) continue;
    const MemoryLocation& location = *it->second;
    // The spanning-tree parent: the previous location stored (the odometry chain).
    const auto older = std::make_reverse_iterator(it);
    const SampleId parent = older == memory.locations.rend() ? SampleId() : older->first;
    const auto previous = keyframes.get(id);
    // The previous keyframe's pose is the one its points were written at (updateKeyframe keeps it).
    if (previous && !inserted.count(id) &&
        largestPointMotion(previous->sample.T_world_camera, location.sample.T_world_camera,
                           farthestPoint(location)) <= options_.point_tolerance_m) {
      updateKeyframe(location, parent, *previous, keyframes);
      continue;
    }
    putKeyframe(location, parent, keyframes, points);
  }

  for (const SampleId id : change.removals) {
    const auto it = memory.locations.find(id);
    if (it == memory.locations.end()) continue;
    // Its pose from now on follows the nearest newer location still here (else the nearest older).
    auto anchor = std::next(it);
    while (anchor != memory.locations.end() &&
           std::find(change.removals.begin(), change.removals.end(), anchor->first) != change.removals.end())
      ++anchor;
    if (anchor == memory.locations.end() && it != memory.locations.begin()) anchor = std::prev(it);
    if (anchor != memory.locations.end() && anchor->first != id) {
      const SE3 T_anchor_location =
          anchor->second->sample.T_world_camera.inverse() * it->second->sample.T_world_camera;
      retired.set(id, std::make_shared<RetiredKeyframe>(RetiredKeyframe{anchor->first, T_anchor_location}));
    }
    if (const auto keyframe = keyframes.get(id)) erasePoints(*keyframe, points);
    keyframes.erase(id);
    memory.locations.erase(it);
    std::erase_if(memory.links, [&](const MemoryLink& l) { return l.from == id || l.to == id; });
  }

  for (const auto& merge : change.merges)
    if (merge.merged != merge.into && memory.locations.count(merge.into))
      retired.set(merge.merged,
                  std::make_shared<RetiredKeyframe>(RetiredKeyframe{merge.into, merge.T_into_merged}));

  memory.newest = memory.locations.empty() ? SampleId() : memory.locations.rbegin()->first;
  KeyframeMap map;
  map.keyframes = std::move(keyframes).commit();
  map.points = std::move(points).commit();
  map.retired = std::move(retired).commit();
  map.newest_keyframe = memory.newest;
  maps_.publish(std::move(map));
  memory.map = maps_.latest();
  snapshots_.publish(std::move(memory));
}

void WorkingMemoryStore::registerWith(ComponentRegistry& registry) {
  registry.add<WorkingMemoryStorage, WorkingMemoryStore>(
      "working_memory_store", "DS: working memory (RAM): locations, links and their keyframe-map view");
}

}  // namespace modslam
