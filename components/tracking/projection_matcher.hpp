// Role C (C2 feature-landmark): projects landmarks into a frame with a predicted pose and matches each to the
// most similar feature near its projection.
// Inputs: the frame's features and their FeatureGrid, the camera (and bf for the right-image check), the
// predicted T_world_camera, candidate landmarks (position, descriptor, predicted scale: the octave it was
// last seen at, or its distance range), features already taken, and the search radius in level-0 pixels.
// Output: CorrespondenceSet<C2FeatureLandmark>, at most one landmark per feature.
// Descriptors: any binary kind (Hamming distance over the features' descriptor_kind.bytes()); a candidate's
// descriptor is of the frame features' kind.
// Parameters: max_descriptor_distance (0.39 of the descriptor's bits: ORB's 100 of 256), ratio (0.8, best vs
// second best on the same octave), check_orientation (true: keep the dominant rotation bins when previous
// angles are known), min_viewing_cos (0.5: the landmark must be seen within 60 degrees of its mean viewing
// direction).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "components/features/feature_grid.hpp"
#include "core/camera/pinhole_camera.hpp"
#include "core/composition/component_registry.hpp"
#include "core/entities/landmark.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

struct ProjectionCandidate {
  LandmarkId landmark;
  Eigen::Vector3d position_world = Eigen::Vector3d::Zero();
  // descriptor_kind.bytes() bytes of the kind of the features it is matched against (the map holds one
  // kind: the extractor's); valid for the duration of the call.
  const std::uint8_t* descriptor = nullptr;
  int previous_octave = -1;       // octave in the frame it was last matched in, if any
  float previous_angle_deg = -1;  // keypoint angle there, for the rotation-consistency check
  double max_distance = 0;        // scale-invariance range; 0 when unknown
  double min_distance = 0;
  Eigen::Vector3d viewing_direction = Eigen::Vector3d::Zero();  // zero when unknown
};

// A map landmark as a candidate (no previous-frame octave or angle); it points into the landmark's
// descriptor, so the landmark must outlive the match call.
inline ProjectionCandidate projectionCandidate(const Landmark& lm) {
  ProjectionCandidate c;
  c.landmark = lm.id;
  c.position_world = lm.position_world;
  c.descriptor = lm.descriptor.ptr<std::uint8_t>(0);
  c.max_distance = lm.max_distance;
  c.min_distance = lm.min_distance;
  c.viewing_direction = lm.mean_viewing_direction;
  return c;
}

struct ProjectionMatchInput {
  const FeatureSet* features = nullptr;
  const FeatureGrid* grid = nullptr;
  const PinholeCamera* camera = nullptr;
  double bf = 0;
  SE3 T_world_camera;
  const std::vector<ProjectionCandidate>* candidates = nullptr;
  const std::vector<bool>* feature_taken = nullptr;  // optional: features that must not be matched again
  float radius = 7.0f;
};

class ProjectionMatcher : public CComponent<ProjectionMatchInput, C2FeatureLandmark> {
 public:
  struct Options {
    double max_descriptor_distance = 0.39;  // fraction of the descriptor's bits (round(0.39 * 256) = 100)
    float ratio = 0.8f;
    bool check_orientation = true;
    double min_viewing_cos = 0.5;
  };
  explicit ProjectionMatcher(const Options& options) : options_(options) {}
  explicit ProjectionMatcher(Parameters& parameters);

  // Throws std::invalid_argument for features whose descriptors are not binary rows of their kind.
  CorrespondenceSet<C2FeatureLandmark> match(const ProjectionMatchInput& input) override;
  std::string descriptorRefusal(const DescriptorKind& kind) const override;

  static void registerWith(ComponentRegistry& registry);

 private:
  Options options_;
  std::vector<FeatureIndex> nearby_;  // reused per query
};

}  // namespace modslam
