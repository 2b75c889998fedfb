// Absolute trajectory error (ATE) and relative pose error (RPE) as the TUM RGB-D benchmark defines them
// (docs/evaluation.md), so modslam figures can be compared with published tables.
//
// ATE (evaluate_ate.py): associate by stamp (associateByStamp), align the matched estimated positions to the
// ground truth in closed form (rigid; Sim(3) only when asked), error = |p_gt - align(p_est)| per pair.
//
// RPE (evaluate_rpe.py --fixed_delta, delta in seconds). Pairing, and where we depart from the script:
//  - Pairs are built over all estimated poses sorted by stamp (not only the ATE matches): for each i, j is
//    the estimated pose whose stamp is nearest to t_i + delta. As in the script, a pair whose j is the last
//    estimated pose is dropped: that is how it discards pairs that would run past the end of the estimate.
//  - Departure: a pair with j == i (the next estimate is 2 delta or more away: a tracking gap) is dropped;
//    the script keeps it and scores it as a zero error, which flatters a run that lost tracking.
//  - Departure: every pair is used; the script keeps a random (seeded) 10000 when there are more, so on long
//    sequences its figure covers only part of the run.
//  - The ground-truth poses are those nearest in time to t_i and t_j; the pair is skipped when either is
//    further than max_time_difference away. The script uses twice the median ground-truth interval, which
//    is the same 0.02 s for the TUM sequences (100 Hz motion capture), and one tolerance serves both metrics.
//  - Departure: E = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j) as in the TUM paper, docs/evaluation.md and evo. The script
//    computes (P_j^-1 P_i)^-1 (Q_j^-1 Q_i) = (P_i^-1 P_j)(Q_i^-1 Q_j)^-1: the same rotation angle, but its
//    translation also picks up the rotation error times the distance moved.
//  - Translation error |trans(E)|; rotation error angle(E) = arccos((trace(R) - 1) / 2), computed from the
//    quaternion with atan2: the same angle, without arccos's loss of precision near zero.
//  - With Sim(3) alignment the estimated relative translations are multiplied by the alignment scale (the
//    script's --scale), so a monocular RPE is in metres.
#pragma once

#include <cstddef>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include "core/geometry/trajectory.hpp"
#include "services/evaluation/trajectory_alignment.hpp"
#include "services/evaluation/trajectory_association.hpp"

namespace modslam {

struct EvaluationOptions {
  double max_time_difference = 0.02;  // seconds; association and RPE ground-truth lookup
  double rpe_delta_seconds = 1.0;
  bool align_sim3 = false;  // monocular estimates only; RGB-D and stereo are evaluated rigidly
  // Evaluate in this alignment instead of fitting one: a later session in a loaded map is measured in the
  // map's frame, which the first session's alignment to the ground truth fixed (alignmentOf()).
  std::optional<Alignment> fixed_alignment;
};

// Summary of a set of errors, with numpy's conventions: population std, median of an even count is the mean
// of the two middle values. An empty set has count 0 and NaN for every figure.
struct ErrorStatistics {
  double rmse = 0;
  double mean = 0;
  double median = 0;
  double stddev = 0;
  double min = 0;
  double max = 0;
  std::size_t count = 0;
};

ErrorStatistics computeErrorStatistics(std::vector<double> errors);

struct AbsoluteError {
  double gt_stamp = 0;
  double est_stamp = 0;
  Eigen::Vector3d gt_position = Eigen::Vector3d::Zero();
  Eigen::Vector3d est_position_aligned = Eigen::Vector3d::Zero();
  double error_m = 0;
};

struct RelativeError {
  double est_stamp_i = 0;
  double est_stamp_j = 0;
  double gt_stamp_i = 0;
  double gt_stamp_j = 0;
  double translation_m = 0;
  double rotation_deg = 0;
};

// The RPE pairs described above, in order of t_i. est_scale multiplies the estimated relative translations.
std::vector<RelativeError> relativePoseErrors(const Trajectory& gt, const Trajectory& est,
                                              const EvaluationOptions& options, double est_scale = 1.0);

struct TrajectoryEvaluation {
  std::size_t gt_poses = 0;
  std::size_t est_poses = 0;
  std::size_t matched_poses = 0;
  EvaluationOptions options;
  Alignment alignment;
  ErrorStatistics ate_m;
  // count 0 (and NaN figures) when no pair spans the delta, e.g. an estimate shorter than delta.
  ErrorStatistics rpe_translation_m;
  ErrorStatistics rpe_rotation_deg;
  std::vector<AbsoluteError> ate_errors;  // one per matched pair, ordered by ground-truth stamp
  std::vector<RelativeError> rpe_errors;
};

inline constexpr std::size_t kMinimumMatchedPoses = 3;

// Throws EvaluationError when fewer than kMinimumMatchedPoses poses match (the message gives the count) or
// the options are not positive and finite.
TrajectoryEvaluation evaluateTrajectory(const Trajectory& gt, const Trajectory& est,
                                        const EvaluationOptions& options);

// Summary figures under flat keys (ate_rmse_m, rpe_trans_rmse_m, rpe_rot_rmse_deg, matched_poses, ...) plus
// the alignment; per-pair errors are left out to keep it small. Figures of an empty error set are null.
nlohmann::json toJson(const TrajectoryEvaluation& evaluation);

// The alignment evaluateTrajectory() fits between `est` and `gt` (for EvaluationOptions::fixed_alignment).
Alignment alignmentOf(const Trajectory& gt, const Trajectory& est, const EvaluationOptions& options);

}  // namespace modslam
