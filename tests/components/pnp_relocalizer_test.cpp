#include "components/tracking/pnp_relocalizer.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include <gtest/gtest.h>

#include "components/features/orb_descriptor.hpp"
#include "core/composition/component_registry.hpp"
#include "tests/support/wide_descriptors.hpp"

namespace modslam {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kFocal = 525.0;
constexpr double kNoisePx = 1.0;  // keypoint noise at octave 0, scaled by the octave's scale

cv::Mat randomDescriptors(int rows, std::mt19937& rng) {
  cv::Mat descriptors(rows, 32, CV_8UC1);
  std::uniform_int_distribution<int> byte(0, 255);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < 32; ++c)
      descriptors.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(byte(rng));
  return descriptors;
}

void flipRandomBits(cv::Mat row, int bits, std::mt19937& rng) {
  std::uniform_int_distribution<int> bit(0, 255);
  for (int i = 0; i < bits; ++i) {
    const int b = bit(rng);
    row.at<std::uint8_t>(0, b / 8) ^= static_cast<std::uint8_t>(1u << (b % 8));
  }
}

// A keyframe with landmarks (and some features without), and a lost frame seeing most of those landmarks
// from another pose, with distractor features mixed in and the feature order shuffled.
struct RelocScene {
  PinholeCamera camera{640, 480, kFocal, kFocal, 319.5, 239.5};
  double bf = 0.08 * kFocal;
  SE3 T_world_frame;
  FeatureSet keyframe;
  std::vector<std::optional<Eigen::Vector3d>> keyframe_landmarks;
  FeatureSet frame;
  std::vector<bool> frame_is_true_match;

  RelocalizationCandidate candidate(std::uint64_t id) const {
    return {SampleId(id), &keyframe, keyframe_landmarks};
  }
  RelocalizationInput input(std::vector<RelocalizationCandidate> candidates) const {
    return RelocalizationInput{&frame, std::move(candidates), camera, bf};
  }
};

struct RelocSpec {
  unsigned seed = 1;
  int landmarks = 400;
  int distractors = 200;
  double displaced_ratio = 0;  // true descriptor matches whose keypoint is moved to a random pixel
};

RelocScene makeRelocScene(const RelocSpec& spec) {
  RelocScene scene;
  std::mt19937 rng(spec.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_int_distribution<int> octave(0, 7);
  std::uniform_int_distribution<int> flipped_bits(0, 12);
  const ScalePyramid pyramid = ScalePyramid::make(8, 1.2f);

  const SE3 T_world_keyframe(so3Exp(Eigen::Vector3d(0.05, 0.2, -0.02)), Eigen::Vector3d(0.3, 0.1, -0.2));
  scene.T_world_frame =
      T_world_keyframe * SE3(so3Exp(Eigen::Vector3d(0.02, -0.15, 0.03)), Eigen::Vector3d(0.25, -0.05, 0.1));

  const int keyframe_features = spec.landmarks + 100;  // the last 100 have no landmark
  scene.keyframe.descriptor_kind = kOrbDescriptorKind;
  scene.keyframe.pyramid = pyramid;
  scene.keyframe.descriptors = randomDescriptors(keyframe_features, rng);
  std::vector<Eigen::Vector3d> world_points;
  for (int i = 0; i < keyframe_features; ++i) {
    Keypoint kp;
    kp.octave = octave(rng);
    kp.undistorted = kp.raw = Eigen::Vector2f(10 + unit(rng) * 620, 10 + unit(rng) * 460);
    scene.keyframe.keypoints.push_back(kp);
    if (i >= spec.landmarks) {
      scene.keyframe_landmarks.push_back(std::nullopt);
      continue;
    }
    const Eigen::Vector3d p_world =
        T_world_keyframe * scene.camera.unproject(kp.undistorted.cast<double>(), 2.0 + unit(rng) * 4.0);
    scene.keyframe_landmarks.push_back(p_world);
    world_points.push_back(p_world);
  }

  struct FrameFeature {
    Keypoint kp;
    float right_u;
    cv::Mat descriptor;
    bool true_match;  // its descriptor match is geometrically right
  };
  std::vector<FrameFeature> features;
  const SE3 T_frame_world = scene.T_world_frame.inverse();
  for (int i = 0; i < spec.landmarks; ++i) {
    const Eigen::Vector3d p = T_frame_world * world_points[static_cast<std::size_t>(i)];
    const auto pixel = scene.camera.project(p);
    if (!pixel || !scene.camera.isInImage(*pixel)) continue;
    Keypoint kp;
    kp.octave = octave(rng);
    const double sigma = kNoisePx * pyramid.scale[kp.octave];
    kp.undistorted = kp.raw = (*pixel + sigma * Eigen::Vector2d(gauss(rng), gauss(rng))).cast<float>();
    const bool displaced = unit(rng) < spec.displaced_ratio;
    if (displaced) kp.undistorted = kp.raw = Eigen::Vector2f(unit(rng) * 640, unit(rng) * 480);
    const float right_u =
        i % 2 ? static_cast<float>(pixel->x() - scene.bf / p.z() + sigma * gauss(rng)) : -1.0f;
    cv::Mat descriptor = scene.keyframe.descriptors.row(i).clone();
    flipRandomBits(descriptor, flipped_bits(rng), rng);
    features.push_back({kp, right_u, descriptor, !displaced});
  }
  const cv::Mat distractor_descriptors = randomDescriptors(spec.distractors, rng);
  for (int i = 0; i < spec.distractors; ++i) {
    Keypoint kp;
    kp.octave = octave(rng);
    kp.undistorted = kp.raw = Eigen::Vector2f(unit(rng) * 640, unit(rng) * 480);
    features.push_back({kp, -1.0f, distractor_descriptors.row(i), false});
  }
  std::shuffle(features.begin(), features.end(), rng);

  scene.frame.descriptor_kind = kOrbDescriptorKind;
  scene.frame.pyramid = pyramid;
  scene.frame.descriptors = cv::Mat(static_cast<int>(features.size()), 32, CV_8UC1);
  for (std::size_t i = 0; i < features.size(); ++i) {
    scene.frame.keypoints.push_back(features[i].kp);
    scene.frame.right_u.push_back(features[i].right_u);
    features[i].descriptor.copyTo(scene.frame.descriptors.row(static_cast<int>(i)));
    scene.frame_is_true_match.push_back(features[i].true_match);
  }
  return scene;
}

double translationError(const SE3& a, const SE3& b) {
  return (a.translation() - b.translation()).norm();
}
double rotationErrorDeg(const SE3& a, const SE3& b) {
  return (a.inverse() * b).rotationAngle() * 180.0 / kPi;
}

TEST(PnpRelocalizer, FindsThePoseWithoutAPriorFromMatchingDescriptors) {
  const RelocScene scene = makeRelocScene({.seed = 1});
  PnpRelocalizer relocalizer(PnpRelocalizer::Options{});
  const auto estimate = relocalizer.estimate(scene.input({scene.candidate(7)}));
  ASSERT_TRUE(estimate.valid) << estimate.failure_reason;
  EXPECT_LT(translationError(estimate.T_world_camera.pose, scene.T_world_frame), 0.01);
  EXPECT_LT(rotationErrorDeg(estimate.T_world_camera.pose, scene.T_world_frame), 0.3);
  EXPECT_TRUE(estimate.T_world_camera.covariance_known);

  ASSERT_EQ(estimate.inlier_mask.size(), scene.frame.size());
  int true_matches = 0, flagged_true = 0, flagged_distractors = 0;
  for (std::size_t i = 0; i < scene.frame.size(); ++i) {
    true_matches += scene.frame_is_true_match[i];
    flagged_true += scene.frame_is_true_match[i] && estimate.inlier_mask[i];
    flagged_distractors += !scene.frame_is_true_match[i] && estimate.inlier_mask[i];
  }
  EXPECT_EQ(flagged_distractors, 0);
  // ~5% of true matches fail the 95% chi-square test under noise.
  EXPECT_GT(flagged_true, 0.85 * true_matches);
  EXPECT_EQ(estimate.inliers, static_cast<std::size_t>(flagged_true));
}

// Widened to 512 or 486 bits, the frame and the keyframe still match (fractions of the bits), and the
// 512-bit rows, doubling every distance, give ORB's answer exactly.
TEST(PnpRelocalizer, RelocalisesWithAnyBinaryDescriptorLength) {
  const RelocScene orb_scene = makeRelocScene({.seed = 1});
  PnpRelocalizer relocalizer(PnpRelocalizer::Options{});
  const auto orb = relocalizer.estimate(orb_scene.input({orb_scene.candidate(7)}));
  ASSERT_TRUE(orb.valid) << orb.failure_reason;
  for (const DescriptorKind& kind : {testing::kBinary512, testing::kBinary486}) {
    EXPECT_EQ(relocalizer.descriptorRefusal(kind), "");
    RelocScene scene = makeRelocScene({.seed = 1});
    testing::widenDescriptors(scene.frame, kind);
    testing::widenDescriptors(scene.keyframe, kind);
    const auto estimate = relocalizer.estimate(scene.input({scene.candidate(7)}));
    ASSERT_TRUE(estimate.valid) << kind.name << ": " << estimate.failure_reason;
    EXPECT_LT(translationError(estimate.T_world_camera.pose, scene.T_world_frame), 0.01) << kind.name;
    EXPECT_LT(rotationErrorDeg(estimate.T_world_camera.pose, scene.T_world_frame), 0.3) << kind.name;
    if (kind == testing::kBinary512) {
      EXPECT_EQ(estimate.inlier_mask, orb.inlier_mask);
      EXPECT_EQ(estimate.inliers, orb.inliers);
    } else {
      EXPECT_GT(estimate.inliers, 0.9 * orb.inliers) << kind.name;
    }
  }
}

TEST(PnpRelocalizer, DefaultThresholdIsOrbSlamsFiftyBitsOfOrb) {
  EXPECT_EQ(distanceInBits(PnpRelocalizer::Options{}.max_descriptor_distance, kOrbDescriptorKind), 50);
}

TEST(PnpRelocalizer, MovesOnToTheNextCandidateWhenOneFails) {
  const RelocScene scene = makeRelocScene({.seed = 2});
  const RelocScene elsewhere =
      makeRelocScene({.seed = 3});  // a keyframe of another place: its descriptors are unrelated
  PnpRelocalizer relocalizer(PnpRelocalizer::Options{});
  const auto estimate = relocalizer.estimate(scene.input({elsewhere.candidate(1), scene.candidate(2)}));
  ASSERT_TRUE(estimate.valid) << estimate.failure_reason;
  EXPECT_LT(translationError(estimate.T_world_camera.pose, scene.T_world_frame), 0.01);
}

TEST(PnpRelocalizer, FailsCleanlyWhenDescriptorsDoNotMatch) {
  RelocScene scene = makeRelocScene({.seed = 4});
  std::mt19937 rng(99);
  scene.frame.descriptors = randomDescriptors(static_cast<int>(scene.frame.size()), rng);
  PnpRelocalizer relocalizer(PnpRelocalizer::Options{});
  const auto estimate = relocalizer.estimate(scene.input({scene.candidate(11), scene.candidate(12)}));
  EXPECT_FALSE(estimate.valid);
  EXPECT_NE(estimate.failure_reason.find("no candidate gave a pose (2 tried, "), std::string::npos)
      << estimate.failure_reason;
  EXPECT_NE(estimate.failure_reason.find("best keyframe 11: 0 descriptor matches"), std::string::npos)
      << estimate.failure_reason;
}

TEST(PnpRelocalizer, SurvivesMostlyWrongMatches) {
  // 60% of the descriptor matches point at the wrong place; RANSAC and the refinement must see through it.
  const RelocScene scene = makeRelocScene({.seed = 8, .landmarks = 400, .displaced_ratio = 0.6});
  PnpRelocalizer relocalizer(PnpRelocalizer::Options{});
  const auto estimate = relocalizer.estimate(scene.input({scene.candidate(4)}));
  ASSERT_TRUE(estimate.valid) << estimate.failure_reason;
  EXPECT_LT(translationError(estimate.T_world_camera.pose, scene.T_world_frame), 0.01);
  for (std::size_t i = 0; i < scene.frame.size(); ++i)
    EXPECT_TRUE(!estimate.inlier_mask[i] || scene.frame_is_true_match[i]) << "feature " << i;
  EXPECT_GT(estimate.inliers, 100u);
}

TEST(PnpRelocalizer, ReportsTheBestCandidatesInlierCountWhenTooFewSurvive) {
  // ~95 descriptor matches of which ~40 are right: PnP succeeds, the refinement keeps fewer than 50.
  const RelocScene scene = makeRelocScene({.seed = 5, .landmarks = 120, .displaced_ratio = 0.6});
  PnpRelocalizer relocalizer(PnpRelocalizer::Options{.min_final_inliers = 50});
  const auto estimate = relocalizer.estimate(scene.input({scene.candidate(3)}));
  EXPECT_FALSE(estimate.valid);
  const auto true_matches =
      std::count(scene.frame_is_true_match.begin(), scene.frame_is_true_match.end(), true);
  ASSERT_LT(true_matches, 50);
  ASSERT_GE(true_matches, 30);
  EXPECT_NE(estimate.failure_reason.find("no candidate gave a pose (1 tried, "), std::string::npos)
      << estimate.failure_reason;
  EXPECT_NE(estimate.failure_reason.find(" 50 refined inliers needed; best keyframe 3: "), std::string::npos)
      << estimate.failure_reason;
  // The refined count is reported and cannot exceed the matches that are right.
  const std::string refined_suffix = " inliers after refinement)";
  ASSERT_NE(estimate.failure_reason.find(refined_suffix), std::string::npos) << estimate.failure_reason;
  const std::string head = estimate.failure_reason.substr(0, estimate.failure_reason.find(refined_suffix));
  const int refined = std::stoi(head.substr(head.rfind(' ') + 1));
  EXPECT_GE(refined, 30) << estimate.failure_reason;
  EXPECT_LE(refined, true_matches) << estimate.failure_reason;
}

TEST(PnpRelocalizer, NeedsMoreInliersWhenTheFrameHasMoreFeatures) {
  // The same ~40 right matches: enough evidence in a frame of a few hundred features, not in one of 3000,
  // where as many chance matches with a wrong place are expected.
  const RelocScene few = makeRelocScene({.seed = 5, .landmarks = 120, .displaced_ratio = 0.6});
  const RelocScene many =
      makeRelocScene({.seed = 5, .landmarks = 120, .distractors = 3000, .displaced_ratio = 0.6});
  ASSERT_GT(many.frame.size(), 3000u);
  PnpRelocalizer relocalizer(PnpRelocalizer::Options{});
  const auto accepted = relocalizer.estimate(few.input({few.candidate(3)}));
  EXPECT_TRUE(accepted.valid) << accepted.failure_reason;
  const auto refused = relocalizer.estimate(many.input({many.candidate(3)}));
  EXPECT_FALSE(refused.valid);
  const auto needed = static_cast<std::size_t>(std::ceil(0.03 * static_cast<double>(many.frame.size())));
  EXPECT_NE(refused.failure_reason.find(" " + std::to_string(needed) + " refined inliers needed"),
            std::string::npos)
      << refused.failure_reason;
}

TEST(PnpRelocalizer, RejectsCandidatesWithOtherDescriptors) {
  RelocScene scene = makeRelocScene({.seed = 6});
  testing::widenDescriptors(scene.keyframe, testing::kBinary512);
  PnpRelocalizer relocalizer(PnpRelocalizer::Options{});
  const auto estimate = relocalizer.estimate(scene.input({scene.candidate(5)}));
  EXPECT_FALSE(estimate.valid);
  EXPECT_NE(estimate.failure_reason.find("the frame has orb256 (256-bit binary, Hamming) descriptors but the "
                                         "keyframe has binary512 (512-bit binary, Hamming)"),
            std::string::npos)
      << estimate.failure_reason;
}

TEST(PnpRelocalizer, RefusesFramesWhoseDescriptorsAreNotBinaryRowsOfTheirKind) {
  PnpRelocalizer relocalizer(PnpRelocalizer::Options{});
  RelocScene scene = makeRelocScene({.seed = 6, .landmarks = 50, .distractors = 10});
  scene.frame.descriptor_kind = testing::kBinary486;  // rows of 32 bytes, not 61
  const auto short_rows = relocalizer.estimate(scene.input({scene.candidate(5)}));
  EXPECT_FALSE(short_rows.valid);
  EXPECT_NE(short_rows.failure_reason.find("need one CV_8UC1 row of 61 bytes per keypoint"),
            std::string::npos)
      << short_rows.failure_reason;
  scene.frame.descriptor_kind = DescriptorKind{"none", 0, DescriptorMetric::kHamming};
  EXPECT_FALSE(relocalizer.estimate(scene.input({scene.candidate(5)})).valid);
  EXPECT_NE(relocalizer.descriptorRefusal(scene.frame.descriptor_kind), "");
}

TEST(PnpRelocalizer, WithoutCandidatesIsInvalidWithAReason) {
  const RelocScene scene = makeRelocScene({.seed = 7, .landmarks = 50, .distractors = 10});
  PnpRelocalizer relocalizer(PnpRelocalizer::Options{});
  const auto estimate = relocalizer.estimate(scene.input({}));
  EXPECT_FALSE(estimate.valid);
  EXPECT_EQ(estimate.failure_reason, "no relocalisation candidates");
}

TEST(PnpRelocalizer, ParametersRejectBadValuesNamingTheKey) {
  for (const char* yaml :
       {"{max_candidates: 0}", "{ratio: 1.5}", "{max_descriptor_distance: 50}", "{min_pnp_inliers: 4}",
        "{min_final_inliers: 0}", "{pnp_inlier_ratio: -0.1}", "{final_inlier_ratio: 2}"}) {
    Parameters parameters(YAML::Load(yaml), "tracking.relocalizer");
    const std::string key = YAML::Load(yaml).begin()->first.as<std::string>();
    try {
      PnpRelocalizer relocalizer(parameters);
      ADD_FAILURE() << yaml << " was accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("tracking.relocalizer." + key), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(PnpRelocalizer(PnpRelocalizer::Options{.ratio = 0}), ConfigError);
}

TEST(PnpRelocalizer, IsBuiltFromACompositionByName) {
  ComponentRegistry registry;
  PnpRelocalizer::registerWith(registry);
  auto composition = Composition::parse(R"(
tracking:
  relocalizer: {component: pnp_relocalizer, params: {max_candidates: 3, ratio: 0.7}}
)");
  auto component =
      registry.create<XComponent<RelocalizationInput>>(composition.slot("tracking", "relocalizer"));
  auto* relocalizer = dynamic_cast<PnpRelocalizer*>(component.get());
  ASSERT_NE(relocalizer, nullptr);
  EXPECT_EQ(relocalizer->options().max_candidates, 3);
  EXPECT_DOUBLE_EQ(relocalizer->options().ratio, 0.7);
}

}  // namespace
}  // namespace modslam
