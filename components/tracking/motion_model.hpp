// Role X: constant-velocity motion model. Predicts the current camera pose from the two previous estimates,
// scaling the last inter-frame motion by the ratio of time steps (so dropped frames are bridged).
// Input: MotionPredictionInput (the two previous poses with stamps, the current stamp).
// Output: SamplePoseEstimate (invalid without two previous poses with increasing stamps: no velocity).
// Parameters: max_gap_s (1.0): beyond this gap since the last pose there is no prediction.
#pragma once

#include <optional>

#include "core/composition/component_registry.hpp"
#include "core/geometry/trajectory.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

struct MotionPredictionInput {
  std::optional<StampedPose> previous;
  std::optional<StampedPose> before_previous;
  double stamp = 0;
};

class MotionModel : public XComponent<MotionPredictionInput> {
 public:
  explicit MotionModel(double max_gap_s = 1.0) : max_gap_s_(max_gap_s) {}
  explicit MotionModel(Parameters& parameters);

  SamplePoseEstimate estimate(const MotionPredictionInput& input) override;

  static void registerWith(ComponentRegistry& registry);

 private:
  double max_gap_s_;
};

}  // namespace modslam
