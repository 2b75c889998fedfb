#include "components/tracking/pose_optimizer.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>

#include <Eigen/Cholesky>
#include <ceres/ceres.h>

#include "components/optimisation/input_checks.hpp"
#include "components/optimisation/left_se3_manifold.hpp"
#include "components/optimisation/stereo_reprojection.hpp"
#include "core/composition/component_registry.hpp"

namespace modslam {

namespace {

constexpr int kPoseAmbientSize = LeftSe3Manifold::kAmbientSize;
constexpr int kPoseTangentSize = LeftSe3Manifold::kTangentSize;

using Intrinsics = ReprojectionIntrinsics;

struct Measurement : ReprojectionObservation {
  Eigen::Vector3d point_world;
  bool usable = true;  // finite values: in the problem
  bool active = true;  // takes part in the current round
};

using PoseJacobian = Eigen::Matrix<double, 3, kPoseTangentSize, Eigen::RowMajor>;

// Whitened reprojection residual (observed - predicted) of one measurement at pose T_camera_world = (q, t).
// Writes 2 or 3 residuals and, when asked, their derivative with respect to xi. Returns whether the point is
// in front of the camera.
bool reprojectionResidual(const Measurement& m, const Intrinsics& k, const Eigen::Quaterniond& q,
                          const Eigen::Vector3d& t, double* residual, PoseJacobian* jacobian) {
  const Eigen::Vector3d p = q * m.point_world + t;
  if (!jacobian) return modslam::reprojectionResidual(m, k, p, residual, nullptr);
  Eigen::Matrix3d d_residual_d_p;
  const bool in_front = modslam::reprojectionResidual(m, k, p, residual, &d_residual_d_p);
  // A left perturbation moves the camera-frame point by rho + phi x p, so row r of d(residual)/d(xi) is
  // [D_r, p x D_r] for D_r = d(residual_r)/dp.
  for (int r = 0; r < 3; ++r) {
    jacobian->row(r).head<3>() = d_residual_d_p.row(r);
    jacobian->row(r).tail<3>() = p.cross(d_residual_d_p.row(r).transpose()).transpose();
  }
  return in_front;
}

double chiSquare(const Measurement& m, const Intrinsics& k, const Eigen::Quaterniond& q,
                 const Eigen::Vector3d& t, bool* in_front) {
  double r[3] = {0, 0, 0};
  *in_front = reprojectionResidual(m, k, q, t, r, nullptr);
  return r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
}

using ConfigKeyPath = std::function<std::string(const std::string&)>;

void validate(const PoseOptimizer::Options& o, const ConfigKeyPath& key_path) {
  const auto fail = [&](const std::string& key, const std::string& expectation) {
    throw ConfigError(key_path(key) + ": must be " + expectation);
  };
  if (o.rounds < 1) fail("rounds", "an integer >= 1");
  if (o.iterations_per_round < 1) fail("iterations_per_round", "an integer >= 1");
  // Three points are the fewest that fix a 6-dof pose.
  if (o.min_inliers < 3) fail("min_inliers", "an integer >= 3");
  if (!(o.chi2_mono > 0)) fail("chi2_mono", "a positive number");
  if (!(o.chi2_stereo > 0)) fail("chi2_stereo", "a positive number");
}

PoseOptimizer::Options readOptions(Parameters& p) {
  PoseOptimizer::Options o;
  o.rounds = p.get<int>("rounds", o.rounds);
  o.iterations_per_round = p.get<int>("iterations_per_round", o.iterations_per_round);
  o.min_inliers = p.get<int>("min_inliers", o.min_inliers);
  o.chi2_mono = p.get<double>("chi2_mono", o.chi2_mono);
  o.chi2_stereo = p.get<double>("chi2_stereo", o.chi2_stereo);
  validate(o, [&](const std::string& key) { return p.keyPath(key); });
  return o;
}

SamplePoseEstimate failure(std::string reason) {
  SamplePoseEstimate result;
  result.failure_reason = std::move(reason);
  return result;
}

template <int kResiduals>
class ReprojectionCost final : public ceres::SizedCostFunction<kResiduals, kPoseAmbientSize> {
 public:
  void reset(const Measurement* measurement, const Intrinsics* intrinsics) {
    measurement_ = measurement;
    intrinsics_ = intrinsics;
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    // An outlier of the previous round keeps its residual block but contributes nothing, which is cheaper
    // than rebuilding the problem every round.
    if (!measurement_->active) {
      std::fill_n(residuals, kResiduals, 0.0);
      if (jacobians && jacobians[0]) std::fill_n(jacobians[0], kResiduals * kPoseAmbientSize, 0.0);
      return true;
    }
    const double* x = parameters[0];
    const Eigen::Quaterniond q(x[3], x[0], x[1], x[2]);
    const Eigen::Vector3d t(x[4], x[5], x[6]);
    if (!jacobians || !jacobians[0]) {
      reprojectionResidual(*measurement_, *intrinsics_, q, t, residuals, nullptr);
      return true;
    }
    PoseJacobian j;
    reprojectionResidual(*measurement_, *intrinsics_, q, t, residuals, &j);
    Eigen::Map<Eigen::Matrix<double, kResiduals, kPoseAmbientSize, Eigen::RowMajor>> out(jacobians[0]);
    out.template leftCols<kPoseTangentSize>() = j.template topRows<kResiduals>();
    out.template rightCols<1>().setZero();
    return true;
  }

 private:
  const Measurement* measurement_ = nullptr;
  const Intrinsics* intrinsics_ = nullptr;
};

}  // namespace

struct PoseOptimizer::Workspace {
  std::vector<Measurement> measurements;
  std::vector<std::unique_ptr<ReprojectionCost<2>>> mono_costs;
  std::vector<std::unique_ptr<ReprojectionCost<3>>> stereo_costs;
  std::unique_ptr<ceres::Context> context{ceres::Context::Create()};
  LeftSe3Manifold manifold;
};

PoseOptimizer::PoseOptimizer(Parameters& parameters) : PoseOptimizer(readOptions(parameters)) {}

PoseOptimizer::PoseOptimizer(const Options& options)
    : options_(options), workspace_(std::make_unique<Workspace>()) {
  validate(options_, [](const std::string& key) { return "ceres_pose_optimizer." + key; });
}

PoseOptimizer::~PoseOptimizer() = default;

void PoseOptimizer::registerWith(ComponentRegistry& registry) {
  registry.add<XComponent<PoseOptimizationInput>, PoseOptimizer>(
      "ceres_pose_optimizer",
      "pose-only optimisation: robust mono/stereo reprojection, chi-square outlier rounds");
}

SamplePoseEstimate PoseOptimizer::estimate(const PoseOptimizationInput& input) {
  if (!input.features || !input.matches) return failure("no features or no matches given");
  const FeatureSet& features = *input.features;
  const auto& matches = input.matches->items;
  if (input.landmark_positions.size() != matches.size())
    return failure("landmark_positions has " + std::to_string(input.landmark_positions.size()) +
                   " entries for " + std::to_string(matches.size()) + " matches");
  if (matches.size() < static_cast<std::size_t>(options_.min_inliers))
    return failure("too few matches (" + std::to_string(matches.size()) + " < " +
                   std::to_string(options_.min_inliers) + ")");

  const Intrinsics intrinsics{input.camera.fx(), input.camera.fy(), input.camera.cx(), input.camera.cy(),
                              input.bf};
  // Bad data makes an invalid estimate, never an exception (the tracking thread catches none) and never a
  // Ceres failure: a non-finite start fails the solve, a non-finite measurement every evaluation.
  if (!std::isfinite(intrinsics.fx) || !std::isfinite(intrinsics.fy) || !std::isfinite(intrinsics.cx) ||
      !std::isfinite(intrinsics.cy) || !std::isfinite(intrinsics.bf))
    return failure("the camera's intrinsics or bf are not finite");
  if (!isFinite(input.initial_T_world_camera)) return failure("the initial pose is not finite");
  auto& ws = *workspace_;
  ws.measurements.resize(matches.size());
  std::size_t mono_count = 0, stereo_count = 0, unusable = 0;
  for (std::size_t i = 0; i < matches.size(); ++i) {
    const FeatureIndex f = matches[i].feature;
    if (f >= features.size())
      return failure("match " + std::to_string(i) + " names feature " + std::to_string(f) + " of " +
                     std::to_string(features.size()));
    const Keypoint& kp = features.keypoints[f];
    // A FeatureSet without a pyramid was detected at one scale: unit variance.
    double sigma2 = 1.0;
    if (!features.pyramid.sigma2.empty()) {
      if (kp.octave < 0 || static_cast<std::size_t>(kp.octave) >= features.pyramid.sigma2.size())
        return failure("feature " + std::to_string(f) + " has octave " + std::to_string(kp.octave) +
                       " outside the pyramid");
      sigma2 = features.pyramid.sigma2[static_cast<std::size_t>(kp.octave)];
    }
    Measurement& m = ws.measurements[i];
    m.point_world = input.landmark_positions[i];
    const float right_u = f < features.right_u.size() ? features.right_u[f] : -1.0f;
    // u_r is only predictable with a baseline; without one the match still constrains (u, v).
    // Far stereo points are monocular here: see PoseOptimizationInput::max_stereo_depth.
    m.stereo = input.bf > 0 && right_u >= 0 &&
               !(f < features.depth.size() && features.depth[f] > input.max_stereo_depth);
    m.observed = Eigen::Vector3d(kp.undistorted.x(), kp.undistorted.y(), m.stereo ? right_u : 0.0);
    m.sqrt_information = 1.0 / std::sqrt(sigma2);
    if (m.stereo) m.disparity_sqrt_information = std::sqrt(features.disparityInformation(f));
    // A match with a non-finite landmark, keypoint or information is an outlier that never takes part.
    m.usable =
        m.point_world.allFinite() && m.observed.allFinite() && std::isfinite(m.sqrt_information) &&
        m.sqrt_information > 0 &&
        (!m.stereo || (std::isfinite(m.disparity_sqrt_information) && m.disparity_sqrt_information > 0));
    m.active = m.usable;
    if (!m.usable) {
      ++unusable;
      continue;
    }
    ++(m.stereo ? stereo_count : mono_count);
  }
  if (mono_count + stereo_count < static_cast<std::size_t>(options_.min_inliers))
    return failure("too few usable matches (" + std::to_string(mono_count + stereo_count) + " < " +
                   std::to_string(options_.min_inliers) + "; " + std::to_string(unusable) +
                   " with non-finite values)");
  while (ws.mono_costs.size() < mono_count)
    ws.mono_costs.push_back(std::make_unique<ReprojectionCost<2>>());
  while (ws.stereo_costs.size() < stereo_count)
    ws.stereo_costs.push_back(std::make_unique<ReprojectionCost<3>>());

  double pose[kPoseAmbientSize];
  LeftSe3Manifold::toArray(input.initial_T_world_camera.inverse(), pose);

  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.context = ws.context.get();
  ceres::Problem problem(problem_options);
  // The thresholds double as Huber deltas: a residual becomes "robust" exactly where it would be an outlier.
  ceres::LossFunctionWrapper mono_loss(new ceres::HuberLoss(std::sqrt(options_.chi2_mono)),
                                       ceres::TAKE_OWNERSHIP);
  ceres::LossFunctionWrapper stereo_loss(new ceres::HuberLoss(std::sqrt(options_.chi2_stereo)),
                                         ceres::TAKE_OWNERSHIP);
  problem.AddParameterBlock(pose, kPoseAmbientSize, &ws.manifold);
  std::size_t next_mono = 0, next_stereo = 0;
  for (const Measurement& m : ws.measurements) {
    if (!m.usable) continue;
    if (m.stereo) {
      auto* cost = ws.stereo_costs[next_stereo++].get();
      cost->reset(&m, &intrinsics);
      problem.AddResidualBlock(cost, &stereo_loss, pose);
    } else {
      auto* cost = ws.mono_costs[next_mono++].get();
      cost->reset(&m, &intrinsics);
      problem.AddResidualBlock(cost, &mono_loss, pose);
    }
  }

  ceres::Solver::Options solver_options;
  // Six unknowns: dense normal equations (a 6x6 Cholesky) beat QR of the tall Jacobian by ~10% here and any
  // sparse machinery by far; threads would cost more than they save.
  solver_options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  solver_options.max_num_iterations = options_.iterations_per_round;
  solver_options.num_threads = 1;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;

  SamplePoseEstimate result;
  result.inlier_mask.assign(matches.size(), false);
  for (int round = 0; round < options_.rounds; ++round) {
    if (round == options_.rounds - 1 && options_.rounds > 1) {
      mono_loss.Reset(nullptr, ceres::TAKE_OWNERSHIP);
      stereo_loss.Reset(nullptr, ceres::TAKE_OWNERSHIP);
    }
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options, &problem, &summary);
    if (!summary.IsSolutionUsable()) return failure("optimisation failed: " + summary.message);

    const Eigen::Quaterniond q(pose[3], pose[0], pose[1], pose[2]);
    const Eigen::Vector3d t(pose[4], pose[5], pose[6]);
    result.inliers = 0;
    for (std::size_t i = 0; i < ws.measurements.size(); ++i) {
      Measurement& m = ws.measurements[i];
      if (!m.usable) continue;
      bool in_front = false;
      const double chi2 = chiSquare(m, intrinsics, q, t, &in_front);
      m.active = in_front && chi2 <= (m.stereo ? options_.chi2_stereo : options_.chi2_mono);
      result.inlier_mask[i] = m.active;
      result.inliers += m.active;
    }
    // Fewer inliers than required cannot become a valid pose, and too few would leave the next round
    // under-determined. The count and mask stay in the result for the caller's diagnostics.
    if (result.inliers < static_cast<std::size_t>(options_.min_inliers)) {
      result.failure_reason = "too few inliers after optimisation (" + std::to_string(result.inliers) + ")";
      return result;
    }
  }

  const SE3 T_camera_world = LeftSe3Manifold::fromArray(pose);
  // Information of the inliers at the final pose. A left perturbation xi of T_camera_world is the right
  // perturbation -xi of T_world_camera, so its inverse is the covariance in the output's convention.
  Matrix6d information = Matrix6d::Zero();
  for (const Measurement& m : ws.measurements) {
    if (!m.active) continue;
    double r[3];
    PoseJacobian j;
    reprojectionResidual(m, intrinsics, T_camera_world.rotation(), T_camera_world.translation(), r, &j);
    const int rows = m.stereo ? 3 : 2;
    information.noalias() += j.topRows(rows).transpose() * j.topRows(rows);
  }
  result.valid = true;
  result.T_world_camera.pose = T_camera_world.inverse();
  const Eigen::LDLT<Matrix6d> ldlt(information);
  if (ldlt.info() == Eigen::Success && ldlt.isPositive() && ldlt.vectorD().minCoeff() > 0) {
    result.T_world_camera.covariance = ldlt.solve(Matrix6d::Identity());
    result.T_world_camera.covariance_known = true;
  }
  return result;
}

}  // namespace modslam
