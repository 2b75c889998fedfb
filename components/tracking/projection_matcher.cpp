#include "components/tracking/projection_matcher.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "components/features/descriptor_matching.hpp"

namespace modslam {

namespace {

constexpr int kRotationBins = 30;

int predictOctave(const ProjectionCandidate& c, double distance, const ScalePyramid& pyramid) {
  if (c.previous_octave >= 0) return c.previous_octave;
  if (c.max_distance <= 0) return 0;
  const double ratio = c.max_distance / distance;
  const int level = static_cast<int>(std::ceil(std::log(ratio) / std::log(double(pyramid.scale_factor))));
  return std::clamp(level, 0, pyramid.levels - 1);
}

int rotationBin(float from_deg, float to_deg) {
  float d = to_deg - from_deg;
  if (d < 0) d += 360.0f;
  return std::min(kRotationBins - 1, static_cast<int>(d * kRotationBins / 360.0f));
}

}  // namespace

ProjectionMatcher::ProjectionMatcher(Parameters& p)
    : ProjectionMatcher(Options{
          p.get<double>("max_descriptor_distance", Options{}.max_descriptor_distance, isDistanceFraction,
                        kDistanceFractionExpectation),
          p.get<float>(
              "ratio", 0.8f, [](const float& v) { return v > 0 && v <= 1; }, "in (0, 1]"),
          p.get<bool>("check_orientation", true),
          p.get<double>(
              "min_viewing_cos", 0.5, [](const double& v) { return v >= -1 && v <= 1; }, "in [-1, 1]")}) {}

std::string ProjectionMatcher::descriptorRefusal(const DescriptorKind& kind) const {
  return binaryDescriptorRefusal("projection_matcher", kind);
}

CorrespondenceSet<C2FeatureLandmark> ProjectionMatcher::match(const ProjectionMatchInput& in) {
  const FeatureSet& features = *in.features;
  if (const std::string problem = binaryDescriptorProblem(features); !problem.empty())
    throw std::invalid_argument("projection_matcher: frame " + problem);
  const int descriptor_bytes = features.descriptor_kind.bytes();
  const int max_descriptor_distance =
      distanceInBits(options_.max_descriptor_distance, features.descriptor_kind);
  const ScalePyramid& pyramid = features.pyramid;
  const SE3 T_camera_world = in.T_world_camera.inverse();
  const Eigen::Vector3d centre = in.T_world_camera.translation();

  // Best candidate per feature, so two landmarks never claim the same feature.
  struct Claim {
    int distance = std::numeric_limits<int>::max();
    std::size_t candidate = 0;
  };
  std::vector<Claim> claims(features.size());
  std::vector<int> rotation_bin(features.size(), -1);

  for (std::size_t ci = 0; ci < in.candidates->size(); ++ci) {
    const ProjectionCandidate& c = (*in.candidates)[ci];
    const Eigen::Vector3d p = T_camera_world * c.position_world;
    const auto pixel = in.camera->project(p);
    if (!pixel || !in.camera->isInImage(*pixel)) continue;
    const double distance = (c.position_world - centre).norm();
    if (c.max_distance > 0 && (distance > 1.2 * c.max_distance || distance < 0.8 * c.min_distance)) continue;
    if (c.viewing_direction.squaredNorm() > 0 &&
        (c.position_world - centre).dot(c.viewing_direction) < options_.min_viewing_cos * distance)
      continue;

    const int octave = predictOctave(c, distance, pyramid);
    const float radius = in.radius * pyramid.scale[octave];
    nearby_.clear();
    in.grid->query(float(pixel->x()), float(pixel->y()), radius, std::max(0, octave - 1),
                   std::min(pyramid.levels - 1, octave + 1), nearby_);
    const double predicted_right_u = pixel->x() - in.bf / p.z();

    int best = std::numeric_limits<int>::max(), second = std::numeric_limits<int>::max();
    int best_octave = -1, second_octave = -1;
    FeatureIndex best_feature = 0;
    for (const FeatureIndex f : nearby_) {
      if (in.feature_taken && (*in.feature_taken)[f]) continue;
      if (in.bf > 0 && f < features.right_u.size() && features.right_u[f] >= 0 &&
          std::abs(predicted_right_u - features.right_u[f]) > radius)
        continue;
      const int d =
          hammingDistance(c.descriptor, features.descriptors.ptr<std::uint8_t>(int(f)), descriptor_bytes);
      if (d < best) {
        second = best;
        second_octave = best_octave;
        best = d;
        best_octave = features.keypoints[f].octave;
        best_feature = f;
      } else if (d < second) {
        second = d;
        second_octave = features.keypoints[f].octave;
      }
    }
    if (best > max_descriptor_distance) continue;
    // The ratio test only means something between features of the same scale.
    if (best_octave == second_octave && best > options_.ratio * second) continue;
    if (best >= claims[best_feature].distance) continue;
    claims[best_feature] = Claim{best, ci};
    rotation_bin[best_feature] = -1;  // a replaced claim's rotation must not judge the new one
    if (c.previous_angle_deg >= 0 && features.keypoints[best_feature].angle_deg >= 0)
      rotation_bin[best_feature] =
          rotationBin(c.previous_angle_deg, features.keypoints[best_feature].angle_deg);
  }

  // Rotation consistency: frame-to-frame, the true matches share one in-plane rotation; keep the three
  // most populated bins of angle differences (neighbouring bins catch the spread) and drop the rest.
  std::array<bool, kRotationBins> keep_bin;
  keep_bin.fill(true);
  if (options_.check_orientation) {
    std::array<int, kRotationBins> histogram{};
    int with_angle = 0;
    for (std::size_t f = 0; f < claims.size(); ++f)
      if (claims[f].distance != std::numeric_limits<int>::max() && rotation_bin[f] >= 0) {
        ++histogram[rotation_bin[f]];
        ++with_angle;
      }
    if (with_angle > 0) {
      std::array<int, kRotationBins> order;
      for (int i = 0; i < kRotationBins; ++i)
        order[i] = i;
      std::partial_sort(order.begin(), order.begin() + 3, order.end(),
                        [&](int a, int b) { return histogram[a] > histogram[b]; });
      keep_bin.fill(false);
      const int top = histogram[order[0]];
      for (int k = 0; k < 3; ++k)
        // Bins far weaker than the dominant one are noise, as in a single dominant rotation.
        if (histogram[order[k]] > 0 && (k == 0 || histogram[order[k]] >= 0.1 * top))
          keep_bin[order[k]] = true;
    }
  }

  CorrespondenceSet<C2FeatureLandmark> out;
  for (std::size_t f = 0; f < claims.size(); ++f) {
    if (claims[f].distance == std::numeric_limits<int>::max()) continue;
    if (rotation_bin[f] >= 0 && !keep_bin[rotation_bin[f]]) continue;
    out.items.push_back(C2FeatureLandmark{static_cast<FeatureIndex>(f),
                                          (*in.candidates)[claims[f].candidate].landmark,
                                          static_cast<float>(claims[f].distance)});
  }
  return out;
}

void ProjectionMatcher::registerWith(ComponentRegistry& registry) {
  registry.add<CComponent<ProjectionMatchInput, C2FeatureLandmark>, ProjectionMatcher>(
      "projection_matcher",
      "C2: projects landmarks with a predicted pose and matches binary descriptors nearby");
}

}  // namespace modslam
