#include "components/mapping/local_bundle_adjuster.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include <ceres/ceres.h>

#include "components/optimisation/input_checks.hpp"
#include "components/optimisation/left_se3_manifold.hpp"
#include "components/optimisation/stereo_reprojection.hpp"
#include "core/composition/component_registry.hpp"

namespace modslam {

namespace {

constexpr int kPoseAmbientSize = LeftSe3Manifold::kAmbientSize;
constexpr int kPoseTangentSize = LeftSe3Manifold::kTangentSize;
constexpr int kPointSize = 3;

using Intrinsics = ReprojectionIntrinsics;

struct Measurement : ReprojectionObservation {
  std::size_t keyframe = 0;  // indices into the input's keyframes and landmarks
  std::size_t landmark = 0;
  bool used = false;                       // valid, with a usable keyframe and landmark: in the problem
  ceres::ResidualBlockId block = nullptr;  // null once dropped from the problem
};

Eigen::Vector3d toCamera(const double* pose, const double* point) {
  const Eigen::Quaterniond q(pose[3], pose[0], pose[1], pose[2]);
  return q * Eigen::Map<const Eigen::Vector3d>(point) + Eigen::Vector3d(pose[4], pose[5], pose[6]);
}

// Analytic Jacobians: with G = d(residual)/dp at the camera-frame point p = R X + t, a left perturbation
// moves p by rho + phi x p, so d/d(xi) = [G, -G [p]x] and d/dX = G R.
template <int kResiduals>
class ReprojectionCost final : public ceres::SizedCostFunction<kResiduals, kPoseAmbientSize, kPointSize> {
 public:
  void reset(const Measurement* measurement, const Intrinsics* intrinsics) {
    measurement_ = measurement;
    intrinsics_ = intrinsics;
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const double* pose = parameters[0];
    const double* point = parameters[1];
    const Eigen::Vector3d p = toCamera(pose, point);
    const bool pose_jacobian = jacobians && jacobians[0];
    const bool point_jacobian = jacobians && jacobians[1];
    if (!pose_jacobian && !point_jacobian) {
      reprojectionResidual(*measurement_, *intrinsics_, p, residuals, nullptr);
      return true;
    }
    Eigen::Matrix3d g;
    reprojectionResidual(*measurement_, *intrinsics_, p, residuals, &g);
    const auto rows = g.topRows<kResiduals>();
    if (pose_jacobian) {
      Eigen::Map<Eigen::Matrix<double, kResiduals, kPoseAmbientSize, Eigen::RowMajor>> out(jacobians[0]);
      out.template leftCols<3>() = rows;
      for (int r = 0; r < kResiduals; ++r)
        out.template block<1, 3>(r, 3) = p.cross(rows.row(r).transpose()).transpose();
      out.template rightCols<1>().setZero();
    }
    if (point_jacobian) {
      const Eigen::Quaterniond q(pose[3], pose[0], pose[1], pose[2]);
      Eigen::Map<Eigen::Matrix<double, kResiduals, kPointSize, Eigen::RowMajor>> out(jacobians[1]);
      out = rows * q.toRotationMatrix();
    }
    return true;
  }

 private:
  const Measurement* measurement_ = nullptr;
  const Intrinsics* intrinsics_ = nullptr;
};

// Ceres calls this after every iteration (and once before the first). Terminating "successfully" keeps the
// last accepted iterate, which is never worse than the start.
class AbortCallback final : public ceres::IterationCallback {
 public:
  explicit AbortCallback(const std::atomic<bool>* abort) : abort_(abort) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override {
    // Relaxed: the flag guards no other data, it only has to be seen eventually.
    if (abort_ && abort_->load(std::memory_order_relaxed)) {
      fired_ = true;
      return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
    }
    return ceres::SOLVER_CONTINUE;
  }
  bool fired() const { return fired_; }

 private:
  const std::atomic<bool>* abort_;
  bool fired_ = false;
};

using ConfigKeyPath = std::function<std::string(const std::string&)>;

void validate(const LocalBundleAdjuster::Options& o, const ConfigKeyPath& key_path) {
  const auto fail = [&](const std::string& key, const std::string& expectation) {
    throw ConfigError(key_path(key) + ": must be " + expectation);
  };
  if (o.first_iterations < 1) fail("first_iterations", "an integer >= 1");
  // Zero skips the second pass: the robust result of the first pass is kept.
  if (o.second_iterations < 0) fail("second_iterations", "an integer >= 0");
  if (!(o.chi2_mono > 0)) fail("chi2_mono", "a positive number");
  if (!(o.chi2_stereo > 0)) fail("chi2_stereo", "a positive number");
  if (!(o.function_tolerance > 0) || !(o.function_tolerance < 1)) fail("function_tolerance", "in (0, 1)");
  if (o.max_threads < 1) fail("max_threads", "an integer >= 1");
  if (o.linear_solver != "sparse_schur" && o.linear_solver != "dense_schur")
    fail("linear_solver", "sparse_schur or dense_schur");
}

LocalBundleAdjuster::Options readOptions(Parameters& p) {
  LocalBundleAdjuster::Options o;
  o.first_iterations = p.get<int>("first_iterations", o.first_iterations);
  o.second_iterations = p.get<int>("second_iterations", o.second_iterations);
  o.chi2_mono = p.get<double>("chi2_mono", o.chi2_mono);
  o.chi2_stereo = p.get<double>("chi2_stereo", o.chi2_stereo);
  o.max_threads = p.get<int>("max_threads", o.max_threads);
  o.function_tolerance = p.get<double>("function_tolerance", o.function_tolerance);
  o.linear_solver = p.get<std::string>("linear_solver", o.linear_solver);
  validate(o, [&](const std::string& key) { return p.keyPath(key); });
  return o;
}

// The window's values as Ceres parameter blocks: T_camera_world per keyframe, position per landmark.
struct State {
  std::vector<double> poses;
  std::vector<double> points;
  double* pose(std::size_t i) { return poses.data() + i * kPoseAmbientSize; }
  double* point(std::size_t i) { return points.data() + i * kPointSize; }
};

}  // namespace

struct LocalBundleAdjuster::Workspace {
  std::vector<Measurement> measurements;
  std::vector<std::unique_ptr<ReprojectionCost<2>>> mono_costs;
  std::vector<std::unique_ptr<ReprojectionCost<3>>> stereo_costs;
  std::unique_ptr<ceres::Context> context{ceres::Context::Create()};
  LeftSe3Manifold manifold;
};

LocalBundleAdjuster::LocalBundleAdjuster(Parameters& parameters)
    : LocalBundleAdjuster(readOptions(parameters)) {}

LocalBundleAdjuster::LocalBundleAdjuster(const Options& options)
    : options_(options), workspace_(std::make_unique<Workspace>()) {
  validate(options_, [](const std::string& key) { return "ceres_local_bundle_adjuster." + key; });
}

LocalBundleAdjuster::~LocalBundleAdjuster() = default;

void LocalBundleAdjuster::registerWith(ComponentRegistry& registry) {
  registry.add<OEComponent<LocalBundleAdjustmentInput>, LocalBundleAdjuster>(
      "ceres_local_bundle_adjuster",
      "local bundle adjustment: fixed outer keyframes, Huber pass, outlier removal, plain pass, sparse "
      "Schur");
}

MapEstimate LocalBundleAdjuster::optimise(const LocalBundleAdjustmentInput& input) {
  std::unordered_map<SampleId, std::size_t> keyframe_index;
  std::unordered_map<LandmarkId, std::size_t> landmark_index;
  for (std::size_t i = 0; i < input.keyframes.size(); ++i)
    if (!keyframe_index.emplace(input.keyframes[i].id, i).second)
      throw std::invalid_argument("keyframe " + std::to_string(input.keyframes[i].id.value) + " given twice");
  for (std::size_t i = 0; i < input.landmarks.size(); ++i)
    if (!landmark_index.emplace(input.landmarks[i].id, i).second)
      throw std::invalid_argument("landmark " + std::to_string(input.landmarks[i].id.value) + " given twice");

  const Intrinsics intrinsics{input.camera.fx(), input.camera.fy(), input.camera.cx(), input.camera.cy(),
                              input.bf};
  if (!std::isfinite(intrinsics.fx) || !std::isfinite(intrinsics.fy) || !std::isfinite(intrinsics.cx) ||
      !std::isfinite(intrinsics.cy) || !std::isfinite(intrinsics.bf))
    throw std::invalid_argument("the camera's intrinsics or bf are not finite");

  // A keyframe or landmark with a non-finite value is left out with its observations (Ceres fails the whole
  // solve on one non-finite block), and so is an observation with a non-finite measurement or a
  // non-positive information (it fails every evaluation of its residual).
  SkippedInputs skipped;
  std::vector<bool> usable_keyframe(input.keyframes.size()), usable_landmark(input.landmarks.size());
  for (std::size_t i = 0; i < input.keyframes.size(); ++i) {
    usable_keyframe[i] = isFinite(input.keyframes[i].T_world_camera);
    if (!usable_keyframe[i])
      skipped.add(
          [&] { return "keyframe " + std::to_string(input.keyframes[i].id.value) + ": pose not finite"; });
  }
  for (std::size_t i = 0; i < input.landmarks.size(); ++i) {
    usable_landmark[i] = input.landmarks[i].position_world.allFinite();
    if (!usable_landmark[i])
      skipped.add([&] {
        return "landmark " + std::to_string(input.landmarks[i].id.value) + ": position not finite";
      });
  }

  auto& ws = *workspace_;
  ws.measurements.resize(input.observations.size());
  std::size_t mono_count = 0, stereo_count = 0;
  for (std::size_t i = 0; i < input.observations.size(); ++i) {
    const auto& o = input.observations[i];
    const auto keyframe = keyframe_index.find(o.keyframe);
    const auto landmark = landmark_index.find(o.landmark);
    if (keyframe == keyframe_index.end() || landmark == landmark_index.end())
      throw std::invalid_argument(
          "observation " + std::to_string(i) + " names " +
          (keyframe == keyframe_index.end() ? "keyframe " : "landmark ") +
          std::to_string((keyframe == keyframe_index.end() ? o.keyframe.value : o.landmark.value)) +
          ", which is not in the window");
    Measurement& m = ws.measurements[i];
    m.block = nullptr;
    m.keyframe = keyframe->second;
    m.landmark = landmark->second;
    // u_r is only predictable with a baseline; without one the observation still constrains (u, v).
    m.stereo = input.bf > 0 && o.right_u >= 0;
    const bool measurement_valid =
        o.pixel.allFinite() && (!m.stereo || std::isfinite(o.right_u)) && std::isfinite(o.inv_sigma2) &&
        o.inv_sigma2 > 0 &&
        (!m.stereo || (std::isfinite(o.disparity_inv_sigma2) && o.disparity_inv_sigma2 > 0));
    if (!measurement_valid)
      skipped.add([&] {
        return "observation of landmark " + std::to_string(o.landmark.value) + " by keyframe " +
               std::to_string(o.keyframe.value) + ": measurement not finite or information not positive";
      });
    m.used = measurement_valid && usable_keyframe[m.keyframe] && usable_landmark[m.landmark];
    if (!m.used) continue;
    m.observed = Eigen::Vector3d(o.pixel.x(), o.pixel.y(), m.stereo ? o.right_u : 0.0);
    m.sqrt_information = std::sqrt(o.inv_sigma2);
    m.disparity_sqrt_information = std::sqrt(o.disparity_inv_sigma2);
    ++(m.stereo ? stereo_count : mono_count);
  }

  // The input's values of what the problem may move, as left when nothing runs.
  const auto unchanged = [&] {
    MapEstimate result;
    skipped.writeTo(result);
    for (std::size_t i = 0; i < input.keyframes.size(); ++i)
      if (!input.keyframes[i].fixed && usable_keyframe[i])
        result.sample_poses[input.keyframes[i].id] = input.keyframes[i].T_world_camera;
    for (std::size_t i = 0; i < input.landmarks.size(); ++i)
      if (usable_landmark[i])
        result.landmark_positions[input.landmarks[i].id] = input.landmarks[i].position_world;
    return result;
  };
  const bool abort_requested = input.abort && input.abort->load(std::memory_order_relaxed);
  if (abort_requested || mono_count + stereo_count == 0) {
    MapEstimate result = unchanged();
    result.interrupted = abort_requested;
    // Nothing to fit is a fixed point; an abort before the start judged nothing.
    result.converged = !abort_requested;
    return result;
  }

  while (ws.mono_costs.size() < mono_count)
    ws.mono_costs.push_back(std::make_unique<ReprojectionCost<2>>());
  while (ws.stereo_costs.size() < stereo_count)
    ws.stereo_costs.push_back(std::make_unique<ReprojectionCost<3>>());

  State state;
  state.poses.resize(input.keyframes.size() * kPoseAmbientSize);
  state.points.resize(input.landmarks.size() * kPointSize);
  for (std::size_t i = 0; i < input.keyframes.size(); ++i)
    LeftSe3Manifold::toArray(input.keyframes[i].T_world_camera.inverse(), state.pose(i));
  for (std::size_t i = 0; i < input.landmarks.size(); ++i)
    Eigen::Map<Eigen::Vector3d>(state.point(i)) = input.landmarks[i].position_world;

  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  // Dropping the first pass's outliers removes many residual blocks; without this each removal is linear.
  problem_options.enable_fast_removal = true;
  // Ceres's own checks cost 7% of a 7-Scenes BA. What they would catch cannot happen here: every residual
  // joins one pose and one point, each block its own slice of `state` (never twice in a residual, never
  // aliasing another, always one size), and only blocks added above are made constant, ordered or removed.
  // The data they never look at (ids, non-finite values) were checked above.
  problem_options.disable_all_safety_checks = true;
  problem_options.context = ws.context.get();
  ceres::Problem problem(problem_options);
  // The thresholds double as Huber deltas: a residual becomes "robust" exactly where it would be an outlier.
  ceres::LossFunctionWrapper mono_loss(new ceres::HuberLoss(std::sqrt(options_.chi2_mono)),
                                       ceres::TAKE_OWNERSHIP);
  ceres::LossFunctionWrapper stereo_loss(new ceres::HuberLoss(std::sqrt(options_.chi2_stereo)),
                                         ceres::TAKE_OWNERSHIP);
  for (std::size_t i = 0; i < input.landmarks.size(); ++i)
    if (usable_landmark[i]) problem.AddParameterBlock(state.point(i), kPointSize);
  for (std::size_t i = 0; i < input.keyframes.size(); ++i) {
    if (!usable_keyframe[i]) continue;
    problem.AddParameterBlock(state.pose(i), kPoseAmbientSize, &ws.manifold);
    if (input.keyframes[i].fixed) problem.SetParameterBlockConstant(state.pose(i));
  }
  std::size_t next_mono = 0, next_stereo = 0;
  for (Measurement& m : ws.measurements) {
    if (!m.used) continue;
    double* pose = state.pose(m.keyframe);
    double* point = state.point(m.landmark);
    if (m.stereo) {
      auto* cost = ws.stereo_costs[next_stereo++].get();
      cost->reset(&m, &intrinsics);
      m.block = problem.AddResidualBlock(cost, &stereo_loss, pose, point);
    } else {
      auto* cost = ws.mono_costs[next_mono++].get();
      cost->reset(&m, &intrinsics);
      m.block = problem.AddResidualBlock(cost, &mono_loss, pose, point);
    }
  }

  // Chi-square of an observation at the current state and whether its point is in front of the camera.
  const auto judge = [&](const Measurement& m, bool* in_front) {
    double r[3] = {0, 0, 0};
    *in_front = reprojectionResidual(m, intrinsics, toCamera(state.pose(m.keyframe), state.point(m.landmark)),
                                     r, nullptr);
    return r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
  };
  const auto outlier = [&](const Measurement& m) {
    bool in_front = false;
    const double chi2 = judge(m, &in_front);
    return !in_front || chi2 > (m.stereo ? options_.chi2_stereo : options_.chi2_mono);
  };

  AbortCallback abort_callback(input.abort);
  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type =
      options_.linear_solver == "dense_schur" ? ceres::DENSE_SCHUR : ceres::SPARSE_SCHUR;
  solver_options.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  solver_options.num_threads = options_.max_threads;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  solver_options.callbacks.push_back(&abort_callback);
  solver_options.function_tolerance = options_.function_tolerance;
  const auto solve = [&](int iterations, ceres::Solver::Summary* summary) {
    // Landmarks are eliminated first: their blocks are 3x3 and independent given the poses, so the reduced
    // camera system is only 6 x (non-fixed keyframes) wide. Ceres trims the ordering of blocks it removes
    // (fixed poses, landmarks left without residuals), so a fresh one is built for each solve; a block left
    // out of the problem must not be in it (Ceres refuses the solve then).
    auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
    for (std::size_t i = 0; i < input.landmarks.size(); ++i)
      if (usable_landmark[i]) ordering->AddElementToGroup(state.point(i), 0);
    for (std::size_t i = 0; i < input.keyframes.size(); ++i)
      if (usable_keyframe[i]) ordering->AddElementToGroup(state.pose(i), 1);
    solver_options.linear_solver_ordering = ordering;
    solver_options.max_num_iterations = iterations;
    ceres::Solve(solver_options, &problem, summary);
    // The input was checked, so this is Ceres failing (e.g. a linear solver it was built without): the
    // caller's thread group counts it instead of the window silently staying as it was.
    if (!summary->IsSolutionUsable())
      throw std::runtime_error("ceres_local_bundle_adjuster: " + summary->message);
  };

  ceres::Solver::Summary summary;
  solve(options_.first_iterations, &summary);
  if (!abort_callback.fired() && options_.second_iterations > 0) {
    std::size_t kept = 0;
    for (Measurement& m : ws.measurements) {
      if (!m.used) continue;
      if (outlier(m)) {
        problem.RemoveResidualBlock(m.block);
        m.block = nullptr;
      } else {
        ++kept;
      }
    }
    mono_loss.Reset(nullptr, ceres::TAKE_OWNERSHIP);
    stereo_loss.Reset(nullptr, ceres::TAKE_OWNERSHIP);
    // With every observation dropped there is nothing left to fit; the first pass's result stands.
    if (kept > 0) solve(options_.second_iterations, &summary);
  }

  MapEstimate result;
  skipped.writeTo(result);
  result.interrupted = abort_callback.fired();
  result.converged = !result.interrupted && summary.termination_type == ceres::CONVERGENCE;
  result.final_cost = summary.final_cost;
  for (std::size_t i = 0; i < input.keyframes.size(); ++i)
    if (!input.keyframes[i].fixed && usable_keyframe[i])
      result.sample_poses[input.keyframes[i].id] = LeftSe3Manifold::fromArray(state.pose(i)).inverse();
  for (std::size_t i = 0; i < input.landmarks.size(); ++i)
    if (usable_landmark[i])
      result.landmark_positions[input.landmarks[i].id] = Eigen::Map<const Eigen::Vector3d>(state.point(i));
  // Observations dropped by the first pass are judged again: the second pass may have moved a landmark to
  // where one of them fits. Those left out were never judged.
  for (std::size_t i = 0; i < ws.measurements.size(); ++i)
    if (ws.measurements[i].used && outlier(ws.measurements[i])) {
      const auto& o = input.observations[i];
      result.rejected_observations.push_back({o.landmark, o.keyframe, o.feature});
    }
  return result;
}

}  // namespace modslam
