// Pairing of ground-truth and estimated poses by timestamp, as the TUM RGB-D benchmark's associate.py does
// it, so that ATE figures are computed over the same pairs as published tables.
#pragma once

#include <cstddef>
#include <vector>

#include "core/geometry/trajectory.hpp"

namespace modslam {

struct AssociatedPair {
  std::size_t gt_index = 0;   // index into the ground-truth trajectory as given (need not be sorted)
  std::size_t est_index = 0;  // index into the estimated trajectory as given
};

// Every (gt, est) pair with |t_gt - t_est| < max_dt is a candidate (strictly less, as associate.py);
// candidates are taken greedily in order of increasing |dt| (ties by gt stamp, then est stamp, as Python's
// tuple sort), accepting a pair only when neither stamp is used yet. So each pose is used at most once and
// the closest pairs win. The result is ordered by ground-truth stamp.
std::vector<AssociatedPair> associateByStamp(const Trajectory& gt, const Trajectory& est, double max_dt);

}  // namespace modslam
