// Descriptors as data: what a feature's descriptor row is (its kind, length and metric) and how two rows are
// compared. Every C component that compares descriptors goes through this header, never through one
// extractor's constants, so that any binary descriptor (ORB's 256 bits, BRISK's 512, AKAZE's 486, ...)
// flows through matching, fusion, relocalisation, loop closing, the map store and the vocabularies.
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>

namespace modslam {

// How two descriptors of one kind are compared. Only binary descriptors exist today; a float kind (SIFT)
// would add kL2, and every component refuses metrics it does not implement at start-up.
enum class DescriptorMetric { kHamming };

struct DescriptorKind {
  std::string name;  // the extractor's name for it, e.g. "orb256"; two kinds of one name are one kind
  int bits = 0;      // descriptor length; a binary row holds bytes() bytes, the last one padded with zeros
  DescriptorMetric metric = DescriptorMetric::kHamming;

  int bytes() const { return (bits + 7) / 8; }
  bool binary() const { return metric == DescriptorMetric::kHamming && bits > 0; }
  bool operator==(const DescriptorKind&) const = default;
};

// "orb256 (256-bit binary, Hamming)", for logs and refusals.
std::string describe(const DescriptorKind& kind);

// Why a component that compares binary descriptors by Hamming distance cannot take `kind` (empty: it can).
// `component` names the refusing component in the message.
std::string binaryDescriptorRefusal(const std::string& component, const DescriptorKind& kind);

// A distance threshold stated relative to the descriptor length (a fraction of its bits, so that one
// composition carries over between descriptor kinds), in bits of `kind`: round(fraction * bits).
inline int distanceInBits(double fraction_of_bits, const DescriptorKind& kind) {
  return static_cast<int>(std::lround(fraction_of_bits * kind.bits));
}

namespace detail {
template <int Bytes>
inline int hammingFixed(const std::uint8_t* a, const std::uint8_t* b) {
  int distance = 0;
  for (int word = 0; word < Bytes / 8; ++word) {
    std::uint64_t x, y;  // memcpy: descriptor rows carry no alignment guarantee
    std::memcpy(&x, a + 8 * word, 8);
    std::memcpy(&y, b + 8 * word, 8);
    distance += std::popcount(x ^ y);
  }
  return distance;
}
int hammingAnyLength(const std::uint8_t* a, const std::uint8_t* b, int bytes);
}  // namespace detail

// Hamming distance between two binary descriptors of `bytes` bytes. Inline because matchers call it in their
// innermost loop: the common lengths (32 and 64 bytes) are unrolled at compile time and the branch between
// them is always predicted; std::popcount on 64-bit words is one POPCNT instruction each where the CPU has
// one (natively on ARM64, on x86-64 because the build adds -mpopcnt, CMake option MODSLAM_X86_POPCNT).
inline int hammingDistance(const std::uint8_t* a, const std::uint8_t* b, int bytes) {
  if (bytes == 32) return detail::hammingFixed<32>(a, b);
  if (bytes == 64) return detail::hammingFixed<64>(a, b);
  return detail::hammingAnyLength(a, b, bytes);
}

}  // namespace modslam
