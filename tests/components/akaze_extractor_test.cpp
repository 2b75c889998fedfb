#include "components/features/akaze_extractor.hpp"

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

TEST(AkazeExtractor, GivesAkaze512FeaturesInTheImage) {
  AkazeExtractor extractor(AkazeExtractorOptions{});
  testing::expectWellFormedFeatures(extractor, image(), kAkazeDescriptorKind, 1000);
  EXPECT_EQ(kAkazeDescriptorKind.bytes(), 61);  // 486 bits and two zero padding bits (checked above)
  const FeatureSet f = extractor.extract(ImageFeatureInput{image(), nullptr});
  EXPECT_EQ(f.pyramid.levels, 16);
  EXPECT_FLOAT_EQ(f.pyramid.scale_factor, std::pow(2.0f, 0.25f));
  EXPECT_GE(f.size(), 950u);
}

TEST(AkazeExtractor, UndistortsKeypointsWithTheCamera) {
  AkazeExtractor extractor(AkazeExtractorOptions{});
  testing::expectUndistortedWithTheCamera(extractor, testing::texturedImage({640, 480}, 11));
}

TEST(AkazeExtractor, CapsAndSpreadsTheFeatures) {
  AkazeExtractorOptions options;
  options.features = 200;
  AkazeExtractor extractor(options);
  testing::expectCappedAndSpread(extractor, image(), 200, options.cell_size);
}

TEST(AkazeExtractor, IsDeterministic) {
  AkazeExtractor first(AkazeExtractorOptions{}), second(AkazeExtractorOptions{});
  testing::expectDeterministic(first, second, image());
}

// The same texture at half the resolution: a matched feature's scale is twice as coarse in the full image,
// four levels of factor 2^(1/4).
TEST(AkazeExtractor, OctavesFollowTheImageScale) {
  AkazeExtractor extractor(AkazeExtractorOptions{});
  const testing::HalfScaleMatches m = testing::matchAgainstHalfScale(extractor, image());
  ASSERT_GE(m.matches, 30u);
  EXPECT_NEAR(m.median_scale_ratio, 2.0, 0.3);
  EXPECT_EQ(m.median_level_difference, 4.0);
}

TEST(AkazeExtractor, IsInTheCatalogueAndChecksItsParameters) {
  SlotConfig slot{"features.extractor", "akaze_extractor",
                  Parameters(YAML::Load("{features: 500, threshold: 0.002, octaves: 3, sublevels: 4}"),
                             "features.extractor")};
  const auto extractor = builtinComponents().create<FComponent<ImageFeatureInput>>(slot);
  ASSERT_NE(extractor, nullptr);
  EXPECT_EQ(extractor->producedDescriptors(), kAkazeDescriptorKind);
  EXPECT_LE(extractor->extract(ImageFeatureInput{image(), nullptr}).size(), 500u);

  Parameters bad(YAML::Load("{threshold: 0}"), "features.extractor");
  try {
    AkazeExtractor rejected(bad);
    FAIL() << "threshold 0 was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("features.extractor.threshold"), std::string::npos) << e.what();
  }
  AkazeExtractorOptions options;
  options.octaves = 0;
  EXPECT_THROW(AkazeExtractor{options}, std::invalid_argument);
}

}  // namespace
}  // namespace modslam
