#include "components/tracking/depth_landmark_creator.hpp"

#include <algorithm>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

namespace modslam {
namespace {

constexpr double kBaseline = 0.08;  // close depth = 40 x 0.08 = 3.2 m with the default options

struct Frame {
  PinholeCamera camera{640, 480, 525.0, 525.0, 319.5, 239.5};
  SE3 T_world_camera{so3Exp(Eigen::Vector3d(0.2, -0.4, 0.1)), Eigen::Vector3d(1.0, 2.0, -0.5)};
  FeatureSet features;
  std::vector<bool> taken;

  DepthLandmarkInput input() const {
    DepthLandmarkInput in;
    in.features = &features;
    in.camera = &camera;
    in.baseline = kBaseline;
    in.T_world_camera = T_world_camera;
    in.feature_taken = taken.empty() ? nullptr : &taken;
    return in;
  }
};

// `close` features with depth in (0.3, 3.1) m, `far` ones in (3.3, 9) m, in random order, and `none` without
// depth (0 or negative). The raw pixel differs from the undistorted one so using the wrong one shows.
Frame makeFrame(int close, int far, int none, unsigned seed) {
  Frame frame;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 639.0f), v(0.0f, 479.0f);
  std::vector<float> depths;
  for (int i = 0; i < close; ++i)
    depths.push_back(std::uniform_real_distribution<float>(0.3f, 3.1f)(rng));
  for (int i = 0; i < far; ++i)
    depths.push_back(std::uniform_real_distribution<float>(3.3f, 9.0f)(rng));
  for (int i = 0; i < none; ++i)
    depths.push_back(i % 2 == 0 ? 0.0f : -1.0f);
  std::shuffle(depths.begin(), depths.end(), rng);
  for (const float depth : depths) {
    Keypoint kp;
    kp.undistorted = Eigen::Vector2f(u(rng), v(rng));
    kp.raw = kp.undistorted + Eigen::Vector2f(3.0f, -2.0f);
    frame.features.keypoints.push_back(kp);
    frame.features.depth.push_back(depth);
  }
  return frame;
}

Eigen::Vector3d expectedPosition(const Frame& frame, FeatureIndex i) {
  return frame.T_world_camera * frame.camera.unproject(frame.features.keypoints[i].undistorted.cast<double>(),
                                                       frame.features.depth[i]);
}

// Feature indices with depth, not taken, sorted by (depth, index).
std::vector<FeatureIndex> byDepth(const Frame& frame) {
  std::vector<std::pair<float, FeatureIndex>> order;
  for (FeatureIndex i = 0; i < frame.features.size(); ++i)
    if (frame.features.hasDepth(i) && !(i < frame.taken.size() && frame.taken[i]))
      order.emplace_back(frame.features.depth[i], i);
  std::sort(order.begin(), order.end());
  std::vector<FeatureIndex> out;
  for (const auto& entry : order)
    out.push_back(entry.second);
  return out;
}

std::vector<FeatureIndex> featuresOf(const LandmarkEstimates& estimates) {
  std::vector<FeatureIndex> out;
  for (const auto& l : estimates.landmarks)
    out.push_back(l.feature);
  return out;
}

TEST(DepthLandmarkCreator, PositionsArePoseTimesUnprojectedUndistortedPixel) {
  const Frame frame = makeFrame(40, 30, 10, 1);
  DepthLandmarkCreator creator(
      DepthLandmarkCreator::Options{.min_new = 1000, .min_observed_fraction = 0});  // use every point
  const auto estimates = creator.estimate(frame.input());
  ASSERT_EQ(estimates.landmarks.size(), 70u);
  for (const auto& l : estimates.landmarks) {
    const Eigen::Vector3d expected = expectedPosition(frame, l.feature);
    EXPECT_LT((l.position_world - expected).norm(), 1e-9) << "feature " << l.feature;
    // And the point really is at that depth in front of the camera.
    const Eigen::Vector3d p_camera = frame.T_world_camera.inverse() * l.position_world;
    EXPECT_NEAR(p_camera.z(), frame.features.depth[l.feature], 1e-9);
  }
}

TEST(DepthLandmarkCreator, AllClosePointsAreUsedAndNoFarOnesWhenThatIsEnough) {
  const Frame frame = makeFrame(60, 50, 5, 2);
  DepthLandmarkCreator creator(DepthLandmarkCreator::Options{.min_new = 30, .min_observed_fraction = 0});
  ASSERT_DOUBLE_EQ(creator.closeDepth(kBaseline), 3.2);
  const auto estimates = creator.estimate(frame.input());
  std::vector<FeatureIndex> expected = byDepth(frame);
  expected.resize(60);  // exactly the close ones, more than min_new
  EXPECT_EQ(featuresOf(estimates), expected);
  for (const auto& l : estimates.landmarks)
    EXPECT_LE(frame.features.depth[l.feature], 3.2f);
}

TEST(DepthLandmarkCreator, FarPointsOnlyUntilMinNewClosestFirst) {
  const Frame frame = makeFrame(20, 50, 5, 3);
  DepthLandmarkCreator creator(DepthLandmarkCreator::Options{.min_new = 45, .min_observed_fraction = 0});
  const auto estimates = creator.estimate(frame.input());
  std::vector<FeatureIndex> expected = byDepth(frame);
  ASSERT_EQ(expected.size(), 70u);
  expected.resize(45);  // the 20 close ones and the 25 nearest far ones, in order of depth
  EXPECT_EQ(featuresOf(estimates), expected);
  int far = 0;
  for (std::size_t k = 0; k < estimates.landmarks.size(); ++k) {
    far += frame.features.depth[estimates.landmarks[k].feature] > 3.2f;
    if (k > 0) {
      EXPECT_LE(frame.features.depth[estimates.landmarks[k - 1].feature],
                frame.features.depth[estimates.landmarks[k].feature]);
    }
  }
  EXPECT_EQ(far, 25);

  // With no close points at all, exactly min_new far ones; with min_new 0, none.
  const Frame all_far = makeFrame(0, 40, 0, 4);
  std::vector<FeatureIndex> nearest = byDepth(all_far);
  nearest.resize(12);
  EXPECT_EQ(featuresOf(
                DepthLandmarkCreator(DepthLandmarkCreator::Options{.min_new = 12, .min_observed_fraction = 0})
                    .estimate(all_far.input())),
            nearest);
  EXPECT_TRUE(DepthLandmarkCreator(DepthLandmarkCreator::Options{.min_new = 0, .min_observed_fraction = 0})
                  .estimate(all_far.input())
                  .landmarks.empty());
}

TEST(DepthLandmarkCreator, FarPointsFillUpWhatAKeyframeThatTracksLittleObserves) {
  // 20 close and 50 far features with depth, 5 without: a first keyframe (nothing tracked) takes far points
  // until half its 75 features observe a landmark; one that already tracks 40 takes only the close ones.
  Frame frame = makeFrame(20, 50, 5, 3);
  DepthLandmarkCreator creator(DepthLandmarkCreator::Options{.min_new = 0, .min_observed_fraction = 0.5});
  std::vector<FeatureIndex> expected = byDepth(frame);
  expected.resize(37);  // floor(0.5 * 75)
  EXPECT_EQ(featuresOf(creator.estimate(frame.input())), expected);

  std::vector<bool> taken(frame.features.size(), false);
  const std::vector<FeatureIndex> far_first = [&] {
    std::vector<FeatureIndex> order = byDepth(frame);
    return std::vector<FeatureIndex>(order.rbegin(), order.rbegin() + 40);
  }();
  for (const FeatureIndex i : far_first)
    taken[i] = true;
  DepthLandmarkInput input = frame.input();
  input.feature_taken = &taken;
  const auto tracking = creator.estimate(input);
  for (const auto& l : tracking.landmarks)
    EXPECT_LE(frame.features.depth[l.feature], 3.2f) << "feature " << l.feature;
  EXPECT_EQ(tracking.landmarks.size(), 20u);
}

TEST(DepthLandmarkCreator, TakenFeaturesAndFeaturesWithoutDepthAreSkipped) {
  Frame frame = makeFrame(50, 40, 20, 5);
  frame.taken.assign(frame.features.size(), false);
  for (std::size_t i = 0; i < frame.taken.size(); i += 3)
    frame.taken[i] = true;
  // The depth vector may also be shorter than the keypoints: the last ones have no depth.
  for (int k = 0; k < 4; ++k) {
    Keypoint kp;
    kp.undistorted = kp.raw = Eigen::Vector2f(100.0f + k, 100.0f);
    frame.features.keypoints.push_back(kp);
    frame.taken.push_back(false);
  }
  DepthLandmarkCreator creator(DepthLandmarkCreator::Options{.min_new = 1000, .min_observed_fraction = 0});
  const auto estimates = creator.estimate(frame.input());
  std::set<FeatureIndex> used;
  for (const auto& l : estimates.landmarks) {
    EXPECT_TRUE(used.insert(l.feature).second) << "feature " << l.feature << " used twice";
    EXPECT_FALSE(frame.taken[l.feature]) << "taken feature " << l.feature;
    EXPECT_TRUE(frame.features.hasDepth(l.feature)) << "feature " << l.feature << " has no depth";
  }
  EXPECT_EQ(featuresOf(estimates), byDepth(frame));
  EXPECT_GT(estimates.landmarks.size(), 50u);

  // A taken close feature does not count towards min_new: the next far one replaces it.
  Frame small = makeFrame(3, 5, 0, 6);
  const std::vector<FeatureIndex> order = byDepth(small);
  small.taken.assign(small.features.size(), false);
  small.taken[order[0]] = true;
  const auto replaced =
      DepthLandmarkCreator(DepthLandmarkCreator::Options{.min_new = 4, .min_observed_fraction = 0})
          .estimate(small.input());
  EXPECT_EQ(featuresOf(replaced), (std::vector<FeatureIndex>{order[1], order[2], order[3], order[4]}));
}

TEST(DepthLandmarkCreator, MaxNewIsRespected) {
  const Frame frame = makeFrame(60, 30, 0, 7);
  const std::vector<FeatureIndex> order = byDepth(frame);
  for (const int max_new : {1, 25, 60, 75}) {
    DepthLandmarkCreator creator(
        DepthLandmarkCreator::Options{.min_new = 70, .min_observed_fraction = 0, .max_new = max_new});
    const auto estimates = creator.estimate(frame.input());
    std::vector<FeatureIndex> expected(order.begin(), order.begin() + std::min(max_new, 70));
    EXPECT_EQ(featuresOf(estimates), expected) << "max_new " << max_new;
  }
  // 0 means no limit.
  DepthLandmarkCreator unlimited(
      DepthLandmarkCreator::Options{.min_new = 1000, .min_observed_fraction = 0, .max_new = 0});
  EXPECT_EQ(unlimited.estimate(frame.input()).landmarks.size(), 90u);
}

TEST(DepthLandmarkCreator, CloseDepthScalesWithTheBaseline) {
  Frame frame = makeFrame(0, 0, 0, 8);
  for (const float depth : {1.0f, 1.9f, 2.1f, 3.0f}) {
    Keypoint kp;
    kp.undistorted = kp.raw = Eigen::Vector2f(300.0f, 200.0f);
    frame.features.keypoints.push_back(kp);
    frame.features.depth.push_back(depth);
  }
  DepthLandmarkCreator creator(
      DepthLandmarkCreator::Options{.close_depth_baselines = 25, .min_new = 0, .min_observed_fraction = 0});
  // 25 x 0.08 = 2 m: the two points nearer than that.
  EXPECT_EQ(featuresOf(creator.estimate(frame.input())), (std::vector<FeatureIndex>{0, 1}));
}

TEST(DepthLandmarkCreator, ParametersAreReadAndBadValuesRejectedNamingTheKey) {
  for (const char* yaml : {"{close_depth_baselines: 0}", "{close_depth_baselines: -2}", "{min_new: -1}",
                           "{max_new: -5}", "{min_observed_fraction: 1.5}"}) {
    Parameters parameters(YAML::Load(yaml), "mapping.landmark_creator");
    const std::string key = YAML::Load(yaml).begin()->first.as<std::string>();
    try {
      DepthLandmarkCreator creator(parameters);
      ADD_FAILURE() << yaml << " was accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("mapping.landmark_creator." + key), std::string::npos) << e.what();
    }
  }
  const Frame frame = makeFrame(30, 30, 0, 9);
  Parameters parameters(YAML::Load("{close_depth_baselines: 10, min_new: 12, min_observed_fraction: 0}"),
                        "mapping.landmark_creator");
  DepthLandmarkCreator creator(parameters);
  parameters.finish();
  EXPECT_DOUBLE_EQ(creator.closeDepth(0.1), 1.0);
  // Close is now 10 x 0.08 = 0.8 m; fewer points are that close than min_new asks for.
  const std::vector<FeatureIndex> order = byDepth(frame);
  ASSERT_LT(frame.features.depth[order[11]], 3.2f);
  ASSERT_GT(frame.features.depth[order[11]], 0.8f);
  std::vector<FeatureIndex> expected(order.begin(), order.begin() + 12);
  EXPECT_EQ(featuresOf(creator.estimate(frame.input())), expected);

  Parameters limited(YAML::Load("{max_new: 8}"), "mapping.landmark_creator");
  DepthLandmarkCreator capped(limited);
  limited.finish();
  expected.resize(8);
  EXPECT_EQ(featuresOf(capped.estimate(frame.input())), expected);
}

}  // namespace
}  // namespace modslam
