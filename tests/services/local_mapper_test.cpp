#include "services/mapping/local_mapper.hpp"

#include <algorithm>
#include <random>

#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "components/features/orb_descriptor.hpp"

namespace modslam {
namespace {

const std::filesystem::path kComposition =
    std::filesystem::path(MODSLAM_SOURCE_DIR) / "bringup/compositions/orbslam2.yaml";

// Two keyframes 30 cm apart looking at one scene, as tracking would send them:
//   - `depth_points` with depth in both views: keyframe A creates their landmarks, B observes them, except
//     `duplicates` of them for which B (as if it had lost track of them) created landmarks of its own;
//   - `bare_points` without depth anywhere, which only triangulation can place.
// Every point has one random descriptor, identical in both views, so matching is unambiguous.
class TwoKeyframeScene {
 public:
  static constexpr int kDepthPoints = 200, kDuplicates = 30, kBarePoints = 200;

  TwoKeyframeScene() {
    T_world_b = SE3(so3Exp(Eigen::Vector3d(0.0, -0.03, 0.0)), Eigen::Vector3d(0.3, 0.0, 0.0));
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(30, 610), v(30, 450), depth(2.0, 5.0);
    std::uniform_int_distribution<int> byte(0, 255);
    while (int(world.size()) < kDepthPoints + kBarePoints) {
      const Eigen::Vector3d p = camera.unproject(Eigen::Vector2d(u(rng), v(rng)), depth(rng));
      const auto in_b = camera.project(T_world_b.inverse() * p);
      if (!in_b || !camera.isInImage(*in_b, 20)) continue;
      world.push_back(p);
      cv::Mat d(1, 32, CV_8U);
      for (int k = 0; k < 32; ++k)
        d.at<std::uint8_t>(0, k) = static_cast<std::uint8_t>(byte(rng));
      descriptors.push_back(d);
    }
    features_a = makeFeatures(SE3());
    features_b = makeFeatures(T_world_b);
  }

  std::shared_ptr<const FeatureSet> makeFeatures(const SE3& T_world_camera) const {
    auto f = std::make_shared<FeatureSet>();
    f->descriptor_kind = kOrbDescriptorKind;
    f->pyramid = ScalePyramid::make(8, 1.2f);
    f->descriptors = cv::Mat(int(world.size()), 32, CV_8U);
    for (std::size_t i = 0; i < world.size(); ++i) {
      const Eigen::Vector3d c = T_world_camera.inverse() * world[i];
      const Eigen::Vector2f pixel = camera.project(c)->cast<float>();
      Keypoint kp;
      kp.raw = kp.undistorted = pixel;
      kp.angle_deg = 0;
      f->keypoints.push_back(kp);
      descriptors[i].copyTo(f->descriptors.row(int(i)));
      const bool has_depth = int(i) < kDepthPoints;
      f->depth.push_back(has_depth ? float(c.z()) : -1.0f);
      f->right_u.push_back(has_depth ? float(pixel.x() - bf / c.z()) : -1.0f);
    }
    return f;
  }

  Landmark landmark(LandmarkId id, std::size_t point, const SE3& T_world_camera, SampleId creator) const {
    Landmark lm;
    lm.id = id;
    lm.position_world = world[point];
    lm.descriptor = descriptors[point];
    const Eigen::Vector3d ray = world[point] - T_world_camera.translation();
    lm.max_distance = ray.norm();
    lm.min_distance = lm.max_distance / std::pow(1.2, 7);
    lm.mean_viewing_direction = ray.normalized();
    lm.reference_sample = creator;
    return lm;
  }

  MapChange keyframeA(IdAllocator<LandmarkId>& ids) const {
    KeyframeInsertion insertion;
    insertion.sample.id = SampleId(0);
    insertion.sample.features = features_a;
    for (int i = 0; i < kDepthPoints; ++i)
      insertion.created.push_back({landmark(ids.next(), i, SE3(), SampleId(0)), FeatureIndex(i)});
    MapChange change;
    change.insertions.push_back(std::move(insertion));
    return change;
  }
  // Landmark ids 0..kDepthPoints-1 are A's, in point order.
  MapChange keyframeB(IdAllocator<LandmarkId>& ids) const {
    KeyframeInsertion insertion;
    insertion.sample.id = SampleId(1);
    insertion.sample.features = features_b;
    insertion.sample.T_world_camera = T_world_b;
    for (int i = 0; i < kDepthPoints; ++i)
      if (i < kDuplicates)
        insertion.created.push_back({landmark(ids.next(), i, T_world_b, SampleId(1)), FeatureIndex(i)});
      else
        insertion.observed.push_back({FeatureIndex(i), LandmarkId(i), 0});
    MapChange change;
    change.insertions.push_back(std::move(insertion));
    return change;
  }

  PinholeCamera camera{640, 480, 500.0, 500.0, 319.5, 239.5};
  double baseline = 0.08, bf = 0.08 * 500.0;
  SE3 T_world_b;
  std::vector<Eigen::Vector3d> world;
  std::vector<cv::Mat> descriptors;
  std::shared_ptr<const FeatureSet> features_a, features_b;
};

struct MapperUnderTest {
  explicit MapperUnderTest(const TwoKeyframeScene& scene, bool insertion_only = false) {
    Composition composition = Composition::load(kComposition);
    slots =
        MappingSlots::fromComposition(composition, builtinComponents(), kOrbDescriptorKind, insertion_only);
    Parameters settings = composition.settings("mapping");
    mapper = std::make_unique<LocalMapper>(slots, MappingSettings::fromParameters(settings),
                                           MappingCamera{scene.camera, scene.bf, scene.baseline}, ids);
  }
  const KeyframeMap& map() {
    held = slots.store->snapshot();
    return held->value;
  }

  IdAllocator<LandmarkId> ids;
  MappingSlots slots;
  std::unique_ptr<LocalMapper> mapper;
  std::shared_ptr<const Versioned<KeyframeMap>> held;
};

const auto kNothingWaiting = [] { return false; };
const auto kKeyframeWaiting = [] { return true; };

TEST(LocalMapper, TriangulatesFeaturesWithoutDepthAndFusesDuplicates) {
  const TwoKeyframeScene scene;
  MapperUnderTest m(scene);
  m.mapper->process(scene.keyframeA(m.ids), kNothingWaiting);
  m.mapper->process(scene.keyframeB(m.ids), kNothingWaiting);

  const auto reports = m.mapper->reports();
  ASSERT_EQ(reports.size(), 2u);
  const KeyframeMappingReport& b = reports.back();
  EXPECT_TRUE(b.bundle_adjusted);
  EXPECT_FALSE(b.bundle_adjustment_interrupted);
  EXPECT_EQ(b.keyframes_culled, 0);  // two keyframes cannot make each other redundant (three observers)

  // Every duplicate is merged: one landmark per depth point, observed by both keyframes.
  EXPECT_EQ(b.landmarks_fused, TwoKeyframeScene::kDuplicates);
  const KeyframeMap& map = m.map();
  const Keyframe& kb = *map.keyframe(SampleId(1));
  const Keyframe& ka = *map.keyframe(SampleId(0));
  for (int i = 0; i < TwoKeyframeScene::kDepthPoints; ++i) {
    ASSERT_TRUE((*ka.landmarks)[i].valid()) << i;
    EXPECT_EQ((*ka.landmarks)[i], (*kb.landmarks)[i]) << "depth point " << i;
  }

  // Most bare points are triangulated, each near its true position and seen by both keyframes.
  int triangulated = 0;
  for (int i = TwoKeyframeScene::kDepthPoints; i < int(scene.world.size()); ++i) {
    const LandmarkId id = (*kb.landmarks)[i];
    if (!id.valid()) continue;
    ++triangulated;
    EXPECT_EQ((*ka.landmarks)[i], id);
    EXPECT_LT((map.point(id)->landmark.position_world - scene.world[i]).norm(), 0.01) << "bare point " << i;
  }
  EXPECT_EQ(b.landmarks_triangulated, triangulated);
  EXPECT_GE(triangulated, TwoKeyframeScene::kBarePoints * 9 / 10);
  EXPECT_EQ(map.points.size(), std::size_t(TwoKeyframeScene::kDepthPoints + triangulated));
}

TEST(LocalMapper, AWaitingKeyframeDefersFusionAndBundleAdjustment) {
  const TwoKeyframeScene scene;
  MapperUnderTest m(scene);
  m.mapper->process(scene.keyframeA(m.ids), kNothingWaiting);
  m.mapper->process(scene.keyframeB(m.ids), kKeyframeWaiting);
  const KeyframeMappingReport b = m.mapper->reports().back();
  // Insertion, culling and triangulation with the best neighbour always happen.
  EXPECT_GT(b.landmarks_triangulated, 0);
  EXPECT_FALSE(b.bundle_adjusted);
  EXPECT_EQ(b.landmarks_fused, 0);
  EXPECT_EQ(m.map().points.size(), std::size_t(TwoKeyframeScene::kDepthPoints +
                                               TwoKeyframeScene::kDuplicates + b.landmarks_triangulated));
}

TEST(LocalMapper, InsertionOnlyLeavesTheMapAsTrackingSentIt) {
  const TwoKeyframeScene scene;
  MapperUnderTest m(scene, true);
  m.mapper->process(scene.keyframeA(m.ids), kNothingWaiting);
  m.mapper->process(scene.keyframeB(m.ids), kNothingWaiting);
  const KeyframeMappingReport b = m.mapper->reports().back();
  EXPECT_FALSE(b.bundle_adjusted);
  EXPECT_EQ(b.landmarks_triangulated + b.landmarks_fused + b.landmarks_culled, 0);
  EXPECT_EQ(m.map().points.size(),
            std::size_t(TwoKeyframeScene::kDepthPoints + TwoKeyframeScene::kDuplicates));
}

TEST(MappingSlots, InsertionOnlyStillValidatesEverySlot) {
  Composition composition = Composition::parse(
      "mapping:\n"
      "  store: {component: keyframe_map_store}\n"
      "  bundle_adjuster: {component: ceres_local_bundle_adjuster, params: {first_iteration: 3}}\n");
  EXPECT_THROW(MappingSlots::fromComposition(composition, builtinComponents(), kOrbDescriptorKind, true),
               ConfigError);
}

TEST(MappingSlots, TriangulationNeedsBothItsSlots) {
  Composition composition = Composition::parse(
      "mapping:\n"
      "  store: {component: keyframe_map_store}\n"
      "  triangulator: {component: landmark_triangulator}\n");
  try {
    MappingSlots::fromComposition(composition, builtinComponents(), kOrbDescriptorKind);
    FAIL() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("triangulation_matcher"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace modslam
