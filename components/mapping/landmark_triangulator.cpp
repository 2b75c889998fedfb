#include "components/mapping/landmark_triangulator.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/Dense>

namespace modslam {

namespace {

LandmarkTriangulator::Options readOptions(Parameters& p) {
  const LandmarkTriangulator::Options defaults;
  return LandmarkTriangulator::Options{
      p.get<double>("min_parallax_cos", defaults.min_parallax_cos),
      p.get<double>("chi2_mono", defaults.chi2_mono),
      p.get<double>("chi2_stereo", defaults.chi2_stereo),
      p.get<double>("scale_consistency", defaults.scale_consistency),
  };
}

// One keyframe's view of a match: its camera, the feature's pixel, and its depth when it has a usable one.
struct View {
  SE3 T_camera_world;
  Eigen::Vector3d centre;
  Eigen::Vector2d pixel;
  Eigen::Vector3d ray_world;  // viewing ray through the pixel (not normalised)
  int octave = 0;
  float sigma2 = 1;
  float scale = 1;
  double right_u = -1;  // < 0 when the feature has no right-image coordinate
  double depth = 0;     // > 0 only with right_u and bf, i.e. a depth the stereo residual can check
};

View makeView(const FeatureSet& features, FeatureIndex index, const SE3& T_world_camera,
              const Eigen::Matrix3d& K_inv, double bf) {
  if (index >= features.size())
    throw std::invalid_argument("landmark_triangulator: match index out of range");
  const Keypoint& kp = features.keypoints[index];
  View v;
  v.T_camera_world = T_world_camera.inverse();
  v.centre = T_world_camera.translation();
  v.pixel = kp.undistorted.cast<double>();
  v.ray_world = T_world_camera.rotationMatrix() * (K_inv * v.pixel.homogeneous());
  v.octave = std::clamp(kp.octave, 0, features.pyramid.levels - 1);
  v.sigma2 = features.pyramid.sigma2[v.octave];
  v.scale = features.pyramid.scale[v.octave];
  if (bf > 0 && index < features.right_u.size() && features.right_u[index] >= 0) {
    v.right_u = features.right_u[index];
    if (features.hasDepth(index)) v.depth = features.depth[index];
  }
  return v;
}

// Linear (DLT) triangulation on normalised image coordinates; false when the solution is at infinity.
bool triangulateLinear(const View& a, const View& b, const Eigen::Matrix3d& K_inv, Eigen::Vector3d& point) {
  Eigen::Matrix4d A;
  int row = 0;
  for (const View* v : {&a, &b}) {
    const Eigen::Matrix<double, 3, 4> P = v->T_camera_world.matrix3x4();
    const Eigen::Vector3d x = K_inv * v->pixel.homogeneous();
    A.row(row++) = x.x() * P.row(2) - P.row(0);
    A.row(row++) = x.y() * P.row(2) - P.row(1);
  }
  const Eigen::JacobiSVD<Eigen::Matrix4d> svd(A, Eigen::ComputeFullV);
  const Eigen::Vector4d h = svd.matrixV().col(3);
  if (std::abs(h(3)) < 1e-12) return false;
  point = h.head<3>() / h(3);
  return point.allFinite();
}

}  // namespace

LandmarkTriangulator::LandmarkTriangulator(const Options& options)
    : LandmarkTriangulator(options, [](const std::string& key) { return "landmark_triangulator." + key; }) {}

LandmarkTriangulator::LandmarkTriangulator(Parameters& parameters)
    : LandmarkTriangulator(readOptions(parameters),
                           [&parameters](const std::string& key) { return parameters.keyPath(key); }) {}

LandmarkTriangulator::LandmarkTriangulator(const Options& options,
                                           const std::function<std::string(const std::string&)>& key_path)
    : options_(options) {
  const auto require = [&](bool ok, const std::string& key, const std::string& expectation) {
    if (!ok) throw ConfigError(key_path(key) + ": must be " + expectation);
  };
  require(options_.min_parallax_cos > 0 && options_.min_parallax_cos <= 1, "min_parallax_cos", "in (0, 1]");
  require(options_.chi2_mono > 0, "chi2_mono", "positive");
  require(options_.chi2_stereo > 0, "chi2_stereo", "positive");
  // Below 1 even a point seen at the same octave from the same distance would fail.
  require(options_.scale_consistency >= 1, "scale_consistency", ">= 1");
}

LandmarkEstimates LandmarkTriangulator::estimate(const TriangulationInput& input) {
  return triangulate(input).estimates;
}

LandmarkTriangulator::Triangulation LandmarkTriangulator::triangulate(const TriangulationInput& in) const {
  if (!in.features1 || !in.features2 || !in.camera || !in.matches)
    throw std::invalid_argument(
        "landmark_triangulator: features1, features2, camera and matches are required");
  const PinholeCamera& camera = *in.camera;
  const Eigen::Matrix3d K_inv = camera.intrinsicMatrix().inverse();
  const double baseline = in.bf / camera.fx();
  // The octave ratio of one physical point may differ from its distance ratio by about one pyramid level.
  const double ratio_factor = options_.scale_consistency * in.features1->pyramid.scale_factor;

  Triangulation result;
  result.outcomes.reserve(in.matches->size());
  for (const C1FeatureFeature& m : *in.matches) {
    const View v1 = makeView(*in.features1, m.query, in.T_world_camera1, K_inv, in.bf);
    const View v2 = makeView(*in.features2, m.train, in.T_world_camera2, K_inv, in.bf);

    const double cos_rays = v1.ray_world.dot(v2.ray_world) / (v1.ray_world.norm() * v2.ray_world.norm());
    // The angle a feature's own stereo baseline sees the point under; above any ray cosine when absent.
    const auto stereoCos = [&](const View& v) {
      return v.depth > 0 ? std::cos(2 * std::atan2(baseline / 2, v.depth)) : cos_rays + 1;
    };
    const double cos_stereo1 = stereoCos(v1), cos_stereo2 = stereoCos(v2);
    const bool stereo1 = v1.depth > 0, stereo2 = v2.depth > 0;

    Eigen::Vector3d point;
    Outcome outcome = Outcome::kAccepted;
    if (cos_rays < std::min(cos_stereo1, cos_stereo2) && cos_rays > 0 &&
        (stereo1 || stereo2 || cos_rays < options_.min_parallax_cos)) {
      if (!triangulateLinear(v1, v2, K_inv, point)) outcome = Outcome::kDegenerate;
    } else if (stereo1 && cos_stereo1 <= cos_stereo2) {
      point = v1.T_camera_world.inverse() * camera.unproject(v1.pixel, v1.depth);
    } else if (stereo2 && cos_stereo2 < cos_stereo1) {
      point = v2.T_camera_world.inverse() * camera.unproject(v2.pixel, v2.depth);
    } else {
      outcome = Outcome::kNoParallax;
    }

    const auto reprojects = [&](const View& v, const Eigen::Vector3d& p_camera) {
      const double inv_z = 1.0 / p_camera.z();
      const double u = camera.fx() * p_camera.x() * inv_z + camera.cx();
      const double w = camera.fy() * p_camera.y() * inv_z + camera.cy();
      double error2 = (u - v.pixel.x()) * (u - v.pixel.x()) + (w - v.pixel.y()) * (w - v.pixel.y());
      if (v.right_u < 0) return error2 <= options_.chi2_mono * v.sigma2;
      const double u_right = u - in.bf * inv_z;
      error2 += (u_right - v.right_u) * (u_right - v.right_u);
      return error2 <= options_.chi2_stereo * v.sigma2;
    };
    if (outcome == Outcome::kAccepted) {
      const Eigen::Vector3d p1 = v1.T_camera_world * point, p2 = v2.T_camera_world * point;
      if (p1.z() <= 0 || p2.z() <= 0) {
        outcome = Outcome::kBehindCamera;
      } else if (!reprojects(v1, p1) || !reprojects(v2, p2)) {
        outcome = Outcome::kReprojection;
      } else {
        const double ratio_distance = (point - v2.centre).norm() / (point - v1.centre).norm();
        const double ratio_octave = double(v1.scale) / v2.scale;
        if (ratio_distance * ratio_factor < ratio_octave || ratio_distance > ratio_octave * ratio_factor)
          outcome = Outcome::kScale;
      }
    }
    result.outcomes.push_back(outcome);
    if (outcome != Outcome::kAccepted) continue;
    result.estimates.landmarks.push_back(LandmarkEstimate{m.query, point});
    result.pairs.push_back(m);
  }
  return result;
}

void LandmarkTriangulator::registerWith(ComponentRegistry& registry) {
  registry.add<XComponent<TriangulationInput, LandmarkEstimates>, LandmarkTriangulator>(
      "landmark_triangulator",
      "X: new landmarks from C1 matches of two keyframes (parallax, DLT, reprojection, scale checks)");
}

}  // namespace modslam
