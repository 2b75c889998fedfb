#include "services/evaluation/trajectory_evaluation.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <numbers>
#include <string>

#include <nlohmann/json.hpp>

namespace modslam {

namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

struct SortedTrajectory {
  std::vector<double> stamps;
  std::vector<const SE3*> poses;
};

SortedTrajectory sortedByStamp(const Trajectory& trajectory) {
  std::vector<const StampedPose*> order;
  order.reserve(trajectory.size());
  for (const StampedPose& p : trajectory)
    order.push_back(&p);
  std::stable_sort(order.begin(), order.end(),
                   [](const StampedPose* a, const StampedPose* b) { return a->stamp < b->stamp; });
  SortedTrajectory sorted;
  for (const StampedPose* p : order) {
    sorted.stamps.push_back(p->stamp);
    sorted.poses.push_back(&p->T_world_camera);
  }
  return sorted;
}

// Index of the stamp nearest to t in a non-empty sorted list; the earlier one on a tie.
std::size_t nearestIndex(const std::vector<double>& stamps, double t) {
  const auto upper = std::lower_bound(stamps.begin(), stamps.end(), t);
  if (upper == stamps.begin()) return 0;
  const auto lower = std::prev(upper);
  if (upper == stamps.end() || t - *lower <= *upper - t)
    return static_cast<std::size_t>(lower - stamps.begin());
  return static_cast<std::size_t>(upper - stamps.begin());
}

void validate(const EvaluationOptions& options) {
  if (!(std::isfinite(options.max_time_difference) && options.max_time_difference > 0))
    throw EvaluationError("max time difference must be positive, got " +
                          std::to_string(options.max_time_difference));
  if (!(std::isfinite(options.rpe_delta_seconds) && options.rpe_delta_seconds > 0))
    throw EvaluationError("RPE delta must be positive, got " + std::to_string(options.rpe_delta_seconds));
}

nlohmann::json figure(const ErrorStatistics& statistics, double value) {
  if (statistics.count == 0) return nullptr;
  return value;
}

}  // namespace

ErrorStatistics computeErrorStatistics(std::vector<double> errors) {
  ErrorStatistics s;
  s.count = errors.size();
  if (errors.empty()) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    s.rmse = s.mean = s.median = s.stddev = s.min = s.max = nan;
    return s;
  }
  const double n = static_cast<double>(errors.size());
  std::sort(errors.begin(), errors.end());
  double sum = 0;
  double sum_squares = 0;
  for (double e : errors) {
    sum += e;
    sum_squares += e * e;
  }
  s.mean = sum / n;
  s.rmse = std::sqrt(sum_squares / n);
  double squared_deviation = 0;
  for (double e : errors)
    squared_deviation += (e - s.mean) * (e - s.mean);
  s.stddev = std::sqrt(squared_deviation / n);
  const std::size_t middle = errors.size() / 2;
  s.median = errors.size() % 2 == 1 ? errors[middle] : 0.5 * (errors[middle - 1] + errors[middle]);
  s.min = errors.front();
  s.max = errors.back();
  return s;
}

std::vector<RelativeError> relativePoseErrors(const Trajectory& gt, const Trajectory& est,
                                              const EvaluationOptions& options, double est_scale) {
  validate(options);
  std::vector<RelativeError> errors;
  if (gt.empty() || est.size() < 2) return errors;
  const SortedTrajectory g = sortedByStamp(gt);
  const SortedTrajectory e = sortedByStamp(est);
  const std::size_t last = e.stamps.size() - 1;
  for (std::size_t i = 0; i < e.stamps.size(); ++i) {
    const std::size_t j = nearestIndex(e.stamps, e.stamps[i] + options.rpe_delta_seconds);
    if (j == last || j == i) continue;
    const std::size_t gi = nearestIndex(g.stamps, e.stamps[i]);
    const std::size_t gj = nearestIndex(g.stamps, e.stamps[j]);
    if (std::abs(g.stamps[gi] - e.stamps[i]) > options.max_time_difference ||
        std::abs(g.stamps[gj] - e.stamps[j]) > options.max_time_difference)
      continue;
    const SE3 gt_motion = g.poses[gi]->inverse() * *g.poses[gj];
    const SE3 est_motion_unscaled = e.poses[i]->inverse() * *e.poses[j];
    const SE3 est_motion(est_motion_unscaled.rotation(), est_scale * est_motion_unscaled.translation());
    const SE3 error = gt_motion.inverse() * est_motion;
    errors.push_back({e.stamps[i], e.stamps[j], g.stamps[gi], g.stamps[gj], error.translation().norm(),
                      error.rotationAngle() * kRadToDeg});
  }
  return errors;
}

TrajectoryEvaluation evaluateTrajectory(const Trajectory& gt, const Trajectory& est,
                                        const EvaluationOptions& options) {
  validate(options);
  TrajectoryEvaluation result;
  result.options = options;
  result.gt_poses = gt.size();
  result.est_poses = est.size();
  const std::vector<AssociatedPair> pairs = associateByStamp(gt, est, options.max_time_difference);
  result.matched_poses = pairs.size();
  if (pairs.size() < kMinimumMatchedPoses)
    throw EvaluationError("only " + std::to_string(pairs.size()) + " poses matched (of " +
                          std::to_string(gt.size()) + " ground-truth, " + std::to_string(est.size()) +
                          " estimated) within " + std::to_string(options.max_time_difference) +
                          " s; at least " + std::to_string(kMinimumMatchedPoses) +
                          " are needed. Do the stamps use the same clock and unit?");

  std::vector<Eigen::Vector3d> est_positions;
  std::vector<Eigen::Vector3d> gt_positions;
  est_positions.reserve(pairs.size());
  gt_positions.reserve(pairs.size());
  for (const AssociatedPair& p : pairs) {
    est_positions.push_back(est[p.est_index].T_world_camera.translation());
    gt_positions.push_back(gt[p.gt_index].T_world_camera.translation());
  }
  result.alignment = options.fixed_alignment ? *options.fixed_alignment
                                             : alignUmeyama(est_positions, gt_positions, options.align_sim3);

  std::vector<double> ate;
  ate.reserve(pairs.size());
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    AbsoluteError error;
    error.gt_stamp = gt[pairs[k].gt_index].stamp;
    error.est_stamp = est[pairs[k].est_index].stamp;
    error.gt_position = gt_positions[k];
    error.est_position_aligned = result.alignment.apply(est_positions[k]);
    error.error_m = (error.gt_position - error.est_position_aligned).norm();
    ate.push_back(error.error_m);
    result.ate_errors.push_back(error);
  }
  result.ate_m = computeErrorStatistics(std::move(ate));

  result.rpe_errors = relativePoseErrors(gt, est, options, result.alignment.scale);
  std::vector<double> translation;
  std::vector<double> rotation;
  for (const RelativeError& e : result.rpe_errors) {
    translation.push_back(e.translation_m);
    rotation.push_back(e.rotation_deg);
  }
  result.rpe_translation_m = computeErrorStatistics(std::move(translation));
  result.rpe_rotation_deg = computeErrorStatistics(std::move(rotation));
  return result;
}

nlohmann::json toJson(const TrajectoryEvaluation& evaluation) {
  nlohmann::json j;
  j["gt_poses"] = evaluation.gt_poses;
  j["est_poses"] = evaluation.est_poses;
  j["matched_poses"] = evaluation.matched_poses;
  j["max_time_difference_s"] = evaluation.options.max_time_difference;

  const ErrorStatistics& ate = evaluation.ate_m;
  j["ate_rmse_m"] = figure(ate, ate.rmse);
  j["ate_mean_m"] = figure(ate, ate.mean);
  j["ate_median_m"] = figure(ate, ate.median);
  j["ate_std_m"] = figure(ate, ate.stddev);
  j["ate_min_m"] = figure(ate, ate.min);
  j["ate_max_m"] = figure(ate, ate.max);

  const ErrorStatistics& rt = evaluation.rpe_translation_m;
  const ErrorStatistics& rr = evaluation.rpe_rotation_deg;
  j["rpe_delta_s"] = evaluation.options.rpe_delta_seconds;
  j["rpe_pairs"] = rt.count;
  j["rpe_trans_rmse_m"] = figure(rt, rt.rmse);
  j["rpe_trans_mean_m"] = figure(rt, rt.mean);
  j["rpe_trans_median_m"] = figure(rt, rt.median);
  j["rpe_trans_max_m"] = figure(rt, rt.max);
  j["rpe_rot_rmse_deg"] = figure(rr, rr.rmse);
  j["rpe_rot_mean_deg"] = figure(rr, rr.mean);
  j["rpe_rot_median_deg"] = figure(rr, rr.median);
  j["rpe_rot_max_deg"] = figure(rr, rr.max);

  const SE3& T = evaluation.alignment.T_gt_est;
  const Eigen::Quaterniond& q = T.rotation();
  j["alignment"] = {
      {"type", evaluation.options.align_sim3 ? "sim3" : "se3"},
      {"scale", evaluation.alignment.scale},
      {"translation", {T.translation().x(), T.translation().y(), T.translation().z()}},
      {"quaternion_xyzw", {q.x(), q.y(), q.z(), q.w()}},
  };
  return j;
}

Alignment alignmentOf(const Trajectory& gt, const Trajectory& est, const EvaluationOptions& options) {
  EvaluationOptions fitted = options;
  fitted.fixed_alignment.reset();
  return evaluateTrajectory(gt, est, fitted).alignment;
}

}  // namespace modslam
