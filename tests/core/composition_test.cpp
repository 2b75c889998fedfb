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

namespace modslam {
namespace {

// A scratch directory of YAML files for the `extends` tests, removed afterwards.
class YamlFiles {
 public:
  explicit YamlFiles(const std::string& name)
      : dir_(std::filesystem::temp_directory_path() / ("modslam_composition_" + name)) {
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  ~YamlFiles() { std::filesystem::remove_all(dir_); }
  YamlFiles(const YamlFiles&) = delete;
  YamlFiles& operator=(const YamlFiles&) = delete;

  std::filesystem::path write(const std::string& name, const std::string& text) const {
    const auto path = dir_ / name;
    std::filesystem::create_directories(path.parent_path());
    std::ofstream(path) << text;
    return path;
  }
  std::filesystem::path path(const std::string& name) const { return dir_ / name; }

 private:
  std::filesystem::path dir_;
};

int cellsOf(Composition& composition, const std::string& slot) {
  return static_cast<int>(
      testRegistry().create<ExtractorSlot>(composition.slot("tracking", slot))->extract(GreyImage{1}).size());
}

TEST(Composition, ExtendsSeveralBasesMergesThemInOrderThenTheFileItself) {
  const YamlFiles files("extends_list");
  files.write("a.yaml",
              "composition: a\n"
              "tracking:\n"
              "  extractor: {component: grid_extractor, params: {cells: 3}}\n"
              "  other: {component: grid_extractor, params: {cells: 2}}\n"
              "  third: {component: grid_extractor, params: {cells: 2}}\n");
  files.write("b.yaml", "tracking:\n  extractor: {params: {cells: 5}}\n  third: {params: {cells: 7}}\n");
  files.write("c.yaml", "tracking:\n  other: {component: null_extractor}\n");
  auto child = Composition::load(files.write("configs/child.yaml",
                                             "extends: [../a.yaml, ../b.yaml, ../c.yaml]\n"
                                             "tracking:\n  third: {params: {cells: 9}}\n"));
  EXPECT_EQ(child.name(), "a");
  EXPECT_EQ(cellsOf(child, "extractor"), 5);  // b over a
  EXPECT_EQ(cellsOf(child, "other"), 0);      // c swapped the component: a's `cells` is gone with it
  EXPECT_EQ(cellsOf(child, "third"), 9);      // the file's own keys over every base

  auto reversed =
      Composition::load(files.write("configs/reversed.yaml", "extends: [../b.yaml, ../a.yaml]\n"));
  EXPECT_EQ(cellsOf(reversed, "extractor"), 3);  // a, listed last, wins
}

TEST(Composition, ExtendsSharingABaseIsNoCycle) {
  const YamlFiles files("extends_diamond");
  files.write("shared.yaml", "tracking:\n  extractor: {component: grid_extractor, params: {cells: 3}}\n");
  files.write("left.yaml", "extends: shared.yaml\ncomposition: left\n");
  files.write("right.yaml", "extends: shared.yaml\ntracking:\n  extractor: {params: {cells: 4}}\n");
  auto both = Composition::load(files.write("both.yaml", "extends: [left.yaml, right.yaml]\n"));
  EXPECT_EQ(both.name(), "left");
  EXPECT_EQ(cellsOf(both, "extractor"), 4);
}

TEST(Composition, ExtendsCycleIsRefusedNamingTheFiles) {
  const YamlFiles files("extends_cycle");
  files.write("a.yaml", "extends: [b.yaml]\n");
  files.write("b.yaml", "extends: [c.yaml, ./a.yaml]\n");  // another spelling of a.yaml
  files.write("c.yaml", "composition: c\n");
  const auto message = errorOf([&] { Composition::load(files.write("start.yaml", "extends: a.yaml\n")); });
  EXPECT_NE(message.find("'extends' cycle"), std::string::npos) << message;
  EXPECT_NE(message.find("a.yaml -> "), std::string::npos) << message;
  EXPECT_NE(message.find("b.yaml -> "), std::string::npos) << message;
  EXPECT_EQ(message.find("c.yaml"), std::string::npos) << message;  // not on the cycle

  const auto itself = errorOf([&] { Composition::load(files.write("self.yaml", "extends: [self.yaml]\n")); });
  EXPECT_NE(itself.find("'extends' cycle"), std::string::npos) << itself;
}

// "f<i>.yaml". Strings here are built by appending: GCC 12 at -O3 warns (-Wrestrict, a false positive) on
// "literal" + std::to_string(i).
std::string numberedFile(int i) {
  std::string name = "f";
  name += std::to_string(i);
  name += ".yaml";
  return name;
}

TEST(Composition, ExtendsChainOfMoreThanNineFilesIsRefused) {
  const YamlFiles files("extends_depth");
  files.write("f9.yaml", "composition: deep\n");
  for (int i = 0; i < 9; ++i) {
    std::string text = "extends: ";
    text += numberedFile(i + 1);
    files.write(numberedFile(i), text);
  }
  EXPECT_EQ(Composition::load(files.path("f1.yaml")).name(), "deep");               // 9 files
  const auto message = errorOf([&] { Composition::load(files.path("f0.yaml")); });  // 10 files
  EXPECT_NE(message.find("too deep"), std::string::npos) << message;
}

TEST(Composition, ExtendsErrorsNameTheFileThatSaysExtends) {
  const YamlFiles files("extends_errors");
  const auto missing =
      errorOf([&] { Composition::load(files.write("child.yaml", "extends: [missing.yaml]\n")); });
  EXPECT_NE(missing.find("missing.yaml: cannot open composition file"), std::string::npos) << missing;
  EXPECT_NE(missing.find("child.yaml"), std::string::npos) << missing;
  for (const char* wrong : {"extends: []\n", "extends: {base: a.yaml}\n", "extends: [[a.yaml]]\n"}) {
    const auto message = errorOf([&] { Composition::load(files.write("wrong.yaml", wrong)); });
    EXPECT_NE(message.find("wrong.yaml: 'extends' must name a file or a list of files"), std::string::npos)
        << wrong << message;
  }
}

// The shipped compositions: both read the frame's features from the one `features` block of
// bringup/compositions/features.yaml, and a camera config's override of it reaches either.
const std::filesystem::path kBringup = std::filesystem::path(MODSLAM_SOURCE_DIR) / "bringup";
const char* const kSharedSlots[] = {"extractor", "rgbd_depth", "stereo_depth", "matcher", "pose"};

TEST(SharedFeatures, BothCompositionsResolveTheirFeatureSlotsFromTheOneBlock) {
  auto shared = Composition::load(kBringup / "compositions/features.yaml");
  auto orbslam2 = Composition::load(kBringup / "compositions/orbslam2.yaml");
  auto rtabmap = Composition::load(kBringup / "compositions/rtabmap.yaml");
  EXPECT_EQ(orbslam2.name(), "orbslam2");
  EXPECT_EQ(rtabmap.name(), "rtabmap");
  for (const char* slot : kSharedSlots) {
    const SlotConfig block = shared.slot("features", slot);
    EXPECT_EQ(orbslam2.slot("features", slot).component, block.component) << slot;
    EXPECT_EQ(rtabmap.slot("features", slot).component, block.component) << slot;
    const YAML::Node params = shared.raw("features")[slot]["params"];
    EXPECT_EQ(YAML::Dump(orbslam2.raw("features")[slot]["params"]), YAML::Dump(params)) << slot;
    EXPECT_EQ(YAML::Dump(rtabmap.raw("features")[slot]["params"]), YAML::Dump(params)) << slot;
  }
  EXPECT_EQ(shared.slot("features", "extractor").component, "orb_extractor");
  EXPECT_EQ(YAML::Dump(orbslam2.raw("features")), YAML::Dump(rtabmap.raw("features")));

  // Defined once: neither composition file has a copy of its own, in the shared section or its group's.
  for (const auto& [file, group] :
       {std::pair{"orbslam2.yaml", "tracking"}, std::pair{"rtabmap.yaml", "odometry"}}) {
    const YAML::Node text = YAML::LoadFile((kBringup / "compositions" / file).string());
    EXPECT_FALSE(text["features"]) << file;
    ASSERT_TRUE(text[group]) << file;
    for (const char* slot : kSharedSlots)
      EXPECT_FALSE(text[group][slot]) << file << ": " << group << "." << slot;
  }
}

TEST(SharedFeatures, ACameraConfigsOverrideReachesBothCompositions) {
  auto orbslam2 = Composition::load(kBringup / "config/7scenes_brisk.yaml");
  auto rtabmap = Composition::load(kBringup / "config/7scenes_rtabmap_brisk.yaml");
  auto brisk = Composition::load(kBringup / "compositions/features_brisk.yaml");
  auto defaults = Composition::load(kBringup / "compositions/features.yaml");
  EXPECT_EQ(orbslam2.name(), "orbslam2");
  EXPECT_EQ(rtabmap.name(), "rtabmap");
  for (Composition* c : {&orbslam2, &rtabmap}) {
    EXPECT_EQ(c->slot("features", "extractor").component, "brisk_extractor") << c->origin();
    EXPECT_EQ(YAML::Dump(c->raw("features")["extractor"]), YAML::Dump(brisk.raw("features")["extractor"]))
        << c->origin();
    // The override swaps the extractor only.
    for (const char* slot : {"rgbd_depth", "stereo_depth", "matcher", "pose"})
      EXPECT_EQ(YAML::Dump(c->raw("features")[slot]), YAML::Dump(defaults.raw("features")[slot]))
          << c->origin() << slot;
  }

  // A parameter override (EuRoC's 1200 features) reaches both compositions alike too.
  auto euroc = Composition::load(kBringup / "config/euroc.yaml");
  auto euroc_rtabmap = Composition::load(kBringup / "config/euroc_rtabmap.yaml");
  EXPECT_EQ(euroc.raw("features")["extractor"]["params"]["features"].as<int>(), 1200);
  EXPECT_EQ(YAML::Dump(euroc.raw("features")), YAML::Dump(euroc_rtabmap.raw("features")));
  EXPECT_EQ(euroc.raw("features")["extractor"]["params"]["levels"].as<int>(),
            8);  // the rest: features.yaml's
}

}  // namespace
}  // namespace modslam
