#include "components/mapping/epipolar_matcher.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>

#include <Eigen/Dense>

#include "components/features/descriptor_matching.hpp"

namespace modslam {

namespace {

constexpr int kRotationBins = 30;
constexpr int kNoDistance = std::numeric_limits<int>::max();

int rotationBin(float from_deg, float to_deg) {
  float d = to_deg - from_deg;
  if (d < 0) d += 360.0f;
  return std::min(kRotationBins - 1, static_cast<int>(d * kRotationBins / 360.0f));
}

// Liang-Barsky: clips the segment a-b to the rectangle [lo, hi]; nullopt when it lies wholly outside.
std::optional<std::array<Eigen::Vector2d, 2>> clipSegment(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                                                          const Eigen::Vector2d& lo,
                                                          const Eigen::Vector2d& hi) {
  const Eigen::Vector2d d = b - a;
  double t0 = 0, t1 = 1;
  for (int axis = 0; axis < 2; ++axis) {
    for (const auto& [p, q] :
         {std::pair{-d[axis], a[axis] - lo[axis]}, std::pair{d[axis], hi[axis] - a[axis]}}) {
      if (p == 0) {
        if (q < 0) return std::nullopt;
        continue;
      }
      const double t = q / p;
      if (p < 0)
        t0 = std::max(t0, t);
      else
        t1 = std::min(t1, t);
    }
  }
  if (t0 > t1) return std::nullopt;
  return std::array<Eigen::Vector2d, 2>{a + t0 * d, a + t1 * d};
}

EpipolarMatcher::Options readOptions(Parameters& p) {
  const EpipolarMatcher::Options defaults;
  return EpipolarMatcher::Options{
      p.get<double>("max_descriptor_distance", defaults.max_descriptor_distance),
      p.get<float>("ratio", defaults.ratio),
      p.get<bool>("check_orientation", defaults.check_orientation),
      p.get<double>("chi2_epipolar", defaults.chi2_epipolar),
      p.get<double>("min_depth", defaults.min_depth),
      p.get<double>("max_depth", defaults.max_depth),
  };
}

}  // namespace

EpipolarMatcher::EpipolarMatcher(const Options& options)
    : EpipolarMatcher(options, [](const std::string& key) { return "epipolar_matcher." + key; }) {}

EpipolarMatcher::EpipolarMatcher(Parameters& parameters)
    : EpipolarMatcher(readOptions(parameters),
                      [&parameters](const std::string& key) { return parameters.keyPath(key); }) {}

EpipolarMatcher::EpipolarMatcher(const Options& options,
                                 const std::function<std::string(const std::string&)>& key_path)
    : options_(options) {
  const auto require = [&](bool ok, const std::string& key, const std::string& expectation) {
    if (!ok) throw ConfigError(key_path(key) + ": must be " + expectation);
  };
  require(isDistanceFraction(options_.max_descriptor_distance), "max_descriptor_distance",
          kDistanceFractionExpectation);
  require(options_.ratio > 0 && options_.ratio <= 1, "ratio", "in (0, 1]");
  require(options_.chi2_epipolar > 0, "chi2_epipolar", "positive");
  require(options_.min_depth > 0, "min_depth", "positive");
  require(options_.max_depth > options_.min_depth, "max_depth", "greater than min_depth");
}

CorrespondenceSet<C1FeatureFeature> EpipolarMatcher::match(const EpipolarMatchInput& in) {
  if (!in.features1 || !in.features2 || !in.camera)
    throw std::invalid_argument("epipolar_matcher: features1, features2 and camera are required");
  const FeatureSet& f1 = *in.features1;
  const FeatureSet& f2 = *in.features2;
  if (const std::string problem = descriptorPairProblem(f1, "keyframe 1", f2, "keyframe 2"); !problem.empty())
    throw std::invalid_argument("epipolar_matcher: " + problem);
  const int descriptor_bytes = f1.descriptor_kind.bytes();
  const int max_descriptor_distance = distanceInBits(options_.max_descriptor_distance, f1.descriptor_kind);
  CorrespondenceSet<C1FeatureFeature> out;
  const PinholeCamera& camera = *in.camera;
  const ScalePyramid& pyramid2 = f2.pyramid;

  // p2 = R21 p1 + t21 maps camera-1 points into camera 2.
  const SE3 T_21 = in.T_world_camera2.inverse() * in.T_world_camera1;
  const Eigen::Matrix3d R21 = T_21.rotationMatrix();
  const Eigen::Vector3d t21 = T_21.translation();
  // Without a baseline there is no epipolar geometry, and nothing to triangulate.
  if (t21.norm() < 1e-9) return out;
  const Eigen::Matrix3d K = camera.intrinsicMatrix();
  const Eigen::Matrix3d K_inv = K.inverse();
  // x2^T F21 x1 = 0 for homogeneous undistorted pixels of the same point.
  const Eigen::Matrix3d F21 = K_inv.transpose() * skew(t21) * R21 * K_inv;
  // The epipole (camera 1's centre seen from camera 2); at infinity when t21 is parallel to the image plane.
  std::optional<Eigen::Vector2d> epipole;
  if (std::abs(t21.z()) > 1e-12) epipole = (K * t21).hnormalized();

  std::optional<FeatureGrid> own_grid;
  const FeatureGrid* grid = in.grid2;
  if (!grid) grid = &own_grid.emplace(f2, camera.width(), camera.height());

  // The widest band any octave accepts bounds the grid queries; each candidate then gets its own threshold.
  const double band = std::sqrt(options_.chi2_epipolar * pyramid2.sigma2.back());
  const double step = std::max(band, 8.0);
  const float query_radius = static_cast<float>(std::sqrt(band * band + 0.25 * step * step));
  const Eigen::Vector2d image_lo(-band, -band);
  const Eigen::Vector2d image_hi(camera.width() - 1 + band, camera.height() - 1 + band);

  // Per keyframe-2 feature, the best keyframe-1 feature claiming it, so the result is one-to-one.
  struct Claim {
    int distance = kNoDistance;
    FeatureIndex query = 0;
    int rotation_bin = -1;
  };
  std::vector<Claim> claims(f2.size());
  seen_by_.assign(f2.size(), -1);

  for (std::size_t i = 0; i < f1.size(); ++i) {
    if (in.taken1 && (*in.taken1)[i]) continue;
    const Keypoint& kp1 = f1.keypoints[i];
    const Eigen::Vector3d x1(kp1.undistorted.x(), kp1.undistorted.y(), 1.0);
    // Points of the ray at camera-1 depth d land at d * a + t21 in camera 2.
    const Eigen::Vector3d a = R21 * (K_inv * x1);
    double d_lo = options_.min_depth, d_hi = options_.max_depth;
    // Keep the part of the ray that is also at least min_depth in front of camera 2.
    if (a.z() > 0)
      d_lo = std::max(d_lo, (options_.min_depth - t21.z()) / a.z());
    else if (a.z() < 0)
      d_hi = std::min(d_hi, (options_.min_depth - t21.z()) / a.z());
    else if (t21.z() < options_.min_depth)
      continue;
    if (d_lo >= d_hi) continue;
    const Eigen::Vector2d end_lo = (K * (d_lo * a + t21)).hnormalized();
    const Eigen::Vector2d end_hi = (K * (d_hi * a + t21)).hnormalized();
    const auto segment = clipSegment(end_lo, end_hi, image_lo, image_hi);
    if (!segment) continue;

    const Eigen::Vector3d line = F21 * x1;
    const double line_norm2 = line.head<2>().squaredNorm();
    if (line_norm2 <= 0) continue;

    nearby_.clear();
    const Eigen::Vector2d along = (*segment)[1] - (*segment)[0];
    const int samples = 1 + static_cast<int>(std::ceil(along.norm() / step));
    for (int s = 0; s <= samples; ++s) {
      const Eigen::Vector2d at = (*segment)[0] + along * (double(s) / samples);
      grid->query(float(at.x()), float(at.y()), query_radius, -1, -1, nearby_);
    }

    int best = kNoDistance, second = kNoDistance;
    int best_octave = -1, second_octave = -1;
    FeatureIndex best_feature = 0;
    for (const FeatureIndex j : nearby_) {
      if (seen_by_[j] == static_cast<int>(i)) continue;  // neighbouring queries overlap
      seen_by_[j] = static_cast<int>(i);
      if (in.taken2 && (*in.taken2)[j]) continue;
      const Keypoint& kp2 = f2.keypoints[j];
      const Eigen::Vector2d x2 = kp2.undistorted.cast<double>();
      if (epipole && (x2 - *epipole).norm() < 10.0 * pyramid2.scale[kp2.octave]) continue;
      const double residual = line.head<2>().dot(x2) + line.z();
      if (residual * residual > options_.chi2_epipolar * pyramid2.sigma2[kp2.octave] * line_norm2) continue;
      const int distance = hammingDistance(f1.descriptors.ptr<std::uint8_t>(int(i)),
                                           f2.descriptors.ptr<std::uint8_t>(int(j)), descriptor_bytes);
      if (distance < best) {
        second = best;
        second_octave = best_octave;
        best = distance;
        best_octave = kp2.octave;
        best_feature = j;
      } else if (distance < second) {
        second = distance;
        second_octave = kp2.octave;
      }
    }
    if (best > max_descriptor_distance) continue;
    // As in the projection matcher: the same corner detected at two octaves is not an ambiguity.
    if (best_octave == second_octave && best > options_.ratio * second) continue;
    Claim& claim = claims[best_feature];
    if (best >= claim.distance) continue;
    claim = Claim{best, static_cast<FeatureIndex>(i), -1};
    if (kp1.angle_deg >= 0 && f2.keypoints[best_feature].angle_deg >= 0)
      claim.rotation_bin = rotationBin(kp1.angle_deg, f2.keypoints[best_feature].angle_deg);
  }

  // Rotation consistency: between two views the true matches share one in-plane rotation; keep the three
  // most populated bins of angle differences (neighbouring bins catch the spread), dropping weak ones.
  std::array<bool, kRotationBins> keep_bin;
  keep_bin.fill(true);
  if (options_.check_orientation) {
    std::array<int, kRotationBins> histogram{};
    int with_angle = 0;
    for (const Claim& c : claims)
      if (c.distance != kNoDistance && c.rotation_bin >= 0) {
        ++histogram[c.rotation_bin];
        ++with_angle;
      }
    if (with_angle > 0) {
      std::array<int, kRotationBins> order;
      for (int b = 0; b < kRotationBins; ++b)
        order[b] = b;
      std::partial_sort(order.begin(), order.begin() + 3, order.end(),
                        [&](int x, int y) { return histogram[x] > histogram[y]; });
      keep_bin.fill(false);
      const int top = histogram[order[0]];
      for (int k = 0; k < 3; ++k)
        if (histogram[order[k]] > 0 && (k == 0 || histogram[order[k]] >= 0.1 * top))
          keep_bin[order[k]] = true;
    }
  }

  for (std::size_t j = 0; j < claims.size(); ++j) {
    const Claim& c = claims[j];
    if (c.distance == kNoDistance) continue;
    if (c.rotation_bin >= 0 && !keep_bin[c.rotation_bin]) continue;
    out.items.push_back(
        C1FeatureFeature{c.query, static_cast<FeatureIndex>(j), static_cast<float>(c.distance)});
  }
  std::sort(out.items.begin(), out.items.end(),
            [](const C1FeatureFeature& x, const C1FeatureFeature& y) { return x.query < y.query; });
  return out;
}

std::string EpipolarMatcher::descriptorRefusal(const DescriptorKind& kind) const {
  return binaryDescriptorRefusal("epipolar_matcher", kind);
}

void EpipolarMatcher::registerWith(ComponentRegistry& registry) {
  registry.add<CComponent<EpipolarMatchInput, C1FeatureFeature>, EpipolarMatcher>(
      "epipolar_matcher", "C1: matches landmark-less features of two keyframes along epipolar lines");
}

}  // namespace modslam
