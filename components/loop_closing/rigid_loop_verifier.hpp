// RigidLoopVerifier — role C (C6 sample-sample): geometric verification of loop hypotheses between the
// current keyframe and earlier ones, for maps with metric depth (RGB-D, stereo), where the loop transform is
// rigid. Registered as "rigid_loop_verifier".
//
//   inputs:     LoopVerificationInput: one map version, the current keyframe, candidate keyframes (most
//               promising first), the ideal camera and bf.
//   output:     CorrespondenceSet<C6SampleSample>: empty when no candidate is accepted, else one constraint
//               {from = current, to = candidate, kind = kLoopConstraint, weight = inliers of the final fit,
//               T_from_to = T_current_candidate (the candidate camera's pose in the current camera frame, as
//               measured: what T_world_current^-1 * T_world_candidate should be), covariance = from the final
//               fit's information}. The covariance is that of a right perturbation T_from_to * exp(delta),
//               delta = [rho, phi] (PoseWithCovariance's convention, and the essential graph's residual), for
//               keypoints with 1 px noise at octave 0.
//               lastRejection() says why each candidate tried was refused; lastMatches() gives the
//               accepted candidate's landmark pairs.
//   parameters: ratio (0.75), max_descriptor_distance (0.195 of the descriptor's bits: 50 of ORB's 256),
//               min_matches (20), ransac_iterations (300),
//               chi2 (9.210), min_inliers (20), covisible_neighbours (10), min_projected_matches (40).
//
// Per candidate, in order, until one is accepted (as ORB-SLAM2's loop closer does):
//  1. C1: every current feature that observes a landmark is matched by brute-force Hamming distance (binary
//     descriptors of any length; both keyframes' of one kind) against
//     the candidate's features that observe one (ratio test against the second best, absolute bound, one
//     current feature per candidate feature). Keyframes in the map carry no visual words, so none are used.
//  2. RANSAC over the matched landmark pairs, each side in its own keyframe's camera frame: a minimal set of
//     three gives the closed-form rigid alignment (Umeyama without scale), and a pair is an inlier when its
//     reprojection error in both images is below chi2 * sigma^2 of the feature's octave; a fixed seed makes
//     the result deterministic; the iteration count adapts to the inlier ratio (99% confidence).
//  3. Refinement of the transform by Ceres over the two-way reprojection errors of all matches (Huber kernel,
//     then outliers dropped and a plain pass over the rest); at least min_inliers must remain.
//  4. Guided search: the landmarks of the candidate and its covisible_neighbours strongest covisible
//     keyframes are projected into the current keyframe at T_world_candidate * T_current_candidate^-1 with
//     the projection_fuser (scale range, viewing angle, octave-scaled radius, chi-square gate, descriptor
//     bound max_descriptor_distance).
//  5. Final fit: the current keyframe's pose in the candidate's map is re-estimated from every guided match
//     by the pose optimiser (reprojection and disparity residuals, chi-square outlier rounds), and the
//     candidate is accepted with at least min_projected_matches inliers. Without it the constraint rests on
//     the few dozen descriptor matches of step 3 alone: on the synthetic loop, corrections of 2-12 cm were
//     applied to a map that was right within 2 mm.
//
// Invalid data never reaches Ceres or RANSAC: a matched pair with a non-finite landmark position, keypoint
// or keyframe pose is left out (with fewer than min_matches left the candidate is refused, saying so), and
// the final fit is the pose optimiser's, which leaves such matches out too.
//
// Defaults are ORB-SLAM2's: ratio 0.75 and the bound 50 of 256 bits (TH_LOW) of its loop matching, 20 matches
// to try the solver, RANSAC with 300 iterations and 20 inliers, chi2 9.210 (99% for 2 dof, its Sim3Solver's
// bound), 20 inliers after optimisation and 40 after the projection search. Its loop search also takes every
// keyframe covisible with the candidate; the 10 strongest hold nearly all the landmarks the current keyframe
// can see.
//
// Not thread-safe: an instance keeps the last call's diagnostics and its fuser's buffers.
#pragma once

#include <string>
#include <vector>

#include "components/loop_closing/loop_closing_inputs.hpp"
#include "components/mapping/landmark_fuser.hpp"
#include "components/tracking/pose_optimizer.hpp"
#include "core/composition/parameters.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

class ComponentRegistry;

class RigidLoopVerifier : public CComponent<LoopVerificationInput, C6SampleSample> {
 public:
  struct Options {
    double ratio = 0.75;  // best Hamming distance must be below ratio * second best
    // Fraction of the descriptor's bits (round(0.195 * 256) = 50), for the C1 matching and the guided search.
    double max_descriptor_distance = 0.195;
    int min_matches = 20;  // descriptor matches to try RANSAC, and RANSAC inliers to refine
    int ransac_iterations = 300;
    double chi2 = 9.210;  // reprojection bound per image, times the octave's sigma^2
    int min_inliers = 20;
    int covisible_neighbours = 10;
    int min_projected_matches = 40;
  };

  // Both throw ConfigError naming the offending key.
  explicit RigidLoopVerifier(Parameters& parameters);
  explicit RigidLoopVerifier(const Options& options);

  // Throws std::invalid_argument when the map is missing or does not hold the current keyframe.
  CorrespondenceSet<C6SampleSample> match(const LoopVerificationInput& input) override;
  std::string descriptorRefusal(const DescriptorKind& kind) const override;

  // Why each candidate tried in the last call was refused, one "keyframe N: reason" per line; empty when the
  // first candidate was accepted or none was given.
  const std::string& lastRejection() const { return last_rejection_; }
  // For the candidate accepted in the last call (empty otherwise): the guided search's matches between
  // features of the current keyframe that observe a landmark and landmarks of the candidate's neighbourhood,
  // as fusions: `kept` is the candidate-side landmark (the older map), `replaced` the current-side one.
  const std::vector<C4LandmarkLandmark>& lastMatches() const { return last_matches_; }

  const Options& options() const { return options_; }

  static void registerWith(ComponentRegistry& registry);

 private:
  Options options_;
  LandmarkFuser fuser_;    // the guided projection search
  PoseOptimizer refiner_;  // the final fit to every guided match
  std::string last_rejection_;
  std::vector<C4LandmarkLandmark> last_matches_;
};

}  // namespace modslam
