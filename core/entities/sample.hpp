// Sample S_t: everything known about one moment in time. In the ORB-SLAM2-style composition a stored
// Sample is a keyframe. Samples held by the map are immutable and shared between map versions; the
// features (the bulky part) sit behind their own shared pointer, so a pose correction copies only the small
// header.
#pragma once

#include <memory>
#include <optional>
#include <vector>

#include "core/entities/feature.hpp"
#include "core/geometry/se3.hpp"

namespace modslam {

// Sparse bag-of-words vector: (word, weight) sorted by word.
using BowVector = std::vector<std::pair<WordId, float>>;

struct Sample {
  SampleId id;
  double stamp = 0;
  std::shared_ptr<const FeatureSet> features;
  SE3 T_world_camera;           // estimated pose x_t
  std::optional<SE3> odometry;  // raw odometry u_t, when an external source provides one
  BowVector bow;                // empty until a visual-word component fills it
  double weight = 0;            // importance (RTAB-Map-style rehearsal); unused by ORB-SLAM2-style
};

}  // namespace modslam
