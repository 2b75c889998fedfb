// Closed-form least-squares alignment of estimated positions to ground truth (Horn / Umeyama), the step that
// makes an absolute trajectory error independent of the arbitrary world frame the estimator started in.
#pragma once

#include <stdexcept>
#include <vector>

#include <Eigen/Core>

#include "core/geometry/se3.hpp"

namespace modslam {

// Evaluation cannot produce a meaningful figure from the given data (too few matches, degenerate input).
class EvaluationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Maps estimated positions into the ground-truth frame: p_gt = scale * R * p_est + t, with (R, t) = T_gt_est.
struct Alignment {
  SE3 T_gt_est;
  double scale = 1.0;

  Eigen::Vector3d apply(const Eigen::Vector3d& p_est) const {
    return scale * (T_gt_est.rotation() * p_est) + T_gt_est.translation();
  }
};

// Minimises sum |gt_k - (s R est_k + t)|^2 over R, t (and s when with_scale) in closed form: SVD of the
// cross-covariance, with the sign fix that keeps R a rotation when the best orthogonal fit is a reflection.
// Without scale this is the rotation evaluate_ate.py's Horn alignment computes. Throws EvaluationError for
// fewer than 3 points, mismatched sizes, or (with scale) estimated positions that are all the same point.
Alignment alignUmeyama(const std::vector<Eigen::Vector3d>& est, const std::vector<Eigen::Vector3d>& gt,
                       bool with_scale);

}  // namespace modslam
