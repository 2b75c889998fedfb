#include "components/features/brisk_extractor.hpp"

#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "components/component_catalogue.hpp"
#include "core/composition/component_registry.hpp"
#include "core/composition/parameters.hpp"
#include "tests/support/extractor_checks.hpp"
#include "tests/support/textured_image.hpp"

namespace modslam {
namespace {

const cv::Mat& image() {
  static const cv::Mat textured = testing::texturedImage({640, 480}, 1);
  return textured;
}

TEST(BriskExtractor, GivesBrisk512FeaturesInTheImage) {
  BriskExtractor extractor(BriskExtractorOptions{});
  testing::expectWellFormedFeatures(extractor, image(), kBriskDescriptorKind, 1000);
  EXPECT_EQ(kBriskDescriptorKind.bytes(), 64);
  const FeatureSet f = extractor.extract(ImageFeatureInput{image(), nullptr});
  EXPECT_EQ(f.pyramid.levels, 6);
  EXPECT_FLOAT_EQ(f.pyramid.scale_factor, std::sqrt(2.0f));
  EXPECT_GE(f.size(), 950u);
}

TEST(BriskExtractor, UndistortsKeypointsWithTheCamera) {
  BriskExtractor extractor(BriskExtractorOptions{});
  testing::expectUndistortedWithTheCamera(extractor, testing::texturedImage({640, 480}, 11));
}

TEST(BriskExtractor, CapsAndSpreadsTheFeatures) {
  BriskExtractorOptions options;
  options.features = 200;
  BriskExtractor extractor(options);
  testing::expectCappedAndSpread(extractor, image(), 200, options.cell_size);
}

TEST(BriskExtractor, IsDeterministic) {
  BriskExtractor first(BriskExtractorOptions{}), second(BriskExtractorOptions{});
  testing::expectDeterministic(first, second, image());
}

// The same texture at half the resolution: a matched feature's scale is twice as coarse in the full image,
// two levels of factor sqrt(2).
TEST(BriskExtractor, OctavesFollowTheImageScale) {
  BriskExtractor extractor(BriskExtractorOptions{});
  const testing::HalfScaleMatches m = testing::matchAgainstHalfScale(extractor, image());
  ASSERT_GE(m.matches, 30u);
  EXPECT_NEAR(m.median_scale_ratio, 2.0, 0.3);
  EXPECT_EQ(m.median_level_difference, 2.0);
}

TEST(BriskExtractor, IsInTheCatalogueAndChecksItsParameters) {
  SlotConfig slot{"features.extractor", "brisk_extractor",
                  Parameters(YAML::Load("{features: 500, threshold: 25, octaves: 2}"), "features.extractor")};
  const auto extractor = builtinComponents().create<FComponent<ImageFeatureInput>>(slot);
  ASSERT_NE(extractor, nullptr);
  EXPECT_EQ(extractor->producedDescriptors(), kBriskDescriptorKind);
  EXPECT_LE(extractor->extract(ImageFeatureInput{image(), nullptr}).size(), 500u);

  Parameters bad(YAML::Load("{threshold: 0}"), "features.extractor");
  try {
    BriskExtractor rejected(bad);
    FAIL() << "threshold 0 was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("features.extractor.threshold"), std::string::npos) << e.what();
  }
  BriskExtractorOptions options;
  options.octaves = -1;
  EXPECT_THROW(BriskExtractor{options}, std::invalid_argument);
}

}  // namespace
}  // namespace modslam
