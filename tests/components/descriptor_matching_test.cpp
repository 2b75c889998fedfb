#include "components/features/descriptor_matching.hpp"

#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "components/features/orb_descriptor.hpp"
#include "tests/support/wide_descriptors.hpp"

namespace modslam {
namespace {

std::vector<std::uint8_t> randomBytes(int bytes, std::mt19937& engine) {
  std::vector<std::uint8_t> d(static_cast<std::size_t>(bytes));
  for (auto& byte : d)
    byte = static_cast<std::uint8_t>(engine() & 0xff);
  return d;
}

int bitByBitDistance(const std::vector<std::uint8_t>& a, const std::vector<std::uint8_t>& b) {
  int bits = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    for (int bit = 0; bit < 8; ++bit)
      bits += ((a[i] >> bit) & 1) != ((b[i] >> bit) & 1);
  return bits;
}

// 32 bytes (ORB), 61 (AKAZE's 486 bits: not a whole number of 64-bit words) and 64 (BRISK): the unrolled
// lengths and the general one.
TEST(HammingDistance, MatchesABitByBitCountForEveryLength) {
  std::mt19937 engine(42);
  for (const int bytes : {32, 61, 64}) {
    SCOPED_TRACE(bytes);
    for (int trial = 0; trial < 500; ++trial) {
      const auto a = randomBytes(bytes, engine), b = randomBytes(bytes, engine);
      ASSERT_EQ(hammingDistance(a.data(), b.data(), bytes), bitByBitDistance(a, b));
    }
    const std::vector<std::uint8_t> zeros(static_cast<std::size_t>(bytes), 0);
    const std::vector<std::uint8_t> ones(static_cast<std::size_t>(bytes), 0xff);
    EXPECT_EQ(hammingDistance(zeros.data(), zeros.data(), bytes), 0);
    EXPECT_EQ(hammingDistance(zeros.data(), ones.data(), bytes), 8 * bytes);
    // Every bit counts once, whichever 64-bit word or trailing byte it sits in.
    for (int bit = 0; bit < 8 * bytes; ++bit) {
      std::vector<std::uint8_t> one = zeros;
      one[static_cast<std::size_t>(bit / 8)] = static_cast<std::uint8_t>(1u << (bit % 8));
      ASSERT_EQ(hammingDistance(zeros.data(), one.data(), bytes), 1) << "bit " << bit;
      ASSERT_EQ(hammingDistance(one.data(), ones.data(), bytes), 8 * bytes - 1) << "bit " << bit;
    }
    // Unaligned rows: descriptors need not start on an 8-byte boundary.
    std::vector<std::uint8_t> packed = randomBytes(1 + 2 * bytes, engine);
    const std::vector<std::uint8_t> a(packed.begin() + 1, packed.begin() + 1 + bytes);
    const std::vector<std::uint8_t> b(packed.begin() + 1 + bytes, packed.end());
    EXPECT_EQ(hammingDistance(packed.data() + 1, packed.data() + 1 + bytes, bytes), bitByBitDistance(a, b));
  }
}

TEST(HammingDistance, AgreesWithOpenCvOnMatrixRows) {
  for (const int bytes : {32, 61, 64}) {
    cv::Mat a(10, bytes, CV_8UC1), b(10, bytes, CV_8UC1);
    cv::randu(a, 0, 256);
    cv::randu(b, 0, 256);
    for (int i = 0; i < 10; ++i)
      for (int j = 0; j < 10; ++j)
        EXPECT_EQ(hammingDistance(a.ptr<std::uint8_t>(i), b.ptr<std::uint8_t>(j), bytes),
                  cv::norm(a.row(i), b.row(j), cv::NORM_HAMMING));
  }
}

// The thresholds that were bit counts of ORB's 256 bits come back exactly from their fractions.
TEST(DistanceInBits, GivesTodaysOrbThresholdsFromTheirFractions) {
  EXPECT_EQ(distanceInBits(0.39, kOrbDescriptorKind), 100);
  EXPECT_EQ(distanceInBits(0.293, kOrbDescriptorKind), 75);
  EXPECT_EQ(distanceInBits(0.195, kOrbDescriptorKind), 50);
  EXPECT_EQ(distanceInBits(0.195, testing::kBinary512), 100);
  EXPECT_EQ(distanceInBits(0.195, testing::kBinary486), 95);
  EXPECT_TRUE(isDistanceFraction(1.0));
  EXPECT_FALSE(isDistanceFraction(0.0));
  EXPECT_FALSE(isDistanceFraction(50.0));
}

TEST(DescriptorChecks, NameWhatIsWrongWithARowMatrix) {
  FeatureSet features;
  features.descriptor_kind = testing::kBinary486;
  features.keypoints.resize(3);
  features.descriptors = cv::Mat(3, 61, CV_8UC1, cv::Scalar(0));
  EXPECT_EQ(binaryDescriptorProblem(features), "");
  FeatureSet orb = features;
  orb.descriptor_kind = kOrbDescriptorKind;  // 61 columns for a 32-byte kind
  EXPECT_NE(binaryDescriptorProblem(orb).find("row of 32 bytes"), std::string::npos)
      << binaryDescriptorProblem(orb);
  FeatureSet missing_row = features;
  missing_row.keypoints.resize(4);
  EXPECT_NE(binaryDescriptorProblem(missing_row), "");
  FeatureSet not_binary = features;
  not_binary.descriptor_kind = DescriptorKind{"none", 0, DescriptorMetric::kHamming};
  EXPECT_NE(binaryDescriptorProblem(not_binary).find("not binary"), std::string::npos);

  FeatureSet wide = orb;
  wide.descriptors = cv::Mat(3, 32, CV_8UC1, cv::Scalar(0));
  EXPECT_EQ(
      descriptorPairProblem(wide, "a", features, "b"),
      "a has orb256 (256-bit binary, Hamming) descriptors but b has binary486 (486-bit binary, Hamming)");
  EXPECT_EQ(descriptorPairProblem(features, "a", features, "b"), "");
}

TEST(DistinctiveDescriptor, IsTheOneClosestToTheRestAtAnyLength) {
  for (const int bytes : {32, 61, 64}) {
    SCOPED_TRACE(bytes);
    std::mt19937 engine(7);
    const std::vector<std::uint8_t> centre = randomBytes(bytes, engine);
    // Observations of one landmark: the centre with a few bits flipped each, plus one outlier.
    std::vector<std::vector<std::uint8_t>> observations;
    for (int k = 0; k < 6; ++k) {
      std::vector<std::uint8_t> d = centre;
      for (int flip = 0; flip < 12; ++flip) {
        const unsigned bit = engine() % static_cast<unsigned>(8 * bytes);
        d[bit / 8] ^= static_cast<std::uint8_t>(1u << (bit % 8));
      }
      observations.push_back(d);
    }
    observations.push_back(randomBytes(bytes, engine));
    observations.insert(observations.begin() + 3, centre);

    std::vector<const std::uint8_t*> pointers;
    for (const auto& d : observations)
      pointers.push_back(d.data());
    EXPECT_EQ(distinctiveDescriptorIndex(pointers, bytes), 3u);
    EXPECT_EQ(distinctiveDescriptorIndex(std::span(pointers.data(), 1), bytes), 0u);
  }
  EXPECT_THROW(distinctiveDescriptorIndex({}, 32), std::invalid_argument);
}

// A flip in the last of 61 bytes must count: a matcher comparing only whole 64-bit words would miss it.
TEST(MatchNearestDescriptors, ComparesTheWholeRowAtAnyLength) {
  cv::Mat query(1, 61, CV_8UC1, cv::Scalar(0)), train(2, 61, CV_8UC1, cv::Scalar(0));
  train.at<std::uint8_t>(0, 60) = 0x07;  // 3 bits away, all in the trailing byte
  train.at<std::uint8_t>(1, 0) = 0xff;   // 8 bits away
  const auto matches = matchNearestDescriptors(query, {0}, train, {0, 1}, 61, 3, 0.75);
  ASSERT_EQ(matches.size(), 1u);
  EXPECT_EQ(matches[0].train, 0u);
  EXPECT_EQ(matches[0].descriptor_distance, 3.0f);
  EXPECT_TRUE(matchNearestDescriptors(query, {0}, train, {0, 1}, 61, 2, 0.75).empty());  // beyond the bound
  EXPECT_TRUE(matchNearestDescriptors(query, {0}, train, {0, 1}, 61, 3, 0.3).empty());   // 3 >= 0.3 * 8
}

}  // namespace
}  // namespace modslam
