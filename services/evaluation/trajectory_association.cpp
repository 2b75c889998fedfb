#include "services/evaluation/trajectory_association.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace modslam {

namespace {

std::vector<std::size_t> indicesByStamp(const Trajectory& trajectory) {
  std::vector<std::size_t> order(trajectory.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return trajectory[a].stamp < trajectory[b].stamp; });
  return order;
}

struct Candidate {
  double dt;
  std::size_t gt_index;
  std::size_t est_index;
};

}  // namespace

std::vector<AssociatedPair> associateByStamp(const Trajectory& gt, const Trajectory& est, double max_dt) {
  const std::vector<std::size_t> gt_order = indicesByStamp(gt);
  std::vector<double> gt_stamps(gt_order.size());
  for (std::size_t k = 0; k < gt_order.size(); ++k)
    gt_stamps[k] = gt[gt_order[k]].stamp;

  // Only gt stamps near t can qualify, so a sorted window replaces the all-pairs scan of associate.py. The
  // window is twice as wide as needed so that rounding in t -/+ max_dt cannot drop a candidate: membership is
  // decided by the same |t_gt - t_est| < max_dt test as the script's.
  std::vector<Candidate> candidates;
  for (std::size_t e = 0; e < est.size(); ++e) {
    const double t = est[e].stamp;
    auto it = std::lower_bound(gt_stamps.begin(), gt_stamps.end(), t - 2 * max_dt);
    for (; it != gt_stamps.end() && *it <= t + 2 * max_dt; ++it) {
      const double dt = std::abs(*it - t);
      if (dt < max_dt)
        candidates.push_back({dt, gt_order[static_cast<std::size_t>(it - gt_stamps.begin())], e});
    }
  }
  std::sort(candidates.begin(), candidates.end(), [&](const Candidate& a, const Candidate& b) {
    if (a.dt != b.dt) return a.dt < b.dt;
    if (gt[a.gt_index].stamp != gt[b.gt_index].stamp) return gt[a.gt_index].stamp < gt[b.gt_index].stamp;
    if (est[a.est_index].stamp != est[b.est_index].stamp)
      return est[a.est_index].stamp < est[b.est_index].stamp;
    // Duplicate stamps: fall back to file order so the result is deterministic.
    return a.gt_index != b.gt_index ? a.gt_index < b.gt_index : a.est_index < b.est_index;
  });

  std::vector<bool> gt_used(gt.size(), false);
  std::vector<bool> est_used(est.size(), false);
  std::vector<AssociatedPair> pairs;
  for (const Candidate& c : candidates) {
    if (gt_used[c.gt_index] || est_used[c.est_index]) continue;
    gt_used[c.gt_index] = true;
    est_used[c.est_index] = true;
    pairs.push_back({c.gt_index, c.est_index});
  }
  std::sort(pairs.begin(), pairs.end(), [&](const AssociatedPair& a, const AssociatedPair& b) {
    if (gt[a.gt_index].stamp != gt[b.gt_index].stamp) return gt[a.gt_index].stamp < gt[b.gt_index].stamp;
    if (est[a.est_index].stamp != est[b.est_index].stamp)
      return est[a.est_index].stamp < est[b.est_index].stamp;
    return a.gt_index < b.gt_index;
  });
  return pairs;
}

}  // namespace modslam
