// The start-up descriptor contract: each thread group, where it assembles its slots, refuses a composition
// whose components cannot take the extractor's descriptors, naming the slot, before any frame.
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "components/features/orb_descriptor.hpp"
#include "components/loop_closing/rigid_loop_verifier.hpp"
#include "components/mapping/landmark_fuser.hpp"
#include "components/place_recognition/incremental_vocabulary.hpp"
#include "components/tracking/projection_matcher.hpp"
#include "services/loop_closing/loop_closer.hpp"
#include "services/mapping/local_mapper.hpp"
#include "services/tracking/tracker.hpp"
#include "tests/support/wide_descriptors.hpp"

namespace modslam {
namespace {

// A built-in component that takes 512-bit descriptors only, as one written for a single extractor would.
template <class Base>
class Binary512Only : public Base {
 public:
  explicit Binary512Only(Parameters& p) : Base(p) {}
  std::string descriptorRefusal(const DescriptorKind& kind) const override {
    return kind == testing::kBinary512 ? "" : "takes binary512 descriptors only, not " + describe(kind);
  }
};

// An extractor that does not say what it produces.
class SilentExtractor : public FComponent<ImageFeatureInput> {
 public:
  explicit SilentExtractor(Parameters&) {}
  FeatureSet extract(const ImageFeatureInput&) override { return {}; }
};

ComponentRegistry registryWithRefusingComponents() {
  ComponentRegistry registry;
  registerBuiltinComponents(registry);
  registry.add<CComponent<ProjectionMatchInput, C2FeatureLandmark>, Binary512Only<ProjectionMatcher>>(
      "binary512_matcher", "test: a projection matcher for 512-bit descriptors");
  registry.add<CComponent<LandmarkFusionInput, C2FeatureLandmark>, Binary512Only<LandmarkFuser>>(
      "binary512_fuser", "test: a fuser for 512-bit descriptors");
  registry.add<CComponent<LoopVerificationInput, C6SampleSample>, Binary512Only<RigidLoopVerifier>>(
      "binary512_verifier", "test: a loop verifier for 512-bit descriptors");
  registry.add<VisualVocabulary, Binary512Only<IncrementalVocabulary>>(
      "binary512_vocabulary", "test: a vocabulary of 512-bit words, as a trained DBoW2 file is");
  registry.add<FComponent<ImageFeatureInput>, SilentExtractor>("silent_extractor",
                                                               "test: names no descriptors");
  return registry;
}

std::string trackingYaml(const std::string& extractor, const std::string& matcher) {
  return "features:\n"
         "  extractor: {component: " +
         extractor +
         "}\n"
         "  rgbd_depth: {component: rgbd_depth_association}\n"
         "  matcher: {component: " +
         matcher +
         "}\n"
         "  pose: {component: ceres_pose_optimizer}\n"
         "tracking:\n"
         "  motion: {component: constant_velocity}\n"
         "  relocalizer: {component: pnp_relocalizer}\n"
         "  landmarks: {component: depth_landmark_creator}\n"
         "  keyframes: {component: orbslam_keyframe_policy}\n";
}

const CameraCalibration kRgbd = RgbdCamera(PinholeCamera(640, 480, 525.0, 525.0, 319.5, 239.5));

// The ConfigError message when `assemble` throws one; fails the test when it does not.
template <class Assemble>
std::string refusal(Assemble assemble) {
  try {
    assemble();
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "the group was assembled";
  return {};
}

TEST(DescriptorContract, TheTrackingGroupRefusesAMatcherThatCannotTakeTheExtractorsDescriptors) {
  const ComponentRegistry registry = registryWithRefusingComponents();
  Composition accepted = Composition::parse(trackingYaml("orb_extractor", "projection_matcher"));
  EXPECT_NO_THROW(TrackingSlots::fromComposition(accepted, registry, kRgbd));

  Composition refused = Composition::parse(trackingYaml("orb_extractor", "binary512_matcher"));
  const std::string message = refusal([&] { TrackingSlots::fromComposition(refused, registry, kRgbd); });
  EXPECT_NE(message.find("features.matcher (binary512_matcher) cannot take orb256 (256-bit binary, Hamming) "
                         "descriptors: takes binary512 descriptors only"),
            std::string::npos)
      << message;
}

TEST(DescriptorContract, AnExtractorThatNamesNoDescriptorsIsRefused) {
  const ComponentRegistry registry = registryWithRefusingComponents();
  Composition composition = Composition::parse(trackingYaml("silent_extractor", "projection_matcher"));
  const std::string message = refusal([&] { TrackingSlots::fromComposition(composition, registry, kRgbd); });
  EXPECT_NE(message.find("features.extractor (silent_extractor) does not name the descriptors"),
            std::string::npos)
      << message;
}

TEST(DescriptorContract, TheMappingGroupChecksItsSlotsAgainstTheExtractorsDescriptors) {
  const ComponentRegistry registry = registryWithRefusingComponents();
  const std::string section =
      "mapping:\n"
      "  store: {component: keyframe_map_store}\n"
      "  fuser: {component: binary512_fuser}\n";
  Composition wide = Composition::parse(section);
  EXPECT_NO_THROW(MappingSlots::fromComposition(wide, registry, testing::kBinary512));
  // Insertion-only mapping leaves the fuser out but still checks it: the composition is the same.
  Composition orb = Composition::parse(section);
  const std::string message =
      refusal([&] { MappingSlots::fromComposition(orb, registry, kOrbDescriptorKind, true); });
  EXPECT_NE(message.find("mapping.fuser (binary512_fuser) cannot take orb256"), std::string::npos) << message;
}

std::string loopClosingSection(const std::string& vocabulary, const std::string& verifier) {
  return "loop_closing:\n"
         "  vocabulary: {component: " +
         vocabulary +
         "}\n"
         "  database: {component: inverted_index_keyframe_store}\n"
         "  database_query: {component: inverted_index_lookup}\n"
         "  detector: {component: covisibility_consistent_loop_detector}\n"
         "  verifier: {component: " +
         verifier +
         "}\n"
         "  graph_optimizer: {component: ceres_essential_graph_optimizer}\n";
}

TEST(DescriptorContract, TheLoopClosingGroupChecksItsVerifier) {
  const ComponentRegistry registry = registryWithRefusingComponents();
  Composition composition =
      Composition::parse(loopClosingSection("incremental_vocabulary", "binary512_verifier"));
  const std::string message =
      refusal([&] { LoopClosingSlots::fromComposition(composition, registry, kOrbDescriptorKind); });
  EXPECT_NE(message.find("loop_closing.verifier (binary512_verifier) cannot take orb256"), std::string::npos)
      << message;
}

TEST(DescriptorContract, TheLoopClosingGroupChecksItsVocabulary) {
  const ComponentRegistry registry = registryWithRefusingComponents();
  Composition orb = Composition::parse(loopClosingSection("binary512_vocabulary", "rigid_loop_verifier"));
  const std::string message =
      refusal([&] { LoopClosingSlots::fromComposition(orb, registry, kOrbDescriptorKind); });
  EXPECT_NE(message.find("loop_closing.vocabulary (binary512_vocabulary) cannot take orb256"),
            std::string::npos)
      << message;
  Composition wide = Composition::parse(loopClosingSection("binary512_vocabulary", "rigid_loop_verifier"));
  EXPECT_NO_THROW(LoopClosingSlots::fromComposition(wide, registry, testing::kBinary512));
}

}  // namespace
}  // namespace modslam
