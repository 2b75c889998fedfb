// Inputs of the loop-closing group's C6 (constraint) and OE slots. Both read one immutable map version.
#pragma once

#include <map>
#include <vector>

#include "components/storage/keyframe_map.hpp"
#include "core/camera/pinhole_camera.hpp"
#include "core/correspondence/correspondences.hpp"
#include "core/entities/ids.hpp"
#include "core/geometry/se3.hpp"

namespace modslam {

// Geometric verification of loop hypotheses between the current keyframe and earlier ones (RGB-D/stereo:
// both sides have metric landmarks, so the constraint is a rigid SE3 transform).
struct LoopVerificationInput {
  const KeyframeMap* map = nullptr;  // the snapshot the hypotheses were found in
  SampleId current;                  // the keyframe that may close a loop
  std::vector<SampleId> candidates;  // hypotheses to verify, most promising first
  PinholeCamera camera;              // ideal (undistorted) pinhole camera of the left/colour image
  double bf = 0;                     // baseline * fx, for the right-image residual
};

// The essential graph of one map version, to be re-optimised after a loop is accepted.
struct EssentialGraphInput {
  const KeyframeMap* map = nullptr;
  // The accepted loop constraint(s) of this correction and every earlier one: kind kLoopConstraint, `from`
  // and `to` keyframes in the map, T_from_to = T_world_from^-1 * T_world_to as measured.
  std::vector<C6SampleSample> loop_constraints;
  // Feed-forward corrected poses (T_world_camera) of the current keyframe's neighbourhood: the optimisation
  // starts from these instead of the map's poses for these keyframes.
  std::map<SampleId, SE3> corrected_poses;
  // Held fixed (the gauge): typically the loop keyframe the current one was matched to.
  SampleId fixed;
};

}  // namespace modslam
