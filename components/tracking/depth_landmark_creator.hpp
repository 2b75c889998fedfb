// Role X (landmark positions): creates landmarks for a new keyframe from its measured depth (RGB-D or
// stereo). Close points first: every unmatched feature nearer than `close_depth_baselines` x baseline is
// used, then farther ones in order of depth until at least `min_new` are created and the keyframe observes
// landmarks (tracked or new) with at least `min_observed_fraction` of its features. Far depth is too
// uncertain to trust on its own, so a keyframe that tracks enough takes only close points; one that tracks
// little (the first keyframe, or after a large motion outdoors, where most points are far) takes far ones
// too, whose image positions still pin the rotation and which mapping refines from later views.
// Input: DepthLandmarkInput (features with depth, the keyframe pose, features that already observe a
// landmark, the baseline).
// Output: LandmarkEstimates (world position per feature used).
// Parameters: close_depth_baselines (40), min_new (100), min_observed_fraction (0.5), max_new (unlimited =
// 0).
#pragma once

#include <vector>

#include "core/camera/pinhole_camera.hpp"
#include "core/composition/component_registry.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

struct DepthLandmarkInput {
  const FeatureSet* features = nullptr;
  const PinholeCamera* camera = nullptr;
  double baseline = 0;
  SE3 T_world_camera;
  const std::vector<bool>* feature_taken = nullptr;  // features that already observe a landmark
};

class DepthLandmarkCreator : public XComponent<DepthLandmarkInput, LandmarkEstimates> {
 public:
  struct Options {
    double close_depth_baselines = 40;
    int min_new = 100;
    double min_observed_fraction = 0.5;
    int max_new = 0;
  };
  explicit DepthLandmarkCreator(const Options& options) : options_(options) {}
  explicit DepthLandmarkCreator(Parameters& parameters);

  LandmarkEstimates estimate(const DepthLandmarkInput& input) override;
  double closeDepth(double baseline) const { return options_.close_depth_baselines * baseline; }

  static void registerWith(ComponentRegistry& registry);

 private:
  Options options_;
};

}  // namespace modslam
