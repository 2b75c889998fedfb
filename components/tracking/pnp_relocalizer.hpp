// PnpRelocalizer — role X: a pose for a lost frame, with no pose prior, from candidate keyframes.
// Registered as "pnp_relocalizer".
//
//   inputs:     RelocalizationInput: the frame's features, candidate keyframes (most promising first) with
//               the world position of the landmark behind each of their features, the ideal camera, bf.
//   output:     SamplePoseEstimate: T_world_camera with covariance; `inlier_mask` is indexed by the frame's
//               features (true: matched to a landmark of the accepted keyframe and consistent with the pose).
//   parameters: max_candidates (5), ratio (0.75), max_descriptor_distance (0.195 of the descriptor's bits:
//               50 of ORB's 256), pnp_inlier_ratio (0.02),
//               final_inlier_ratio (0.03), min_pnp_inliers (15), min_final_inliers (20).
//
// Per candidate, until one succeeds: brute-force Hamming matching of the frame's binary descriptors (any
// length; the candidate's must be of the same kind) against the candidate's landmark features (Lowe ratio
// test, absolute bound, one frame feature per landmark), EPnP in RANSAC on the 3-D/2-D pairs, then the robust
// PoseOptimizer over all pairs from the RANSAC pose. The pose is accepted when enough pairs survive the
// refinement.
//
// "Enough" is a share of the frame's features (pnp_inlier_ratio after RANSAC, final_inlier_ratio after the
// refinement), never below the absolute floors: the matches a wrong candidate produces by chance grow with
// the number of features, and so must the evidence that rules it out (20 / 30 at 1000 features, 40 / 60 at
// KITTI's 2000). The caller is expected to confirm the pose against its local map, as the tracker does with
// a wider projection search, which is where ORB-SLAM2 puts its own 50-inlier test.
#pragma once

#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "components/tracking/pose_optimizer.hpp"
#include "core/camera/pinhole_camera.hpp"
#include "core/composition/parameters.hpp"
#include "core/entities/feature.hpp"
#include "core/entities/ids.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

class ComponentRegistry;

// A keyframe that may see the lost frame's scene. `landmark_world[i]` is the world position of the landmark
// observed by feature i of `features`, or nullopt when that feature has none.
struct RelocalizationCandidate {
  SampleId id;
  const FeatureSet* features = nullptr;
  std::vector<std::optional<Eigen::Vector3d>> landmark_world;
};

struct RelocalizationInput {
  const FeatureSet* frame = nullptr;
  std::vector<RelocalizationCandidate> candidates;  // tried in order, e.g. most recent or best scored first
  PinholeCamera camera;  // ideal (undistorted) pinhole camera of the left/colour image
  double bf = 0;         // baseline * fx, for the stereo residual of the refinement
  double max_stereo_depth = std::numeric_limits<double>::infinity();  // see PoseOptimizationInput
};

class PnpRelocalizer : public XComponent<RelocalizationInput> {
 public:
  struct Options {
    int max_candidates = 5;
    double ratio = 0.75;                     // best distance must be below ratio * second best
    double max_descriptor_distance = 0.195;  // fraction of the descriptor's bits (round(0.195 * 256) = 50)
    double pnp_inlier_ratio = 0.02;          // of the frame's features
    double final_inlier_ratio = 0.03;
    int min_pnp_inliers = 15;
    int min_final_inliers = 20;
  };

  // Both throw ConfigError naming the offending key.
  explicit PnpRelocalizer(Parameters& parameters);
  explicit PnpRelocalizer(const Options& options);

  SamplePoseEstimate estimate(const RelocalizationInput& input) override;
  std::string descriptorRefusal(const DescriptorKind& kind) const override;

  const Options& options() const { return options_; }

  static void registerWith(ComponentRegistry& registry);

 private:
  Options options_;
  PoseOptimizer refiner_;  // its own min_inliers is the floor; the share of features is tested here
};

}  // namespace modslam
