// EssentialGraphOptimizer — role OE: SE3 pose-graph optimisation of the essential graph after a loop closure,
// then every landmark moved rigidly with its reference keyframe. Registered as
// "ceres_essential_graph_optimizer".
//
//   inputs:     EssentialGraphInput: one map version, the loop constraints (this one and every earlier one),
//               feed-forward corrected poses of the current keyframe's neighbourhood, the keyframe held
//               fixed.
//   output:     MapEstimate: the optimised T_world_camera of every keyframe of the map; the position of every
//               map point, moved with its reference keyframe (Landmark::reference_sample, or its first
//               observer when that keyframe is gone): p' = T'_ref * T_ref^-1 * p with T_ref the map's pose
//               (unchanged when it has neither); converged (Ceres reported convergence within the iteration
//               budget); final_cost (0.5 * sum of squared residuals); skipped_inputs (see below).
//   parameters: iterations (20), min_covisibility_weight (100).
//
// Vertices are all keyframes (but those left out below), starting from the corrected pose where one is given
// and the map's pose elsewhere; `fixed` is held constant (when invalid or not in the map: the root, the
// oldest keyframe without a parent). Edges, each keyframe pair at most once:
//  - the spanning tree (keyframe -> parent) and covisibility edges of weight >= min_covisibility_weight, both
//    measured by the relative pose of the map's (uncorrected) poses, T_from^-1 * T_to: the drift-free local
//    structure the correction must keep;
//  - every loop constraint (kLoopConstraint with T_from_to); a constraint naming a keyframe that has left the
//    map is skipped, and a covisibility edge between two keyframes a constraint links is left out, as its
//    map-pose measurement would contradict the constraint.
//
// Invalid input is left out and counted in skipped_inputs, never handed to Ceres (which aborts the process on
// an edge from a block to itself): a keyframe whose map or corrected pose is not finite (no vertex, no
// edges, no entry in sample_poses), a spanning-tree parent or covisible entry naming the keyframe itself, a
// loop constraint from a keyframe to itself or with a non-finite T_from_to.
//
// The residual of an edge is log(T_measured^-1 * T_from^-1 * T_to) in se3 ([rho, phi]) with identity
// information and no robust kernel (ORB-SLAM2's essential graph, rigid because depth fixes the scale). Its
// Jacobians are analytic with the second-order series of the inverse right Jacobian of SE3, so Ceres's
// Levenberg-Marquardt converges as fast as with exact ones even from a loop residual of several degrees; the
// normal equations are solved by sparse Cholesky (SuiteSparse; Eigen's sparse or a dense Cholesky when Ceres
// was built without it).
//
// Defaults are ORB-SLAM2's: 20 iterations and covisibility weight 100. bench/loop_closing_bench.cpp times a
// 200-keyframe map, building the problem and moving its landmarks included.
//
// Identity information means a loop edge weighs as much as one odometry edge: on a 60-keyframe ring with
// heading drift it absorbs about 8% of the correction, which stays in the ring as a residual heading error
// (ORB-SLAM2 behaves the same).
#pragma once

#include "components/loop_closing/loop_closing_inputs.hpp"
#include "core/composition/parameters.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

class ComponentRegistry;

class EssentialGraphOptimizer : public OEComponent<EssentialGraphInput> {
 public:
  struct Options {
    int iterations = 20;
    int min_covisibility_weight = 100;
  };

  // Both throw ConfigError naming the offending key.
  explicit EssentialGraphOptimizer(Parameters& parameters);
  explicit EssentialGraphOptimizer(const Options& options);

  // Throws std::invalid_argument without a map or for a loop constraint without T_from_to, and
  // std::runtime_error when Ceres fails.
  MapEstimate optimise(const EssentialGraphInput& input) override;

  const Options& options() const { return options_; }

  static void registerWith(ComponentRegistry& registry);

 private:
  Options options_;
};

}  // namespace modslam
