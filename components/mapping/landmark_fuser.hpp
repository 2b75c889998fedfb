// LandmarkFuser — role C (C2 feature-landmark): projects the landmarks of neighbouring keyframes into one
// keyframe and finds the feature of that keyframe that observes each, so the caller can add the observation
// (the feature observes nothing yet) or fuse two landmarks (it observes another one).
// Registered as "projection_fuser".
//
//   inputs:     LandmarkFusionInput: the target keyframe's FeatureSet (binary descriptors of any kind,
//               undistorted, with right_u when it has depth), an optional FeatureGrid over it, the ideal
//               camera, bf, the keyframe's T_world_camera and the candidate landmarks (position, descriptor
//               of the features' kind, scale range, viewing direction).
//   output:     CorrespondenceSet<C2FeatureLandmark>, one-to-one, ordered by feature.
//   parameters: radius_px (3: search radius in level-0 pixels, times the predicted octave's scale),
//               max_descriptor_distance (0.195 of the descriptor's bits: ORB-SLAM2's TH_LOW, 50 of 256),
//               max_view_angle_deg (60: the
//               landmark must be seen within this angle of its mean viewing direction).
//
// A candidate is projected only when it lies in front of the camera, inside the image, within its
// scale-invariance range (0.8 x min_distance to 1.2 x max_distance) and within the viewing angle. Its octave
// is predicted from its distance (from previous_octave, else 0, when the range is unknown); the features near
// the projection at that octave or one finer must also agree with the projection geometrically: the squared
// reprojection error (plus the right-image error for features with right_u) in units of the feature's octave
// sigma^2 below the 95% chi-square bound (5.991 for 2 dof, 7.815 for 3). The one closest in descriptor is
// kept if within max_descriptor_distance, and each feature keeps the candidate closest to it. There is no
// ratio test: the geometric gate is tight, and a keyframe often holds the same corner at two octaves.
//
// Not thread-safe: an instance keeps scratch buffers between calls.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "components/mapping/mapping_inputs.hpp"
#include "core/composition/component_registry.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

class LandmarkFuser : public CComponent<LandmarkFusionInput, C2FeatureLandmark> {
 public:
  struct Options {
    float radius_px = 3.0f;
    double max_descriptor_distance = 0.195;  // fraction of the descriptor's bits (round(0.195 * 256) = 50)
    double max_view_angle_deg = 60.0;
  };
  // Both throw ConfigError naming the key for an out-of-range value.
  explicit LandmarkFuser(const Options& options);
  explicit LandmarkFuser(Parameters& parameters);

  // Throws std::invalid_argument for missing inputs, a candidate without descriptor or descriptors that are
  // not binary rows of their kind.
  CorrespondenceSet<C2FeatureLandmark> match(const LandmarkFusionInput& input) override;
  std::string descriptorRefusal(const DescriptorKind& kind) const override;

  const Options& options() const { return options_; }
  static void registerWith(ComponentRegistry& registry);

 private:
  LandmarkFuser(const Options& options, const std::function<std::string(const std::string&)>& key_path);

  Options options_;
  std::vector<FeatureIndex> nearby_;  // grid query results, reused per candidate
};

}  // namespace modslam
