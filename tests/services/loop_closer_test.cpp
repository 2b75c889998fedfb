// The loop-closing group's correction step on a map built through the store: which loop edges loop fusion
// hands to the essential graph when the current keyframe's neighbourhood already observes landmarks of the
// loop side (issue 14: a keyframe linked to itself there made Ceres abort the process).
#include "services/loop_closing/loop_closer.hpp"

#include <random>
#include <set>

#include <gtest/gtest.h>

#include "components/features/orb_descriptor.hpp"
#include "components/loop_closing/essential_graph_optimizer.hpp"
#include "components/mapping/landmark_fuser.hpp"

namespace modslam {
namespace {

const PinholeCamera kCamera(640, 480, 500.0, 500.0, 320.0, 240.0);

// Place recognition is not what this test is about: no words, and the detector and verifier below say
// which loop there is.
class NoWords : public VisualVocabulary,
                public VocabularyVersion,
                public std::enable_shared_from_this<NoWords> {
 public:
  FeatureSet extract(const FeatureSet& features) override { return features; }
  FeatureSet learn(const FeatureSet& features) override { return features; }
  void forget(const FeatureSet&) override {}
  void relearn(const FeatureSet&) override {}
  FeatureSet quantise(const FeatureSet& features) const override { return features; }
  BowVector bagOfWords(const FeatureSet&) const override { return {}; }
  std::shared_ptr<const VocabularyVersion> version() override { return shared_from_this(); }
  std::size_t wordCount() const override { return 0; }
  std::vector<std::uint8_t> contents() const override { return {}; }
  void restore(const std::vector<std::uint8_t>&) override {}
  std::string description() const override { return "no words (test)"; }
};

class FixedHypothesis : public CComponent<LoopDetectionInput, C6SampleSample> {
 public:
  explicit FixedHypothesis(SampleId loop) : loop_(loop) {}
  CorrespondenceSet<C6SampleSample> match(const LoopDetectionInput& input) override {
    CorrespondenceSet<C6SampleSample> out;
    out.items.push_back({input.current, loop_, C6SampleSample::Kind::kLoopHypothesis, 1.0, {}, {}});
    return out;
  }

 private:
  SampleId loop_;
};

// Accepts the hypothesis with the relative pose of the two keyframes' map poses (the map has no drift).
class MapPoseVerifier : public CComponent<LoopVerificationInput, C6SampleSample> {
 public:
  CorrespondenceSet<C6SampleSample> match(const LoopVerificationInput& input) override {
    CorrespondenceSet<C6SampleSample> out;
    const auto current = input.map->keyframe(input.current);
    const auto loop = input.map->keyframe(input.candidates.front());
    out.items.push_back({input.current,
                         input.candidates.front(),
                         C6SampleSample::Kind::kLoopConstraint,
                         100.0,
                         current->sample.T_world_camera.inverse() * loop->sample.T_world_camera,
                         {}});
    return out;
  }
};

// Accepts the hypothesis with the map's relative pose moved by `offset`: a rigid object seen at two places
// verifies as well as a real place, with the transform between its two sightings.
class OffsetVerifier : public CComponent<LoopVerificationInput, C6SampleSample> {
 public:
  explicit OffsetVerifier(SE3 offset) : offset_(offset) {}
  CorrespondenceSet<C6SampleSample> match(const LoopVerificationInput& input) override {
    auto out = MapPoseVerifier().match(input);
    out.items.front().T_from_to = offset_ * *out.items.front().T_from_to;
    return out;
  }

 private:
  SE3 offset_;
};

// The real essential graph, remembering the loop edges it was given.
class RecordingGraphOptimizer : public OEComponent<EssentialGraphInput> {
 public:
  MapEstimate optimise(const EssentialGraphInput& input) override {
    edges = input.loop_constraints;
    return optimizer_.optimise(input);
  }
  std::vector<C6SampleSample> edges;

 private:
  EssentialGraphOptimizer optimizer_{EssentialGraphOptimizer::Options{}};
};

struct View {
  FeatureIndex feature;
  const Eigen::Vector3d* point;
  int octave;
  std::size_t descriptor;  // row of the scene's descriptors
};

// Keyframes with exact keypoints of the given points, no depth.
std::shared_ptr<FeatureSet> featuresOf(const SE3& T_world_camera, const std::vector<View>& views,
                                       const cv::Mat& descriptors) {
  auto features = std::make_shared<FeatureSet>();
  features->descriptor_kind = kOrbDescriptorKind;
  features->pyramid = ScalePyramid::make(8, 1.2f);
  features->descriptors = cv::Mat(static_cast<int>(views.size()), kOrbDescriptorBytes, CV_8UC1);
  for (const View& view : views) {
    Keypoint kp;
    kp.octave = view.octave;
    kp.undistorted = kp.raw = kCamera.project(T_world_camera.inverse() * *view.point)->cast<float>();
    features->keypoints.push_back(kp);
    features->right_u.push_back(-1.0f);
    descriptors.row(static_cast<int>(view.descriptor)).copyTo(features->descriptors.row(int(view.feature)));
  }
  return features;
}

// Three keyframes looking at the same wall from a few centimetres apart, the map without drift:
//  - L (0), the loop keyframe, creates landmarks 0-59 of points P at octave 0;
//  - N (1) observes landmarks 0-59 from features at octave 2 and has the same corners once more at octave
//    0, observing nothing (a keyframe often holds a corner at two octaves); it creates landmarks 200-229 of
//    points Q;
//  - C (2), the current keyframe, sees P as its own landmarks 100-159 (the drifted duplicates a loop fuses)
//    and observes Q.
// C's neighbourhood is {C, N}; N is also covisible with L, so the loop side's landmarks 0-59 are observed
// by a neighbourhood keyframe.
struct SharedNeighbourhoodScene {
  static constexpr SampleId kLoop{0}, kNeighbour{1}, kCurrent{2};
  static constexpr int kShared = 60, kOwn = 30;

  SharedNeighbourhoodScene() {
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(40, 600), v(40, 440), depth(2.5, 3.5);
    std::uniform_int_distribution<int> byte(0, 255);
    for (int i = 0; i < kShared + kOwn; ++i)
      (i < kShared ? p : q).push_back(kCamera.unproject(Eigen::Vector2d(u(rng), v(rng)), depth(rng)));
    descriptors = cv::Mat(kShared + kOwn, kOrbDescriptorBytes, CV_8UC1);
    for (int r = 0; r < descriptors.rows; ++r)
      for (int c = 0; c < kOrbDescriptorBytes; ++c)
        descriptors.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(byte(rng));

    const SE3 pose_l = SE3::identity();
    const SE3 pose_n(so3Exp(Eigen::Vector3d(0, 0.01, 0)), Eigen::Vector3d(0.05, 0, 0));
    const SE3 pose_c(so3Exp(Eigen::Vector3d(0, -0.01, 0)), Eigen::Vector3d(-0.05, 0.02, 0));
    MapChange change;
    {
      KeyframeInsertion l = insertion(kLoop, pose_l);
      std::vector<View> views;
      for (int j = 0; j < kShared; ++j) {
        views.push_back({FeatureIndex(j), &p[j], 0, std::size_t(j)});
        l.created.push_back(created(LandmarkId(j), p[j], FeatureIndex(j), j));
      }
      l.sample.features = featuresOf(pose_l, views, descriptors);
      change.insertions.push_back(std::move(l));
    }
    {
      KeyframeInsertion n = insertion(kNeighbour, pose_n);
      std::vector<View> views;
      for (int j = 0; j < kShared; ++j) {
        views.push_back({FeatureIndex(j), &p[j], 2, std::size_t(j)});
        n.observed.push_back({FeatureIndex(j), LandmarkId(j), 0});
      }
      for (int j = 0; j < kShared; ++j)
        views.push_back({FeatureIndex(kShared + j), &p[j], 0, std::size_t(j)});
      for (int j = 0; j < kOwn; ++j) {
        const auto f = FeatureIndex(2 * kShared + j);
        views.push_back({f, &q[j], 0, std::size_t(kShared + j)});
        n.created.push_back(created(LandmarkId(200 + j), q[j], f, kShared + j));
      }
      n.sample.features = featuresOf(pose_n, views, descriptors);
      change.insertions.push_back(std::move(n));
    }
    {
      KeyframeInsertion c = insertion(kCurrent, pose_c);
      std::vector<View> views;
      for (int j = 0; j < kShared; ++j) {
        views.push_back({FeatureIndex(j), &p[j], 0, std::size_t(j)});
        c.created.push_back(created(LandmarkId(100 + j), p[j], FeatureIndex(j), j));
      }
      for (int j = 0; j < kOwn; ++j) {
        views.push_back({FeatureIndex(kShared + j), &q[j], 0, std::size_t(kShared + j)});
        c.observed.push_back({FeatureIndex(kShared + j), LandmarkId(200 + j), 0});
      }
      c.sample.features = featuresOf(pose_c, views, descriptors);
      change.insertions.push_back(std::move(c));
    }
    store->apply(change);
  }

  static KeyframeInsertion insertion(SampleId id, const SE3& pose) {
    KeyframeInsertion in;
    in.sample.id = id;
    in.sample.stamp = static_cast<double>(id.value);
    in.sample.T_world_camera = pose;
    return in;
  }
  NewLandmark created(LandmarkId id, const Eigen::Vector3d& position, FeatureIndex feature,
                      int descriptor) const {
    NewLandmark created;
    created.landmark.id = id;
    created.landmark.position_world = position;
    created.landmark.descriptor = descriptors.row(descriptor).clone();
    created.feature = feature;
    return created;
  }

  std::vector<Eigen::Vector3d> p, q;
  cv::Mat descriptors;
  std::shared_ptr<KeyframeMapStore> store = std::make_shared<KeyframeMapStore>(KeyframeMapStore::Options{});
};

TEST(LoopCloser, LinksTheNeighbourhoodOnlyToKeyframesOutsideIt) {
  const SharedNeighbourhoodScene scene;
  {
    const auto map = scene.store->snapshot();
    const auto current = map->value.keyframe(SharedNeighbourhoodScene::kCurrent);
    ASSERT_EQ(current->covisible.size(), 1u);
    ASSERT_EQ(current->covisible[0].id, SharedNeighbourhoodScene::kNeighbour);
    const auto loop = map->value.keyframe(SharedNeighbourhoodScene::kLoop);
    ASSERT_EQ(loop->covisible.size(), 1u);
    ASSERT_EQ(loop->covisible[0].id, SharedNeighbourhoodScene::kNeighbour);
  }

  LoopClosingSlots slots;
  slots.vocabulary = std::make_shared<NoWords>();
  slots.database = std::make_shared<KeyframeIndexStore>();
  slots.database_query = std::make_shared<InvertedIndexLookup>();
  slots.detector = std::make_shared<FixedHypothesis>(SharedNeighbourhoodScene::kLoop);
  slots.verifier = std::make_shared<MapPoseVerifier>();
  slots.fuser = std::make_shared<LandmarkFuser>(LandmarkFuser::Options{});
  auto graph = std::make_shared<RecordingGraphOptimizer>();
  slots.graph_optimizer = graph;
  LoopClosingSettings settings;
  settings.min_map_keyframes = 0;
  std::vector<MapChange> corrections;
  LoopCloser closer(std::move(slots), settings, MappingCamera{kCamera, 40.0, 0.08}, scene.store,
                    [&](MapChange change) { corrections.push_back(std::move(change)); });

  // Before the fix, N was offered the loop landmarks it observes, matched them to its octave-0 copies of the
  // corners and was linked to itself (and C to N): the essential graph aborted the process here.
  ASSERT_TRUE(closer.process(SharedNeighbourhoodScene::kCurrent));
  ASSERT_EQ(corrections.size(), 1u);
  const std::set<SampleId> neighbourhood{SharedNeighbourhoodScene::kCurrent,
                                         SharedNeighbourhoodScene::kNeighbour};
  ASSERT_FALSE(graph->edges.empty());
  for (const C6SampleSample& edge : graph->edges) {
    EXPECT_NE(edge.from, edge.to);
    EXPECT_TRUE(neighbourhood.count(edge.from)) << edge.from.value << " -> " << edge.to.value;
    EXPECT_FALSE(neighbourhood.count(edge.to)) << edge.from.value << " -> " << edge.to.value;
  }
  // C's duplicates are still fused into the loop side's landmarks; N gains no observation of a landmark it
  // observes already.
  const MapChange& correction = corrections.front();
  EXPECT_EQ(correction.fusions.size(), std::size_t(SharedNeighbourhoodScene::kShared));
  for (const C4LandmarkLandmark& fusion : correction.fusions)
    EXPECT_EQ(fusion.replaced.value, fusion.kept.value + 100);
  EXPECT_TRUE(correction.added_observations.empty());
  const auto reports = closer.loopClosureReports();
  ASSERT_EQ(reports.size(), 1u);
  EXPECT_EQ(reports[0].loop_edges, 0);
}

TEST(LoopCloser, RefusesACorrectionTheDriftCannotExplain) {
  const SharedNeighbourhoodScene scene;
  const auto run = [&](const SE3& offset) {
    LoopClosingSlots slots;
    slots.vocabulary = std::make_shared<NoWords>();
    slots.database = std::make_shared<KeyframeIndexStore>();
    slots.database_query = std::make_shared<InvertedIndexLookup>();
    slots.detector = std::make_shared<FixedHypothesis>(SharedNeighbourhoodScene::kLoop);
    slots.verifier = std::make_shared<OffsetVerifier>(offset);
    slots.fuser = std::make_shared<LandmarkFuser>(LandmarkFuser::Options{});
    slots.graph_optimizer = std::make_shared<RecordingGraphOptimizer>();
    LoopClosingSettings settings;
    settings.min_map_keyframes = 0;
    int corrections = 0;
    LoopCloser closer(std::move(slots), settings, MappingCamera{kCamera, 40.0, 0.08}, scene.store,
                      [&](MapChange) { ++corrections; });
    const bool closed = closer.process(SharedNeighbourhoodScene::kCurrent);
    EXPECT_EQ(corrections, closed ? 1 : 0);
    return std::pair{closed, closer.implausibleLoops()};
  };
  // The keyframes are centimetres apart: 5 cm and 2 degrees of drift can be, 1.5 m or 30 degrees cannot.
  EXPECT_EQ(run(SE3(so3Exp(Eigen::Vector3d(0, 0.035, 0)), Eigen::Vector3d(0.05, 0, 0))),
            (std::pair<bool, std::uint64_t>{true, 0}));
  EXPECT_EQ(run(SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(1.5, 0, 0))),
            (std::pair<bool, std::uint64_t>{false, 1}));
  EXPECT_EQ(run(SE3(so3Exp(Eigen::Vector3d(0, 0.52, 0)), Eigen::Vector3d::Zero())),
            (std::pair<bool, std::uint64_t>{false, 1}));
}

}  // namespace
}  // namespace modslam
