// EpipolarMatcher — role C (C1 feature-feature): matches the features of two keyframes that have no
// landmark yet, searching along epipolar lines, so the triangulator can create landmarks from them.
// Registered as "epipolar_matcher".
//
//   inputs:     EpipolarMatchInput: both FeatureSets (binary descriptors of one kind), an optional
//   FeatureGrid over
//               keyframe 2, both T_world_camera poses, the shared ideal camera, optional `taken` masks.
//   output:     CorrespondenceSet<C1FeatureFeature>, query in keyframe 1, train in keyframe 2, one-to-one,
//               ordered by query.
//   parameters: max_descriptor_distance (0.195 of the descriptor's bits: ORB-SLAM2's TH_LOW, 50 of 256),
//               ratio (0.6, best vs second best on the same octave), check_orientation (true: keep the
//               dominant rotation bins), chi2_epipolar (3.84: a candidate's squared distance to the line, in
//               units of its octave's sigma^2, 95% of a 1-dof chi-square), min_depth (0.1 m), max_depth (20
//               m).
//
// Without a vocabulary (issue 6) the candidates come from geometry alone: the ray of a keyframe-1 feature,
// between min_depth and max_depth in front of both cameras, projects into keyframe 2 as a segment of its
// epipolar line; the grid is queried along that segment and each candidate is kept when its distance to the
// line (fundamental matrix from the relative pose and intrinsics) passes the chi-square test at its octave.
// Candidates near the epipole are skipped (within 10 x the octave's scale, as ORB-SLAM2): there every line
// passes close, so the check says nothing about depth. Each keyframe-2 feature keeps the keyframe-1
// feature closest in descriptor, then the rotation histogram drops matches whose in-plane rotation
// disagrees with the dominant one.
//
// Not thread-safe: an instance keeps scratch buffers between calls.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "components/mapping/triangulation_inputs.hpp"
#include "core/composition/component_registry.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

class EpipolarMatcher : public CComponent<EpipolarMatchInput, C1FeatureFeature> {
 public:
  struct Options {
    double max_descriptor_distance = 0.195;  // fraction of the descriptor's bits (round(0.195 * 256) = 50)
    float ratio = 0.6f;
    bool check_orientation = true;
    double chi2_epipolar = 3.84;
    double min_depth = 0.1;
    double max_depth = 20.0;
  };
  // Both throw ConfigError naming the key for an out-of-range value.
  explicit EpipolarMatcher(const Options& options);
  explicit EpipolarMatcher(Parameters& parameters);

  // Throws std::invalid_argument for missing inputs, descriptors that are not binary rows of their kind or
  // two FeatureSets of different kinds.
  CorrespondenceSet<C1FeatureFeature> match(const EpipolarMatchInput& input) override;
  std::string descriptorRefusal(const DescriptorKind& kind) const override;

  const Options& options() const { return options_; }
  static void registerWith(ComponentRegistry& registry);

 private:
  EpipolarMatcher(const Options& options, const std::function<std::string(const std::string&)>& key_path);

  Options options_;
  std::vector<FeatureIndex> nearby_;  // grid query results, reused per query
  std::vector<int> seen_by_;          // per keyframe-2 feature: the last query that examined it
};

}  // namespace modslam
