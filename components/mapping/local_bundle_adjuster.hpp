// LocalBundleAdjuster — role OE: local bundle adjustment of the covisible window around a new keyframe.
// Registered as "ceres_local_bundle_adjuster".
//
//   inputs:     LocalBundleAdjustmentInput: keyframe poses (the outer ones fixed), landmark positions, their
//               observations (undistorted pixel, right_u, octave information), the ideal camera, bf, and an
//               abort flag.
//   output:     MapEstimate: T_world_camera of every keyframe that is not fixed, the position of every
//               landmark, the observations that are still outliers at the end (rejected_observations),
//               whether the last pass converged, whether it was interrupted, and the final Ceres cost of
//               the last pass run (0.5 * sum of squared whitened residuals, Huber-robustified in the first
//               pass; 0 when nothing ran), and the inputs left out as invalid (skipped_inputs, see below).
//   parameters: first_iterations (5), second_iterations (10), chi2_mono (5.991), chi2_stereo (7.815),
//               max_threads (1), linear_solver (sparse_schur | dense_schur), function_tolerance (1e-4).
//
// The scheme is ORB-SLAM2's: each observation contributes a reprojection residual (u, v), or (u, v, u_r)
// when it has a right-image coordinate, whitened by its octave's variance. A first Levenberg-Marquardt pass
// runs with a Huber kernel whose delta is the square root of the chi-square threshold; observations then over
// the threshold or behind the camera are dropped, and a second pass without the kernel fits the rest. Every
// observation, dropped or not, is finally judged at the result: those still over the threshold are rejected.
// The normal equations are solved with the sparse Schur complement (SuiteSparse), landmarks eliminated first.
//
// Invalid data never reaches Ceres: a keyframe whose pose or a landmark whose position is not finite is left
// out with its observations (and is not in the result), as is an observation whose pixel, right_u (when
// used) or information is not finite or whose information is not positive; each counts in skipped_inputs
// and is never rejected, as it was never judged.
//
// Setting the abort flag ends the current pass at the last accepted iterate (never worse than the start) and
// skips the second pass; `interrupted` says so. A flag already set at the start returns the input unchanged
// with no rejections, since nothing was judged.
//
// Not thread-safe: an instance keeps its cost-function pools between calls; each thread owns its own
// instance.
#pragma once

#include <memory>
#include <string>

#include "components/mapping/mapping_inputs.hpp"
#include "core/composition/parameters.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

class ComponentRegistry;

class LocalBundleAdjuster : public OEComponent<LocalBundleAdjustmentInput> {
 public:
  struct Options {
    int first_iterations = 5;
    int second_iterations = 10;
    // 95% quantiles of the chi-square distribution with 2 (u, v) and 3 (u, v, u_r) degrees of freedom.
    double chi2_mono = 5.991;
    double chi2_stereo = 7.815;
    int max_threads = 1;
    // Relative cost decrease below which a pass ends early. Ceres's 1e-6 polishes digits the map does not
    // use: 1e-4 ends a pass sooner while the ATE it leaves moves by less than the spread between runs
    // (bench/local_bundle_adjustment_bench times a pass, bench/accuracy_suite.sh the ATE).
    double function_tolerance = 1e-4;
    // Both eliminate the landmarks first. The reduced camera system is 6 x (free keyframes) wide: with a
    // window of a few dozen keyframes a dense Cholesky of it is cheaper than SuiteSparse's analysis; a
    // larger window is where the sparse one wins.
    std::string linear_solver = "sparse_schur";
  };

  // Both throw ConfigError naming the offending key.
  explicit LocalBundleAdjuster(Parameters& parameters);
  explicit LocalBundleAdjuster(const Options& options);
  ~LocalBundleAdjuster() override;

  // Throws std::invalid_argument for an observation of a keyframe or landmark that is not in the input, for
  // a duplicated keyframe or landmark id or non-finite intrinsics, and std::runtime_error when Ceres fails
  // on the checked problem.
  MapEstimate optimise(const LocalBundleAdjustmentInput& input) override;

  const Options& options() const { return options_; }

  static void registerWith(ComponentRegistry& registry);

 private:
  // Cost functions and the Ceres context, reused between calls: Ceres borrows the cost functions
  // (DO_NOT_TAKE_OWNERSHIP), so a window of the usual size allocates little beyond the problem itself.
  struct Workspace;

  Options options_;
  std::unique_ptr<Workspace> workspace_;
};

}  // namespace modslam
