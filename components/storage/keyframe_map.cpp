#include "components/storage/keyframe_map.hpp"

namespace modslam {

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
