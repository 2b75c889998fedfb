#include "components/loop_closing/rigid_loop_verifier.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <random>
#include <stdexcept>
#include <unordered_set>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <ceres/ceres.h>

#include "components/features/descriptor_matching.hpp"
#include "components/optimisation/input_checks.hpp"
#include "components/optimisation/left_se3_manifold.hpp"
#include "components/optimisation/stereo_reprojection.hpp"
#include "core/composition/component_registry.hpp"

namespace modslam {

namespace {

constexpr int kPoseAmbientSize = LeftSe3Manifold::kAmbientSize;
constexpr int kPoseTangentSize = LeftSe3Manifold::kTangentSize;
constexpr double kRansacConfidence = 0.99;
// Reseeded for every candidate, so a verdict depends only on the candidate, not on earlier calls.
constexpr std::uint32_t kRansacSeed = 20240601;
// ORB-SLAM2's loop optimisation: a short robust pass, then a longer one over the inliers.
constexpr int kRobustIterations = 5;
constexpr int kPlainIterations = 10;

using Intrinsics = ReprojectionIntrinsics;

// A matched landmark pair, each side in its own keyframe's camera frame, with the feature observing it there.
struct LandmarkPair {
  C1FeatureFeature features;  // query: the current keyframe's feature, train: the candidate's
  Eigen::Vector3d p_current;
  Eigen::Vector3d p_candidate;
  ReprojectionObservation in_current;  // the current keyframe's keypoint (u, v), whitened by its octave
  ReprojectionObservation in_candidate;
};

using PairJacobian = Eigen::Matrix<double, 4, kPoseTangentSize, Eigen::RowMajor>;

// Whitened reprojection residuals of a pair under T = T_current_candidate: rows 0-1 the candidate's point
// mapped into the current image, rows 2-3 the current point mapped into the candidate image. The Jacobian is
// with respect to the left perturbation T <- exp(xi) * T of LeftSe3Manifold: the first point moves by
// rho + phi x p, the second, mapped by T^-1 exp(-xi), by -R^T rho + R^T [c]x phi. Returns whether both points
// are in front of their cameras.
bool twoWayResidual(const LandmarkPair& m, const Intrinsics& k, const SE3& T, double* r, PairJacobian* j) {
  const Eigen::Vector3d p = T * m.p_candidate;
  const Eigen::Vector3d q = T.inverse() * m.p_current;
  Eigen::Matrix3d g_current, g_candidate;
  const bool current_in_front = reprojectionResidual(m.in_current, k, p, r, j ? &g_current : nullptr);
  const bool candidate_in_front =
      reprojectionResidual(m.in_candidate, k, q, r + 2, j ? &g_candidate : nullptr);
  if (j) {
    const Eigen::Matrix3d r_transposed = T.rotationMatrix().transpose();
    for (int row = 0; row < 2; ++row) {
      j->row(row).head<3>() = g_current.row(row);
      j->row(row).tail<3>() = p.cross(g_current.row(row).transpose()).transpose();
      const Eigen::RowVector3d g_rotated = g_candidate.row(row) * r_transposed;
      j->row(2 + row).head<3>() = -g_rotated;
      j->row(2 + row).tail<3>() = g_rotated * skew(m.p_current);
    }
  }
  return current_in_front && candidate_in_front;
}

// Whether a pair agrees with T in both images.
bool isInlier(const LandmarkPair& m, const Intrinsics& k, const SE3& T, double chi2) {
  double r[4];
  if (!twoWayResidual(m, k, T, r, nullptr)) return false;
  return r[0] * r[0] + r[1] * r[1] <= chi2 && r[2] * r[2] + r[3] * r[3] <= chi2;
}

class TwoWayReprojectionCost final : public ceres::SizedCostFunction<4, kPoseAmbientSize> {
 public:
  TwoWayReprojectionCost(const LandmarkPair* pair, const Intrinsics* intrinsics)
      : pair_(pair), intrinsics_(intrinsics) {}

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const SE3 T = LeftSe3Manifold::fromArray(parameters[0]);
    if (!jacobians || !jacobians[0]) {
      twoWayResidual(*pair_, *intrinsics_, T, residuals, nullptr);
      return true;
    }
    PairJacobian j;
    twoWayResidual(*pair_, *intrinsics_, T, residuals, &j);
    Eigen::Map<Eigen::Matrix<double, 4, kPoseAmbientSize, Eigen::RowMajor>> out(jacobians[0]);
    out.leftCols<kPoseTangentSize>() = j;
    out.rightCols<1>().setZero();
    return true;
  }

 private:
  const LandmarkPair* pair_;
  const Intrinsics* intrinsics_;
};

double inverseSigma(const FeatureSet& features, FeatureIndex f) {
  const int octave = features.keypoints[f].octave;
  const auto& sigma2 = features.pyramid.sigma2;
  return octave >= 0 && static_cast<std::size_t>(octave) < sigma2.size() ? 1.0 / std::sqrt(sigma2[octave])
                                                                         : 1.0;
}

// The features of a keyframe that observe a landmark present in the map.
std::vector<FeatureIndex> featuresWithLandmarks(const Keyframe& keyframe, const KeyframeMap& map) {
  std::vector<FeatureIndex> out;
  const auto& landmarks = *keyframe.landmarks;
  for (FeatureIndex f = 0; f < landmarks.size(); ++f)
    if (landmarks[f].valid() && map.points.contains(landmarks[f])) out.push_back(f);
  return out;
}

LandmarkPair landmarkPair(const C1FeatureFeature& match, const Keyframe& current, const Keyframe& candidate,
                          const KeyframeMap& map) {
  const FeatureSet& current_features = *current.sample.features;
  const FeatureSet& candidate_features = *candidate.sample.features;
  LandmarkPair pair;
  pair.features = match;
  pair.p_current = current.sample.T_world_camera.inverse() *
                   map.points.find((*current.landmarks)[match.query])->landmark.position_world;
  pair.p_candidate = candidate.sample.T_world_camera.inverse() *
                     map.points.find((*candidate.landmarks)[match.train])->landmark.position_world;
  pair.in_current.observed.head<2>() = current_features.keypoints[match.query].undistorted.cast<double>();
  pair.in_current.sqrt_information = inverseSigma(current_features, match.query);
  pair.in_candidate.observed.head<2>() = candidate_features.keypoints[match.train].undistorted.cast<double>();
  pair.in_candidate.sqrt_information = inverseSigma(candidate_features, match.train);
  return pair;
}

bool isFinite(const LandmarkPair& pair) {
  return pair.p_current.allFinite() && pair.p_candidate.allFinite() &&
         pair.in_current.observed.head<2>().allFinite() && pair.in_candidate.observed.head<2>().allFinite() &&
         std::isfinite(pair.in_current.sqrt_information) && std::isfinite(pair.in_candidate.sqrt_information);
}

std::size_t countInliers(const std::vector<LandmarkPair>& pairs, const Intrinsics& k, const SE3& T,
                         double chi2) {
  return static_cast<std::size_t>(std::count_if(
      pairs.begin(), pairs.end(), [&](const LandmarkPair& m) { return isInlier(m, k, T, chi2); }));
}

// RANSAC over minimal sets of three pairs, closed-form rigid alignment (Umeyama without scale) of the
// candidate-side points onto the current-side ones. Returns the best transform and its inlier count.
std::pair<SE3, std::size_t> ransac(const std::vector<LandmarkPair>& pairs, const Intrinsics& k,
                                   const RigidLoopVerifier::Options& options) {
  std::mt19937 rng(kRansacSeed);
  std::uniform_int_distribution<std::size_t> pick(0, pairs.size() - 1);
  SE3 best;
  std::size_t best_inliers = 0;
  int iterations = options.ransac_iterations;
  for (int it = 0; it < iterations; ++it) {
    std::size_t sample[3] = {pick(rng), 0, 0};
    do
      sample[1] = pick(rng);
    while (sample[1] == sample[0]);
    do
      sample[2] = pick(rng);
    while (sample[2] == sample[0] || sample[2] == sample[1]);
    Eigen::Matrix3d from, to;
    for (int i = 0; i < 3; ++i) {
      from.col(i) = pairs[sample[i]].p_candidate;
      to.col(i) = pairs[sample[i]].p_current;
    }
    const Eigen::Matrix4d aligned = Eigen::umeyama(from, to, false);
    const SE3 T(Eigen::Matrix3d(aligned.topLeftCorner<3, 3>()), aligned.topRightCorner<3, 1>());
    const std::size_t inliers = countInliers(pairs, k, T, options.chi2);
    if (inliers <= best_inliers) continue;
    best = T;
    best_inliers = inliers;
    // Iterations for a 99% chance of one all-inlier sample at the inlier ratio seen so far.
    const double all_inliers = std::pow(double(inliers) / double(pairs.size()), 3.0);
    if (all_inliers >= 1.0) break;
    const double needed = std::ceil(std::log(1.0 - kRansacConfidence) / std::log(1.0 - all_inliers));
    if (needed < iterations) iterations = static_cast<int>(needed);
  }
  return {best, best_inliers};
}

struct Refinement {
  SE3 T;
  std::vector<bool> inlier;
  std::size_t inliers = 0;
  Matrix6d information = Matrix6d::Zero();  // of the left perturbation of T, over the inliers
};

// Robust pass over every pair, outliers dropped, plain pass over the rest; the result's inliers are those
// agreeing with the final transform. Stops after the robust pass when fewer than min_inliers agree, and
// reports no inliers when Ceres fails.
Refinement refine(const std::vector<LandmarkPair>& pairs, const Intrinsics& k, const SE3& start, double chi2,
                  std::size_t min_inliers) {
  double pose[kPoseAmbientSize];
  LeftSe3Manifold::toArray(start, pose);
  LeftSe3Manifold manifold;
  Refinement out;
  out.inlier.assign(pairs.size(), true);
  const auto solve = [&](ceres::LossFunction* loss, int iterations) {
    ceres::Problem::Options problem_options;
    problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    problem.AddParameterBlock(pose, kPoseAmbientSize, &manifold);
    for (std::size_t i = 0; i < pairs.size(); ++i)
      if (out.inlier[i]) problem.AddResidualBlock(new TwoWayReprojectionCost(&pairs[i], &k), loss, pose);
    ceres::Solver::Options options;
    options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
    options.max_num_iterations = iterations;
    options.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    if (!summary.IsSolutionUsable()) {
      out.inliers = 0;
      return false;
    }
    out.T = LeftSe3Manifold::fromArray(pose);
    out.inliers = 0;
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      out.inlier[i] = isInlier(pairs[i], k, out.T, chi2);
      out.inliers += out.inlier[i];
    }
    return true;
  };
  // The problem owns the loss; the threshold doubles as the Huber delta, as in the other optimisers.
  if (!solve(new ceres::HuberLoss(std::sqrt(chi2)), kRobustIterations) || out.inliers < min_inliers ||
      !solve(nullptr, kPlainIterations))
    return out;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    if (!out.inlier[i]) continue;
    double r[4];
    PairJacobian j;
    twoWayResidual(pairs[i], k, out.T, r, &j);
    out.information.noalias() += j.transpose() * j;
  }
  return out;
}

using ConfigKeyPath = std::function<std::string(const std::string&)>;

RigidLoopVerifier::Options validated(const RigidLoopVerifier::Options& o, const ConfigKeyPath& key_path) {
  const auto fail = [&](const std::string& key, const std::string& expectation) {
    throw ConfigError(key_path(key) + ": must be " + expectation);
  };
  if (!(o.ratio > 0 && o.ratio <= 1)) fail("ratio", "a number in (0, 1]");
  if (!isDistanceFraction(o.max_descriptor_distance))
    fail("max_descriptor_distance", kDistanceFractionExpectation);
  // RANSAC draws three pairs and needs a fourth to tell a model from a coincidence.
  if (o.min_matches < 4) fail("min_matches", "an integer >= 4");
  if (o.ransac_iterations < 1) fail("ransac_iterations", "an integer >= 1");
  if (!(o.chi2 > 0)) fail("chi2", "a positive number");
  if (o.min_inliers < 4) fail("min_inliers", "an integer >= 4");
  if (o.covisible_neighbours < 0) fail("covisible_neighbours", "an integer >= 0");
  if (o.min_projected_matches < 1) fail("min_projected_matches", "an integer >= 1");
  return o;
}

RigidLoopVerifier::Options readOptions(Parameters& p) {
  RigidLoopVerifier::Options o;
  o.ratio = p.get<double>("ratio", o.ratio);
  o.max_descriptor_distance = p.get<double>("max_descriptor_distance", o.max_descriptor_distance);
  o.min_matches = p.get<int>("min_matches", o.min_matches);
  o.ransac_iterations = p.get<int>("ransac_iterations", o.ransac_iterations);
  o.chi2 = p.get<double>("chi2", o.chi2);
  o.min_inliers = p.get<int>("min_inliers", o.min_inliers);
  o.covisible_neighbours = p.get<int>("covisible_neighbours", o.covisible_neighbours);
  o.min_projected_matches = p.get<int>("min_projected_matches", o.min_projected_matches);
  return validated(o, [&](const std::string& key) { return p.keyPath(key); });
}

PoseOptimizer::Options refinerOptions(const RigidLoopVerifier::Options& options) {
  PoseOptimizer::Options refiner;
  refiner.min_inliers = options.min_projected_matches;
  return refiner;
}

LandmarkFuser::Options fuserOptions(const RigidLoopVerifier::Options& options) {
  LandmarkFuser::Options fuser;
  fuser.max_descriptor_distance = options.max_descriptor_distance;
  return fuser;
}

}  // namespace

RigidLoopVerifier::RigidLoopVerifier(Parameters& parameters) : RigidLoopVerifier(readOptions(parameters)) {}

RigidLoopVerifier::RigidLoopVerifier(const Options& options)
    : options_(validated(options, [](const std::string& key) { return "rigid_loop_verifier." + key; })),
      fuser_(fuserOptions(options_)),
      refiner_(refinerOptions(options_)) {}

std::string RigidLoopVerifier::descriptorRefusal(const DescriptorKind& kind) const {
  return binaryDescriptorRefusal("rigid_loop_verifier", kind);
}

void RigidLoopVerifier::registerWith(ComponentRegistry& registry) {
  registry.add<CComponent<LoopVerificationInput, C6SampleSample>, RigidLoopVerifier>(
      "rigid_loop_verifier",
      "C6 loop constraint: Hamming matching of landmark features, 3-D/3-D RANSAC, two-way reprojection "
      "refinement, guided projection search");
}

CorrespondenceSet<C6SampleSample> RigidLoopVerifier::match(const LoopVerificationInput& input) {
  last_rejection_.clear();
  last_matches_.clear();
  if (!input.map) throw std::invalid_argument("rigid_loop_verifier: no map given");
  const KeyframeMap& map = *input.map;
  const auto current = map.keyframe(input.current);
  if (!current)
    throw std::invalid_argument("rigid_loop_verifier: current keyframe " +
                                std::to_string(input.current.value) + " is not in the map");
  const FeatureSet& current_features = *current->sample.features;
  const Intrinsics k{input.camera.fx(), input.camera.fy(), input.camera.cx(), input.camera.cy(), input.bf};
  const std::vector<FeatureIndex> current_with_landmarks = featuresWithLandmarks(*current, map);

  CorrespondenceSet<C6SampleSample> out;
  const auto reject = [&](SampleId id, const std::string& reason) {
    last_rejection_ += "keyframe " + std::to_string(id.value) + ": " + reason + "\n";
  };
  if (const std::string problem = binaryDescriptorProblem(current_features); !problem.empty()) {
    for (const SampleId id : input.candidates)
      reject(id, "the current keyframe's " + problem);
    return out;
  }
  const int descriptor_bytes = current_features.descriptor_kind.bytes();
  const int max_descriptor_distance =
      distanceInBits(options_.max_descriptor_distance, current_features.descriptor_kind);
  for (const SampleId id : input.candidates) {
    const auto candidate = map.keyframe(id);
    if (!candidate || id == input.current) {
      reject(id, candidate ? "is the current keyframe" : "not in the map");
      continue;
    }
    const FeatureSet& candidate_features = *candidate->sample.features;
    if (const std::string problem = descriptorPairProblem(current_features, "the current keyframe",
                                                          candidate_features, "the candidate");
        !problem.empty()) {
      reject(id, problem);
      continue;
    }

    const std::vector<C1FeatureFeature> matches = matchNearestDescriptors(
        current_features.descriptors, current_with_landmarks, candidate_features.descriptors,
        featuresWithLandmarks(*candidate, map), descriptor_bytes, max_descriptor_distance, options_.ratio);
    const auto min_matches = static_cast<std::size_t>(options_.min_matches);
    if (matches.size() < min_matches) {
      reject(id,
             std::to_string(matches.size()) + " descriptor matches (< " + std::to_string(min_matches) + ")");
      continue;
    }
    // A pair with a non-finite landmark, keypoint or keyframe pose is left out: it would make every RANSAC
    // alignment drawing it and every evaluation of the refinement non-finite, so one bad landmark would
    // refuse the candidate.
    std::vector<LandmarkPair> pairs;
    pairs.reserve(matches.size());
    for (const C1FeatureFeature& m : matches)
      if (LandmarkPair pair = landmarkPair(m, *current, *candidate, map); isFinite(pair))
        pairs.push_back(pair);
    if (pairs.size() < min_matches) {
      reject(id, std::to_string(matches.size()) + " descriptor matches, " +
                     std::to_string(matches.size() - pairs.size()) + " of them with non-finite values (< " +
                     std::to_string(min_matches) + " left)");
      continue;
    }

    const auto [T_ransac, ransac_inliers] = ransac(pairs, k, options_);
    if (ransac_inliers < min_matches) {
      reject(id, std::to_string(matches.size()) + " descriptor matches, " + std::to_string(ransac_inliers) +
                     " RANSAC inliers (< " + std::to_string(min_matches) + ")");
      continue;
    }
    const auto min_inliers = static_cast<std::size_t>(options_.min_inliers);
    const Refinement refined = refine(pairs, k, T_ransac, options_.chi2, min_inliers);
    const std::size_t refined_inliers = refined.inliers;
    if (refined_inliers < min_inliers) {
      reject(id, std::to_string(ransac_inliers) + " RANSAC inliers, " + std::to_string(refined_inliers) +
                     " after refinement (< " + std::to_string(options_.min_inliers) + ")");
      continue;
    }
    const SE3& T_current_candidate = refined.T;

    // The guided search: the candidate's neighbourhood seen from where the constraint puts the current
    // camera.
    std::vector<SampleId> neighbourhood{id};
    for (const CovisibleKeyframe& c : candidate->covisible) {
      if (neighbourhood.size() > static_cast<std::size_t>(options_.covisible_neighbours)) break;
      if (c.id != input.current) neighbourhood.push_back(c.id);
    }
    std::unordered_set<LandmarkId> seen;
    std::vector<ProjectionCandidate> projected;
    for (const SampleId n : neighbourhood) {
      const Keyframe* keyframe = map.keyframes.find(n);
      if (!keyframe) continue;
      for (const LandmarkId l : *keyframe->landmarks) {
        if (!l.valid() || !seen.insert(l).second) continue;
        const MapPoint* point = map.points.find(l);
        if (point && !point->landmark.descriptor.empty())
          projected.push_back(projectionCandidate(point->landmark));
      }
    }
    const LandmarkFusionInput search{&current_features,
                                     nullptr,
                                     &input.camera,
                                     input.bf,
                                     candidate->sample.T_world_camera * T_current_candidate.inverse(),
                                     &projected};
    const CorrespondenceSet<C2FeatureLandmark> found = fuser_.match(search);
    if (found.size() < static_cast<std::size_t>(options_.min_projected_matches)) {
      reject(id, std::to_string(refined_inliers) + " inliers after refinement, " +
                     std::to_string(found.size()) + " guided-search matches (< " +
                     std::to_string(options_.min_projected_matches) + ")");
      continue;
    }

    // The guided matches are several times the descriptor matches: the constraint is re-estimated from all
    // of them (reprojection and disparity of the current keyframe's features, the loop side's landmarks),
    // as the final pose of a relocalised frame is.
    PoseOptimizationInput final_fit;
    final_fit.features = &current_features;
    final_fit.matches = &found;
    final_fit.camera = input.camera;
    final_fit.bf = input.bf;
    final_fit.initial_T_world_camera = search.T_world_camera;
    for (const C2FeatureLandmark& m : found)
      final_fit.landmark_positions.push_back(map.points.find(m.landmark)->landmark.position_world);
    const SamplePoseEstimate fitted = refiner_.estimate(final_fit);
    if (!fitted.valid) {
      reject(id, std::to_string(found.size()) +
                     " guided-search matches, final fit failed: " + fitted.failure_reason);
      continue;
    }
    const SE3 T_final = fitted.T_world_camera.pose.inverse() * candidate->sample.T_world_camera;
    for (std::size_t i = 0; i < found.size(); ++i) {
      if (!fitted.inlier_mask[i]) continue;
      const C2FeatureLandmark& m = found.items[i];
      const LandmarkId own = (*current->landmarks)[m.feature];
      if (own.valid() && own != m.landmark) last_matches_.push_back({m.landmark, own});
    }
    C6SampleSample constraint;
    constraint.from = input.current;
    constraint.to = id;
    constraint.kind = C6SampleSample::Kind::kLoopConstraint;
    constraint.weight = static_cast<double>(fitted.inliers);
    constraint.T_from_to = T_final;
    // The fit's covariance is of a right perturbation of T_world_current; T_from_to = T_world_current^-1 *
    // T_world_candidate then moves by the right perturbation -Ad(T_from_to^-1) delta.
    if (fitted.T_world_camera.covariance_known) {
      const Matrix6d adjoint = T_final.inverse().adjoint();
      constraint.covariance = adjoint * fitted.T_world_camera.covariance * adjoint.transpose();
    }
    out.items.push_back(std::move(constraint));
    return out;
  }
  return out;
}

}  // namespace modslam
