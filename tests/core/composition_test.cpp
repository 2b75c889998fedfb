#include "core/composition/composition.hpp"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "core/composition/component_registry.hpp"

namespace modslam {
namespace {

struct GreyImage {
  int width = 0;
};

using ExtractorSlot = FComponent<GreyImage>;

// Two interchangeable F components for the same slot: the composition picks one by name.
class GridExtractor : public ExtractorSlot {
 public:
  explicit GridExtractor(Parameters& p)
      : cells_(p.get<int>(
            "cells", 4, [](const int& v) { return v > 0; }, "a positive number")) {}
  FeatureSet extract(const GreyImage& image) override {
    FeatureSet set;
    set.descriptor_kind = DescriptorKind{"grid", 128, DescriptorMetric::kHamming};
    set.keypoints.resize(static_cast<std::size_t>(cells_ * image.width));
    return set;
  }

 private:
  int cells_;
};

class NullExtractor : public ExtractorSlot {
 public:
  explicit NullExtractor(Parameters&) {}
  FeatureSet extract(const GreyImage&) override { return {}; }
};

ComponentRegistry testRegistry() {
  ComponentRegistry registry;
  registry.add<ExtractorSlot, GridExtractor>("grid_extractor", "one feature per grid cell");
  registry.add<ExtractorSlot, NullExtractor>("null_extractor", "no features");
  return registry;
}

TEST(Composition, BuildsTheNamedComponentWithItsParameters) {
  auto composition = Composition::parse(R"(
composition: test
tracking:
  extractor: {component: grid_extractor, params: {cells: 3}}
)");
  const auto registry = testRegistry();
  auto extractor = registry.create<ExtractorSlot>(composition.slot("tracking", "extractor"));
  EXPECT_EQ(extractor->extract(GreyImage{10}).size(), 30u);
  EXPECT_NO_THROW(composition.finish());
  EXPECT_EQ(composition.name(), "test");
}

TEST(Composition, SwappingTheComponentNeedsOnlyTheYaml) {
  auto composition = Composition::parse("tracking:\n  extractor: {component: null_extractor}\n");
  auto extractor = testRegistry().create<ExtractorSlot>(composition.slot("tracking", "extractor"));
  EXPECT_EQ(extractor->extract(GreyImage{10}).size(), 0u);
}

std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Composition, UnknownComponentNamesTheKeyAndTheAlternatives) {
  auto composition = Composition::parse("tracking:\n  extractor: {component: orb_extractr}\n");
  const auto message =
      errorOf([&] { testRegistry().create<ExtractorSlot>(composition.slot("tracking", "extractor")); });
  EXPECT_NE(message.find("tracking.extractor.component"), std::string::npos) << message;
  EXPECT_NE(message.find("orb_extractr"), std::string::npos) << message;
  EXPECT_NE(message.find("grid_extractor"), std::string::npos) << message;
}

TEST(Composition, MisspeltParameterIsRejected) {
  auto composition =
      Composition::parse("tracking:\n  extractor: {component: grid_extractor, params: {cels: 3}}\n");
  const auto message =
      errorOf([&] { testRegistry().create<ExtractorSlot>(composition.slot("tracking", "extractor")); });
  EXPECT_NE(message.find("tracking.extractor.params.cels"), std::string::npos) << message;
}

TEST(Composition, InvalidParameterValueIsRejected) {
  auto composition =
      Composition::parse("tracking:\n  extractor: {component: grid_extractor, params: {cells: -2}}\n");
  const auto message =
      errorOf([&] { testRegistry().create<ExtractorSlot>(composition.slot("tracking", "extractor")); });
  EXPECT_NE(message.find("tracking.extractor.params.cells: must be a positive number"), std::string::npos)
      << message;
  auto wrong_type =
      Composition::parse("tracking:\n  extractor: {component: grid_extractor, params: {cells: many}}\n");
  EXPECT_NE(errorOf([&] {
              testRegistry().create<ExtractorSlot>(wrong_type.slot("tracking", "extractor"));
            }).find("wrong type"),
            std::string::npos);
}

TEST(Composition, UnusedSectionsAndSlotsAreReported) {
  auto composition = Composition::parse(R"(
tracking:
  extractor: {component: grid_extractor}
  extra_slot: {component: grid_extractor}
mappping: {}
)");
  composition.slot("tracking", "extractor");
  const auto message = errorOf([&] { composition.finish(); });
  EXPECT_NE(message.find("tracking.extra_slot"), std::string::npos) << message;
  EXPECT_NE(message.find("mappping"), std::string::npos) << message;
}

TEST(Composition, MissingSlotAndMalformedSlot) {
  auto composition = Composition::parse("tracking:\n  extractor: {params: {cells: 2}}\n");
  EXPECT_NE(errorOf([&] { composition.slot("tracking", "extractor"); }).find("needs 'component"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { composition.slot("tracking", "matcher"); }).find("tracking.matcher"),
            std::string::npos);
}

TEST(ComponentRegistry, DuplicateRegistrationThrows) {
  auto registry = testRegistry();
  EXPECT_THROW((registry.add<ExtractorSlot, NullExtractor>("null_extractor", "again")), ConfigError);
  EXPECT_EQ(registry.names<ExtractorSlot>().size(), 2u);
}

}  // namespace
}  // namespace modslam

namespace modslam {
namespace {

TEST(Composition, ExtendsOverridesKeyByKeyAndReplacesSwappedSlots) {
  const auto dir = std::filesystem::temp_directory_path() / "modslam_composition_extends";
  std::filesystem::create_directories(dir / "configs");
  {
    std::ofstream base(dir / "base.yaml");
    base << "composition: base\n"
            "tracking:\n"
            "  extractor: {component: grid_extractor, params: {cells: 3}}\n"
            "  other: {component: grid_extractor, params: {cells: 2}}\n";
    std::ofstream child(dir / "configs" / "child.yaml");
    child << "extends: ../base.yaml\n"
             "tracking:\n"
             "  extractor: {params: {cells: 5}}\n"
             "  other: {component: null_extractor}\n";
  }
  auto composition = Composition::load(dir / "configs" / "child.yaml");
  const auto registry = testRegistry();
  EXPECT_EQ(composition.name(), "base");
  EXPECT_EQ(
      registry.create<ExtractorSlot>(composition.slot("tracking", "extractor"))->extract(GreyImage{2}).size(),
      10u);
  // The swapped slot does not inherit the base's parameters (null_extractor would reject `cells`).
  EXPECT_NO_THROW(registry.create<ExtractorSlot>(composition.slot("tracking", "other")));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace modslam
