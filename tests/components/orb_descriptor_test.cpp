#include "components/features/orb_descriptor.hpp"

#include <array>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace modslam {
namespace {

using Descriptor = std::array<std::uint8_t, kOrbDescriptorBytes>;

Descriptor randomDescriptor(std::mt19937& engine) {
  Descriptor d;
  for (auto& byte : d)
    byte = static_cast<std::uint8_t>(engine() & 0xff);
  return d;
}

int naiveDistance(const Descriptor& a, const Descriptor& b) {
  int bits = 0;
  for (int i = 0; i < kOrbDescriptorBytes; ++i)
    for (int bit = 0; bit < 8; ++bit)
      bits += ((a[i] >> bit) & 1) != ((b[i] >> bit) & 1);
  return bits;
}

TEST(OrbDescriptor, HammingDistanceMatchesANaiveBitCount) {
  std::mt19937 engine(42);
  for (int trial = 0; trial < 2000; ++trial) {
    const Descriptor a = randomDescriptor(engine), b = randomDescriptor(engine);
    ASSERT_EQ(orbDistance(a.data(), b.data()), naiveDistance(a, b));
  }
  Descriptor zeros{}, ones;
  ones.fill(0xff);
  EXPECT_EQ(orbDistance(zeros.data(), zeros.data()), 0);
  EXPECT_EQ(orbDistance(zeros.data(), ones.data()), 256);
  // Every bit of every 64-bit word counts once, whichever word and byte it sits in.
  for (int bit = 0; bit < 8 * kOrbDescriptorBytes; ++bit) {
    Descriptor one = zeros;
    one[static_cast<std::size_t>(bit / 8)] = static_cast<std::uint8_t>(1u << (bit % 8));
    ASSERT_EQ(orbDistance(zeros.data(), one.data()), 1) << "bit " << bit;
    ASSERT_EQ(orbDistance(one.data(), ones.data()), 255) << "bit " << bit;
  }

  // Unaligned rows: descriptors need not start on an 8-byte boundary.
  std::vector<std::uint8_t> packed(1 + 2 * kOrbDescriptorBytes);
  for (auto& byte : packed)
    byte = static_cast<std::uint8_t>(engine());
  Descriptor a, b;
  std::copy_n(packed.begin() + 1, kOrbDescriptorBytes, a.begin());
  std::copy_n(packed.begin() + 1 + kOrbDescriptorBytes, kOrbDescriptorBytes, b.begin());
  EXPECT_EQ(orbDistance(packed.data() + 1, packed.data() + 1 + kOrbDescriptorBytes), naiveDistance(a, b));
}

TEST(OrbDescriptor, MatRowDistanceAgreesWithOpenCv) {
  cv::Mat a(10, kOrbDescriptorBytes, CV_8UC1), b(10, kOrbDescriptorBytes, CV_8UC1);
  cv::randu(a, 0, 256);
  cv::randu(b, 0, 256);
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j)
      EXPECT_EQ(orbDistance(a, i, b, j), cv::norm(a.row(i), b.row(j), cv::NORM_HAMMING));
}

TEST(OrbDescriptor, DistinctiveDescriptorIsTheOneClosestToTheRest) {
  std::mt19937 engine(7);
  const Descriptor centre = randomDescriptor(engine);
  // Observations of one landmark: the centre with a few bits flipped each, plus one outlier.
  std::vector<Descriptor> observations;
  for (int k = 0; k < 6; ++k) {
    Descriptor d = centre;
    for (int flip = 0; flip < 12; ++flip) {
      const unsigned bit = engine() % 256;
      d[bit / 8] ^= static_cast<std::uint8_t>(1u << (bit % 8));
    }
    observations.push_back(d);
  }
  observations.push_back(randomDescriptor(engine));
  observations.insert(observations.begin() + 3, centre);

  std::vector<const std::uint8_t*> pointers;
  for (const Descriptor& d : observations)
    pointers.push_back(d.data());
  EXPECT_EQ(distinctiveDescriptorIndex(pointers), 3u);

  EXPECT_EQ(distinctiveDescriptorIndex(std::span(pointers.data(), 1)), 0u);
  EXPECT_THROW(distinctiveDescriptorIndex({}), std::invalid_argument);
}

}  // namespace
}  // namespace modslam
