#include "components/storage/keyframe_map.hpp"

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

}  // namespace modslam
