// The batches the map store's single writer applies. Tracking produces keyframe insertions and landmark
// statistics; mapping and loop closing (later) add culls, optimisation results and loop corrections.
#pragma once

#include <vector>

#include "core/correspondence/correspondences.hpp"
#include "core/entities/landmark.hpp"
#include "core/entities/sample.hpp"

namespace modslam {

struct NewLandmark {
  Landmark landmark;
  FeatureIndex feature = 0;  // the new keyframe's feature that created it (its first observation)
};

struct KeyframeInsertion {
  Sample sample;                            // pose and features of the new keyframe
  std::vector<C2FeatureLandmark> observed;  // its features matched to landmarks already in the map
  std::vector<NewLandmark> created;         // landmarks created from its features (depth or stereo)
};

// Tracking's observation statistics for one landmark since the last report: predicted visible vs matched.
struct LandmarkStatistics {
  LandmarkId landmark;
  std::uint32_t visible = 0;
  std::uint32_t found = 0;
};

struct MapChange {
  std::vector<KeyframeInsertion> insertions;
  std::vector<LandmarkStatistics> statistics;
};

}  // namespace modslam
