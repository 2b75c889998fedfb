// LandmarkTriangulator — role X (landmark positions): creates landmarks from C1 matches between a new
// keyframe and a covisible neighbour, for features the sensor gave no usable depth. Registered as
// "landmark_triangulator".
//
//   inputs:     TriangulationInput: both keyframes' features, poses, the shared ideal camera, bf, and the
//               C1 matches (query in keyframe 1, train in keyframe 2).
//   output:     LandmarkEstimates: one estimate per accepted match, in the order of the matches, with
//               `feature` the keyframe-1 (query) index. triangulate() returns the same estimates together
//               with the C1 pair behind each one and a per-match outcome, so the caller can register both
//               observations without searching.
//   parameters: min_parallax_cos (0.9998: rays closer than about 1.1 degrees are too parallel to fix a
//               depth), chi2_mono (5.991), chi2_stereo (7.815), scale_consistency (1.5).
//
// Per match, as ORB-SLAM2's CreateNewMapPoints: the angle between the two viewing rays is compared with the
// angle a stereo/RGB-D feature's own baseline gives at its measured depth. When the rays are wider (and not
// near-parallel) the point is triangulated linearly (DLT on normalised coordinates, SVD); otherwise a
// feature with depth places it from that depth if its stereo angle is the better one; otherwise it is
// rejected. The point must then be in front of both cameras, reproject within the chi-square bound of each
// keyframe's octave variance (u, v, and u_r = u - bf / z for features with right_u), and its distances to
// the two camera centres must agree with the two octaves' scale ratio within scale_consistency x the
// pyramid scale factor (a corner seen at very different scales is not one point).
//
// Stateless between calls; safe to share once constructed.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "components/mapping/triangulation_inputs.hpp"
#include "core/composition/component_registry.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

class LandmarkTriangulator : public XComponent<TriangulationInput, LandmarkEstimates> {
 public:
  struct Options {
    double min_parallax_cos = 0.9998;
    double chi2_mono = 5.991;
    double chi2_stereo = 7.815;
    double scale_consistency = 1.5;
  };

  // What became of one match; counted by the caller for logs, and precise in tests.
  enum class Outcome { kAccepted, kNoParallax, kDegenerate, kBehindCamera, kReprojection, kScale };

  struct Triangulation {
    LandmarkEstimates estimates;          // what estimate() returns
    std::vector<C1FeatureFeature> pairs;  // pairs[k] is the match behind estimates.landmarks[k]
    std::vector<Outcome> outcomes;        // one per input match, in input order
  };

  // Both throw ConfigError naming the key for an out-of-range value.
  explicit LandmarkTriangulator(const Options& options);
  explicit LandmarkTriangulator(Parameters& parameters);

  // Throw std::invalid_argument for missing inputs or match indices outside the feature sets.
  LandmarkEstimates estimate(const TriangulationInput& input) override;
  Triangulation triangulate(const TriangulationInput& input) const;

  const Options& options() const { return options_; }
  static void registerWith(ComponentRegistry& registry);

 private:
  LandmarkTriangulator(const Options& options,
                       const std::function<std::string(const std::string&)>& key_path);

  Options options_;
};

}  // namespace modslam
