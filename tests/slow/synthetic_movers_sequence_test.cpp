// The dynamic-scene acceptance sequence as other tests load it: the synthetic loop, 600 frames at 30 Hz,
// RGB-D, noise 1, with 3 walking movers. Its coverage file must show movers hiding up to half the image, and
// frames the movers do not reach must be exactly those of the same sequence without movers.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "tests/support/synthetic_sequences.hpp"

namespace modslam {
namespace {

struct CoverageLine {
  std::string stamp;
  double fraction = 0;
};

std::vector<CoverageLine> readCoverage(const std::filesystem::path& path) {
  std::ifstream file(path);
  std::vector<CoverageLine> result;
  for (std::string line; std::getline(file, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    CoverageLine entry;
    fields >> entry.stamp >> entry.fraction;
    result.push_back(entry);
  }
  return result;
}

TEST(SyntheticMoversSequence, LoopWithThreeMoversCoversUpToHalfTheImage) {
  const auto dynamic = testing::cachedSyntheticSequence("loop", 600, false, 1.0, 0, 3);
  const auto coverage = readCoverage(dynamic / "mover_coverage.txt");
  ASSERT_EQ(coverage.size(), 600u);
  double peak = 0, mean = 0;
  for (const CoverageLine& line : coverage) {
    peak = std::max(peak, line.fraction);
    mean += line.fraction / coverage.size();
  }
  ::testing::Test::RecordProperty("peak_coverage", std::to_string(peak));
  ::testing::Test::RecordProperty("mean_coverage", std::to_string(mean));
  EXPECT_GE(peak, 0.40);
  EXPECT_LE(peak, 0.52);

  // Where no mover is in view the images are those of the static sequence, noise included: the movers
  // change nothing but what they cover.
  const auto still = testing::cachedSyntheticSequence("loop", 600, false);
  int compared = 0;
  for (const CoverageLine& line : coverage) {
    if (line.fraction > 0) continue;
    for (const char* folder : {"rgb", "depth"}) {
      const std::string name = std::string(folder) + "/" + line.stamp + ".png";
      const cv::Mat a = cv::imread((dynamic / name).string(), cv::IMREAD_UNCHANGED);
      const cv::Mat b = cv::imread((still / name).string(), cv::IMREAD_UNCHANGED);
      ASSERT_FALSE(a.empty() || b.empty()) << name;
      EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0) << name;
    }
    ++compared;
  }
  EXPECT_GT(compared, 30);
}

}  // namespace
}  // namespace modslam
