// Builds the bundle-adjustment problem of a set of keyframes from one map version: those keyframes free
// (except the root, which anchors the map's gauge), their landmarks, and every other keyframe observing those
// landmarks held fixed, with every observation among them. Local BA (a covisible window) and global BA (all
// keyframes, after a loop closure) share it.
#pragma once

#include <vector>

#include "components/mapping/mapping_inputs.hpp"

namespace modslam {

// Keyframes of `free` missing from the map are ignored. Keyframes come in id order, free ones first.
LocalBundleAdjustmentInput adjustmentProblem(const KeyframeMap& map, const std::vector<SampleId>& free,
                                             const PinholeCamera& camera, double bf);

}  // namespace modslam
