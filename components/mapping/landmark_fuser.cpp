#include "components/mapping/landmark_fuser.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>

#include "components/features/descriptor_matching.hpp"

namespace modslam {

namespace {

constexpr double kPi = 3.14159265358979323846;
// 95% bounds of the chi-square distribution: a pixel error has 2 dof, with the right-image u 3.
constexpr double kChi2Mono = 5.991;
constexpr double kChi2Stereo = 7.815;
constexpr int kNoDistance = std::numeric_limits<int>::max();

int predictOctave(const ProjectionCandidate& c, double distance, const ScalePyramid& pyramid) {
  if (c.max_distance <= 0) return std::clamp(c.previous_octave, 0, pyramid.levels - 1);
  const double ratio = c.max_distance / distance;
  const int level = static_cast<int>(std::ceil(std::log(ratio) / std::log(double(pyramid.scale_factor))));
  return std::clamp(level, 0, pyramid.levels - 1);
}

LandmarkFuser::Options readOptions(Parameters& p) {
  const LandmarkFuser::Options defaults;
  return LandmarkFuser::Options{
      p.get<float>("radius_px", defaults.radius_px),
      p.get<double>("max_descriptor_distance", defaults.max_descriptor_distance),
      p.get<double>("max_view_angle_deg", defaults.max_view_angle_deg),
  };
}

}  // namespace

LandmarkFuser::LandmarkFuser(const Options& options)
    : LandmarkFuser(options, [](const std::string& key) { return "projection_fuser." + key; }) {}

LandmarkFuser::LandmarkFuser(Parameters& parameters)
    : LandmarkFuser(readOptions(parameters),
                    [&parameters](const std::string& key) { return parameters.keyPath(key); }) {}

LandmarkFuser::LandmarkFuser(const Options& options,
                             const std::function<std::string(const std::string&)>& key_path)
    : options_(options) {
  const auto require = [&](bool ok, const std::string& key, const std::string& expectation) {
    if (!ok) throw ConfigError(key_path(key) + ": must be " + expectation);
  };
  require(options_.radius_px > 0, "radius_px", "positive");
  require(isDistanceFraction(options_.max_descriptor_distance), "max_descriptor_distance",
          kDistanceFractionExpectation);
  require(options_.max_view_angle_deg > 0 && options_.max_view_angle_deg <= 180, "max_view_angle_deg",
          "in (0, 180]");
}

CorrespondenceSet<C2FeatureLandmark> LandmarkFuser::match(const LandmarkFusionInput& in) {
  if (!in.features || !in.camera || !in.candidates)
    throw std::invalid_argument("projection_fuser: features, camera and candidates are required");
  const FeatureSet& features = *in.features;
  if (const std::string problem = binaryDescriptorProblem(features); !problem.empty())
    throw std::invalid_argument("projection_fuser: keyframe " + problem);
  const int descriptor_bytes = features.descriptor_kind.bytes();
  const int max_descriptor_distance =
      distanceInBits(options_.max_descriptor_distance, features.descriptor_kind);
  const PinholeCamera& camera = *in.camera;
  const ScalePyramid& pyramid = features.pyramid;
  const SE3 T_camera_world = in.T_world_camera.inverse();
  const Eigen::Vector3d centre = in.T_world_camera.translation();
  const double min_view_cos = std::cos(options_.max_view_angle_deg * kPi / 180.0);

  std::optional<FeatureGrid> own_grid;
  const FeatureGrid* grid = in.grid;
  if (!grid) grid = &own_grid.emplace(features, camera.width(), camera.height());

  // Best candidate per feature, so two landmarks never claim the same feature.
  struct Claim {
    int distance = kNoDistance;
    LandmarkId landmark;
  };
  std::vector<Claim> claims(features.size());

  for (const ProjectionCandidate& c : *in.candidates) {
    if (!c.descriptor) throw std::invalid_argument("projection_fuser: a candidate has no descriptor");
    const Eigen::Vector3d p = T_camera_world * c.position_world;
    const auto pixel = camera.project(p);
    if (!pixel || !camera.isInImage(*pixel)) continue;
    const Eigen::Vector3d ray = c.position_world - centre;
    const double distance = ray.norm();
    if (c.max_distance > 0 && (distance < 0.8 * c.min_distance || distance > 1.2 * c.max_distance)) continue;
    const double direction_norm = c.viewing_direction.norm();
    if (direction_norm > 0 && ray.dot(c.viewing_direction) < min_view_cos * distance * direction_norm)
      continue;

    const int octave = predictOctave(c, distance, pyramid);
    nearby_.clear();
    // A landmark seen from closer than predicted shows at a finer octave, never at a coarser one.
    grid->query(float(pixel->x()), float(pixel->y()), options_.radius_px * pyramid.scale[octave],
                std::max(0, octave - 1), octave, nearby_);
    const double predicted_right_u = pixel->x() - in.bf / p.z();

    int best = kNoDistance;
    FeatureIndex best_feature = 0;
    for (const FeatureIndex f : nearby_) {
      const Keypoint& kp = features.keypoints[f];
      double chi2 = (kp.undistorted.cast<double>() - *pixel).squaredNorm();
      double bound = kChi2Mono;
      if (in.bf > 0 && f < features.right_u.size() && features.right_u[f] >= 0) {
        const double e_right = features.right_u[f] - predicted_right_u;
        chi2 += e_right * e_right;
        bound = kChi2Stereo;
      }
      if (chi2 >= bound * pyramid.sigma2[kp.octave]) continue;
      const int d =
          hammingDistance(c.descriptor, features.descriptors.ptr<std::uint8_t>(int(f)), descriptor_bytes);
      if (d < best) {
        best = d;
        best_feature = f;
      }
    }
    if (best > max_descriptor_distance) continue;
    Claim& claim = claims[best_feature];
    if (best < claim.distance) claim = Claim{best, c.landmark};
  }

  CorrespondenceSet<C2FeatureLandmark> out;
  for (std::size_t f = 0; f < claims.size(); ++f)
    if (claims[f].distance != kNoDistance)
      out.items.push_back(C2FeatureLandmark{static_cast<FeatureIndex>(f), claims[f].landmark,
                                            static_cast<float>(claims[f].distance)});
  return out;
}

std::string LandmarkFuser::descriptorRefusal(const DescriptorKind& kind) const {
  return binaryDescriptorRefusal("projection_fuser", kind);
}

void LandmarkFuser::registerWith(ComponentRegistry& registry) {
  registry.add<CComponent<LandmarkFusionInput, C2FeatureLandmark>, LandmarkFuser>(
      "projection_fuser",
      "C2: projects neighbouring keyframes' landmarks into a keyframe to find the features observing them");
}

}  // namespace modslam
