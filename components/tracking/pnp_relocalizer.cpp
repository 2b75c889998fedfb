#include "components/tracking/pnp_relocalizer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <numeric>
#include <string>
#include <tuple>

#include <opencv2/calib3d.hpp>

#include "components/features/descriptor_matching.hpp"
#include "core/composition/component_registry.hpp"

namespace modslam {

namespace {

// RANSAC settings: 4 px is a generous bound at fine octaves and still separates random matches; the iteration
// cap only binds at inlier ratios below ~30%, since OpenCV lowers it adaptively as inliers are found.
constexpr float kPnpReprojectionErrorPx = 4.0f;
constexpr double kPnpConfidence = 0.99;
constexpr int kPnpMaxIterations = 1000;

// How far one candidate got, for the failure reason when none succeeds.
struct CandidateOutcome {
  SampleId id;
  std::size_t matches = 0;
  std::size_t pnp_inliers = 0;
  std::size_t refined_inliers = 0;
  std::string problem;

  auto progress() const { return std::tie(refined_inliers, pnp_inliers, matches); }
  std::string describe() const {
    std::string text = "keyframe " + (id.valid() ? std::to_string(id.value) : std::string("?")) + ": ";
    if (!problem.empty()) return text + problem;
    return text + std::to_string(matches) + " descriptor matches, " + std::to_string(pnp_inliers) +
           " PnP inliers, " + std::to_string(refined_inliers) + " inliers after refinement";
  }
};

using ConfigKeyPath = std::function<std::string(const std::string&)>;

PnpRelocalizer::Options validated(const PnpRelocalizer::Options& o, const ConfigKeyPath& key_path) {
  const auto fail = [&](const std::string& key, const std::string& expectation) {
    throw ConfigError(key_path(key) + ": must be " + expectation);
  };
  if (o.max_candidates < 1) fail("max_candidates", "an integer >= 1");
  if (!(o.ratio > 0 && o.ratio <= 1)) fail("ratio", "a number in (0, 1]");
  if (!isDistanceFraction(o.max_descriptor_distance))
    fail("max_descriptor_distance", kDistanceFractionExpectation);
  // EPnP inside RANSAC draws five points.
  if (o.min_pnp_inliers < 5) fail("min_pnp_inliers", "an integer >= 5");
  if (o.min_final_inliers < 3) fail("min_final_inliers", "an integer >= 3");
  if (!(o.pnp_inlier_ratio >= 0 && o.pnp_inlier_ratio <= 1)) fail("pnp_inlier_ratio", "a number in [0, 1]");
  if (!(o.final_inlier_ratio >= 0 && o.final_inlier_ratio <= 1))
    fail("final_inlier_ratio", "a number in [0, 1]");
  return o;
}

PnpRelocalizer::Options readOptions(Parameters& p) {
  PnpRelocalizer::Options o;
  o.max_candidates = p.get<int>("max_candidates", o.max_candidates);
  o.ratio = p.get<double>("ratio", o.ratio);
  o.max_descriptor_distance = p.get<double>("max_descriptor_distance", o.max_descriptor_distance);
  o.min_pnp_inliers = p.get<int>("min_pnp_inliers", o.min_pnp_inliers);
  o.min_final_inliers = p.get<int>("min_final_inliers", o.min_final_inliers);
  o.pnp_inlier_ratio = p.get<double>("pnp_inlier_ratio", o.pnp_inlier_ratio);
  o.final_inlier_ratio = p.get<double>("final_inlier_ratio", o.final_inlier_ratio);
  return validated(o, [&](const std::string& key) { return p.keyPath(key); });
}

PoseOptimizer::Options refinerOptions(const PnpRelocalizer::Options& options) {
  PoseOptimizer::Options refiner;
  refiner.min_inliers = options.min_final_inliers;
  return refiner;
}

SamplePoseEstimate failure(std::string reason) {
  SamplePoseEstimate result;
  result.failure_reason = std::move(reason);
  return result;
}

}  // namespace

PnpRelocalizer::PnpRelocalizer(Parameters& parameters) : PnpRelocalizer(readOptions(parameters)) {}

PnpRelocalizer::PnpRelocalizer(const Options& options)
    : options_(validated(options, [](const std::string& key) { return "pnp_relocalizer." + key; })),
      refiner_(refinerOptions(options_)) {}

void PnpRelocalizer::registerWith(ComponentRegistry& registry) {
  registry.add<XComponent<RelocalizationInput>, PnpRelocalizer>(
      "pnp_relocalizer",
      "relocalisation: Hamming matching to candidate keyframes, EPnP RANSAC, robust refinement");
}

std::string PnpRelocalizer::descriptorRefusal(const DescriptorKind& kind) const {
  return binaryDescriptorRefusal("pnp_relocalizer", kind);
}

SamplePoseEstimate PnpRelocalizer::estimate(const RelocalizationInput& input) {
  if (!input.frame) return failure("no frame features given");
  const FeatureSet& frame = *input.frame;
  if (const std::string problem = binaryDescriptorProblem(frame); !problem.empty())
    return failure("frame " + problem);
  const int descriptor_bytes = frame.descriptor_kind.bytes();
  const int max_descriptor_distance = distanceInBits(options_.max_descriptor_distance, frame.descriptor_kind);
  if (input.candidates.empty()) return failure("no relocalisation candidates");

  const cv::Matx33d intrinsics(input.camera.fx(), 0, input.camera.cx(), 0, input.camera.fy(),
                               input.camera.cy(), 0, 0, 1);
  const std::size_t tried =
      std::min(input.candidates.size(), static_cast<std::size_t>(options_.max_candidates));
  const auto share = [&](double ratio, int floor) {
    return std::max<std::size_t>(
        static_cast<std::size_t>(floor),
        static_cast<std::size_t>(std::ceil(ratio * static_cast<double>(frame.size()))));
  };
  const std::size_t needed_pnp = share(options_.pnp_inlier_ratio, options_.min_pnp_inliers);
  const std::size_t needed_final = share(options_.final_inlier_ratio, options_.min_final_inliers);
  CandidateOutcome best;
  bool have_best = false;
  std::vector<FeatureIndex> all_frame_features(frame.size());
  std::iota(all_frame_features.begin(), all_frame_features.end(), FeatureIndex(0));
  for (std::size_t c = 0; c < tried; ++c) {
    const RelocalizationCandidate& candidate = input.candidates[c];
    CandidateOutcome outcome;
    outcome.id = candidate.id;
    const auto consider = [&] {
      if (!have_best || outcome.progress() > best.progress()) best = outcome;
      have_best = true;
    };
    if (!candidate.features || candidate.landmark_world.size() != candidate.features->size()) {
      outcome.problem = "malformed candidate (needs features and one landmark entry per feature)";
      consider();
      continue;
    }
    if (const std::string problem =
            descriptorPairProblem(frame, "the frame", *candidate.features, "the keyframe");
        !problem.empty()) {
      outcome.problem = problem;
      consider();
      continue;
    }

    std::vector<FeatureIndex> with_landmark;
    for (FeatureIndex k = 0; k < candidate.features->size(); ++k)
      if (candidate.landmark_world[k]) with_landmark.push_back(k);
    const std::vector<C1FeatureFeature> matches =
        matchNearestDescriptors(frame.descriptors, all_frame_features, candidate.features->descriptors,
                                with_landmark, descriptor_bytes, max_descriptor_distance, options_.ratio);
    outcome.matches = matches.size();
    // Neither PnP nor the final test can pass with fewer matches than they need inliers.
    if (matches.size() < std::max(needed_pnp, needed_final)) {
      consider();
      continue;
    }

    std::vector<cv::Point3d> object_points;
    std::vector<cv::Point2d> image_points;
    object_points.reserve(matches.size());
    image_points.reserve(matches.size());
    for (const C1FeatureFeature& m : matches) {
      const Eigen::Vector3d& p = *candidate.landmark_world[m.train];
      const Eigen::Vector2f& pixel = frame.keypoints[m.query].undistorted;
      object_points.emplace_back(p.x(), p.y(), p.z());
      image_points.emplace_back(pixel.x(), pixel.y());
    }
    cv::Vec3d rvec, tvec;
    std::vector<int> pnp_inliers;
    const bool solved = cv::solvePnPRansac(object_points, image_points, intrinsics, cv::noArray(), rvec, tvec,
                                           false, kPnpMaxIterations, kPnpReprojectionErrorPx, kPnpConfidence,
                                           pnp_inliers, cv::SOLVEPNP_EPNP);
    outcome.pnp_inliers = solved ? pnp_inliers.size() : 0;
    if (outcome.pnp_inliers < needed_pnp) {
      consider();
      continue;
    }

    cv::Matx33d rotation;
    cv::Rodrigues(rvec, rotation);
    Eigen::Matrix3d R_camera_world;
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 3; ++col)
        R_camera_world(r, col) = rotation(r, col);
    const SE3 T_camera_world(R_camera_world, Eigen::Vector3d(tvec[0], tvec[1], tvec[2]));

    // Refine over every descriptor match, not only RANSAC's: the octave-aware chi-square test can take back
    // coarse-octave matches that the flat pixel threshold rejected. Landmark ids are not needed by the
    // optimiser (it reads feature indices and positions), so the C2 items leave them unset.
    CorrespondenceSet<C2FeatureLandmark> c2;
    std::vector<Eigen::Vector3d> positions;
    c2.items.reserve(matches.size());
    positions.reserve(matches.size());
    for (const C1FeatureFeature& m : matches) {
      c2.items.push_back({m.query, LandmarkId(), m.descriptor_distance});
      positions.push_back(*candidate.landmark_world[m.train]);
    }
    SamplePoseEstimate refined =
        refiner_.estimate(PoseOptimizationInput{&frame, &c2, std::move(positions), input.camera, input.bf,
                                                T_camera_world.inverse(), input.max_stereo_depth});
    outcome.refined_inliers = refined.inliers;
    if (!refined.valid || refined.inliers < needed_final) {
      consider();
      continue;
    }

    // Re-index the mask from "per match" to "per frame feature": the relocaliser's input has no match list.
    std::vector<bool> per_feature(frame.size(), false);
    for (std::size_t i = 0; i < matches.size(); ++i)
      per_feature[matches[i].query] = refined.inlier_mask[i];
    refined.inlier_mask = std::move(per_feature);
    return refined;
  }
  return failure("no candidate gave a pose (" + std::to_string(tried) + " tried, " +
                 std::to_string(needed_pnp) + " PnP and " + std::to_string(needed_final) +
                 " refined inliers needed; best " + best.describe() + ")");
}

}  // namespace modslam
