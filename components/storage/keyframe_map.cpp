#include "components/storage/keyframe_map.hpp"

#include <unordered_set>

namespace modslam {

SE3 LoopCorrectionRecord::deltaOf(SampleId keyframe, const KeyframeMap& map) const {
  // The spanning tree is acyclic, but bound the walk anyway: a damaged tree must not hang a reader.
  for (std::size_t step = 0; keyframe.valid() && step <= map.keyframes.size(); ++step) {
    if (const auto it = deltas.find(keyframe); it != deltas.end()) return it->second;
    const Keyframe* k = map.keyframes.find(keyframe);
    if (!k) break;
    keyframe = k->parent;
  }
  return SE3();
}

std::optional<SE3> keyframePose(const KeyframeMap& map, SampleId id) {
  SE3 T_keyframe_culled;  // from the keyframe reached so far to the one asked for
  for (std::size_t step = 0; step <= map.retired.size(); ++step) {
    if (const Keyframe* keyframe = map.keyframes.find(id))
      return keyframe->sample.T_world_camera * T_keyframe_culled;
    const RetiredKeyframe* retired = map.retired.find(id);
    if (!retired) return std::nullopt;
    T_keyframe_culled = retired->T_parent_keyframe * T_keyframe_culled;
    id = retired->parent;
  }
  return std::nullopt;
}

MapDifference difference(const KeyframeMap& older, const KeyframeMap& newer) {
  MapDifference out;
  newer.keyframes.forEachDifference(older.keyframes, [&](SampleId id, const Keyframe*, const Keyframe* now) {
    (now ? out.keyframes_changed : out.keyframes_removed).push_back(id);
  });
  newer.points.forEachDifference(older.points, [&](LandmarkId id, const MapPoint*, const MapPoint* now) {
    (now ? out.points_changed : out.points_removed).push_back(id);
  });
  return out;
}

std::unordered_map<SampleId, SampleId> mapIdsOf(const KeyframeMap& map,
                                                const std::vector<C6SampleSample>& loops) {
  std::unordered_map<SampleId, SampleId> root;
  const auto rootOf = [&](SampleId id) {
    std::vector<SampleId> path;
    SampleId at = id;
    while (true) {
      if (const auto known = root.find(at); known != root.end()) {
        at = known->second;
        break;
      }
      path.push_back(at);
      const auto keyframe = map.keyframe(at);
      if (path.size() > map.keyframes.size()) break;  // a damaged (cyclic) tree must not hang a reader
      if (!keyframe || !keyframe->parent.valid()) break;
      at = keyframe->parent;
    }
    for (const SampleId k : path)
      root[k] = at;
    return at;
  };
  map.keyframes.forEach(
      [&](const std::shared_ptr<const Keyframe>& keyframe) { rootOf(keyframe->sample.id); });
  std::unordered_map<SampleId, SampleId> joined;  // union-find over the roots
  const auto find = [&](SampleId r) {
    while (joined.count(r) && joined[r] != r)
      r = joined[r];
    return r;
  };
  for (const C6SampleSample& loop : loops) {
    if (!root.count(loop.from) || !root.count(loop.to)) continue;
    const SampleId a = find(root[loop.from]), b = find(root[loop.to]);
    if (a != b) joined[std::max(a, b)] = std::min(a, b);
  }
  for (auto& [keyframe, r] : root)
    r = find(r);
  return root;
}

std::size_t mapCount(const KeyframeMap& map, const std::vector<C6SampleSample>& loops) {
  std::unordered_set<SampleId> maps;
  for (const auto& [keyframe, id] : mapIdsOf(map, loops))
    maps.insert(id);
  return maps.size();
}

}  // namespace modslam
