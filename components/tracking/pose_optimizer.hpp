// PoseOptimizer — role X: pose-only optimisation of the current frame. Registered as "ceres_pose_optimizer".
//
//   inputs:     PoseOptimizationInput: the frame's features (undistorted keypoints, octaves, right_u),
//               its C2 matches with their landmarks' world positions, the ideal camera, bf, an initial pose.
//   output:     SamplePoseEstimate: T_world_camera with covariance, inlier count, per-match inlier mask.
//               When too few inliers remain it is invalid but still carries their count and mask.
//               Never throws: bad input is an invalid estimate with a failure_reason (a non-finite initial
//               pose or camera), and a match whose landmark, keypoint or information is not finite is an
//               outlier that takes no part (its residual would fail every Ceres evaluation).
//   parameters: rounds (4), iterations_per_round (10), min_inliers (10), chi2_mono (5.991),
//               chi2_stereo (7.815).
//
// Each match contributes a reprojection residual (u, v), or (u, v, u_r) when the feature has a right-image
// coordinate and is no farther than the input's max_stereo_depth, whitened by its octave's variance and
// wrapped in a Huber kernel. Several rounds of Ceres Levenberg-Marquardt alternate with a chi-square
// classification of every match; outliers sit out the next round but return when the pose explains them
// again. The last round runs without the kernel, so the final pose is the plain least-squares fit to the
// inliers and its covariance is the inverse of their information.
//
// Not thread-safe: an instance keeps its cost-function pool between calls (the tracker calls it twice per
// frame), so each thread owns its own instance.
#pragma once

#include <memory>

#include "components/tracking/tracking_inputs.hpp"
#include "core/composition/parameters.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

class ComponentRegistry;

class PoseOptimizer : public XComponent<PoseOptimizationInput> {
 public:
  struct Options {
    int rounds = 4;
    int iterations_per_round = 10;
    int min_inliers = 10;
    // 95% quantiles of the chi-square distribution with 2 (u, v) and 3 (u, v, u_r) degrees of freedom.
    double chi2_mono = 5.991;
    double chi2_stereo = 7.815;
  };

  // Both throw ConfigError naming the offending key.
  explicit PoseOptimizer(Parameters& parameters);
  explicit PoseOptimizer(const Options& options);
  ~PoseOptimizer() override;

  SamplePoseEstimate estimate(const PoseOptimizationInput& input) override;

  const Options& options() const { return options_; }

  static void registerWith(ComponentRegistry& registry);

 private:
  // Measurements, cost functions and the Ceres context, reused between calls: Ceres borrows the cost
  // functions (DO_NOT_TAKE_OWNERSHIP), so once the pools have grown to the usual match count a call allocates
  // little beyond the problem itself.
  struct Workspace;

  Options options_;
  std::unique_ptr<Workspace> workspace_;
};

}  // namespace modslam
