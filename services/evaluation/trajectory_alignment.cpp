#include "services/evaluation/trajectory_alignment.hpp"

#include <string>

#include <Eigen/SVD>

namespace modslam {

Alignment alignUmeyama(const std::vector<Eigen::Vector3d>& est, const std::vector<Eigen::Vector3d>& gt,
                       bool with_scale) {
  if (est.size() != gt.size())
    throw EvaluationError("alignment needs one ground-truth position per estimated position, got " +
                          std::to_string(gt.size()) + " and " + std::to_string(est.size()));
  if (est.size() < 3)
    throw EvaluationError("alignment needs at least 3 position pairs, got " + std::to_string(est.size()));

  const double n = static_cast<double>(est.size());
  Eigen::Vector3d mean_est = Eigen::Vector3d::Zero();
  Eigen::Vector3d mean_gt = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < est.size(); ++k) {
    mean_est += est[k];
    mean_gt += gt[k];
  }
  mean_est /= n;
  mean_gt /= n;

  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  double variance_est = 0;
  for (std::size_t k = 0; k < est.size(); ++k) {
    const Eigen::Vector3d d_est = est[k] - mean_est;
    covariance += (gt[k] - mean_gt) * d_est.transpose();
    variance_est += d_est.squaredNorm();
  }
  covariance /= n;
  variance_est /= n;

  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d sign = Eigen::Vector3d::Ones();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) sign.z() = -1;
  const Eigen::Matrix3d rotation = svd.matrixU() * sign.asDiagonal() * svd.matrixV().transpose();

  Alignment alignment;
  if (with_scale) {
    // Relative threshold: positions in any unit, but a spread below round-off leaves the scale undefined.
    if (!(variance_est > 1e-24 * (1.0 + mean_est.squaredNorm())))
      throw EvaluationError("Sim(3) alignment undefined: the estimated positions do not spread");
    alignment.scale = svd.singularValues().dot(sign) / variance_est;
  }
  alignment.T_gt_est = SE3(rotation, mean_gt - alignment.scale * (rotation * mean_est));
  return alignment;
}

}  // namespace modslam
