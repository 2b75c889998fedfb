// The 256-bit ORB descriptor (role F helpers, used by the ORB extractor and by every C component that
// matches its features). Inputs: descriptor rows of a FeatureSet whose descriptor_kind is kOrbDescriptorKind
// (CV_8UC1, 32 bytes per row). Outputs: Hamming distances and the most representative descriptor of a set.
// No parameters.
#pragma once

#include <cstdint>
#include <cstring>
#include <span>
#include <string_view>

#include <opencv2/core.hpp>

namespace modslam {

inline constexpr std::string_view kOrbDescriptorKind = "orb256";
inline constexpr int kOrbDescriptorBytes = 32;

// Hamming distance between two 32-byte descriptors. Inline because matchers call it in their innermost loop.
// The build targets baseline x86-64 (no POPCNT instruction), where std::popcount becomes a library call per
// word; this branch-free bit-slice count over the four 64-bit words is about twice as fast as that.
inline int orbDistance(const std::uint8_t* a, const std::uint8_t* b) {
  constexpr std::uint64_t kPairs = 0x5555555555555555ull;
  constexpr std::uint64_t kQuads = 0x3333333333333333ull;
  constexpr std::uint64_t kNibbles = 0x0f0f0f0f0f0f0f0full;
  constexpr std::uint64_t kLowBytes = 0x00ff00ff00ff00ffull;
  constexpr std::uint64_t kLanes = 0x0001000100010001ull;
  std::uint64_t byte_counts = 0;  // each byte holds at most 4 * 8 = 32, so the sum never carries over
  for (int word = 0; word < 4; ++word) {
    std::uint64_t x, y;
    std::memcpy(&x, a + 8 * word, 8);
    std::memcpy(&y, b + 8 * word, 8);
    x ^= y;
    x -= (x >> 1) & kPairs;
    x = (x & kQuads) + ((x >> 2) & kQuads);
    byte_counts += (x + (x >> 4)) & kNibbles;
  }
  // The total can reach 256, one more than a byte holds: add in 16-bit lanes before the final sum.
  const std::uint64_t lane_counts = (byte_counts & kLowBytes) + ((byte_counts >> 8) & kLowBytes);
  return static_cast<int>((lane_counts * kLanes) >> 48);
}

// Distance between row `row_a` of `a` and row `row_b` of `b` (both CV_8UC1 with 32 columns).
inline int orbDistance(const cv::Mat& a, int row_a, const cv::Mat& b, int row_b) {
  return orbDistance(a.ptr<std::uint8_t>(row_a), b.ptr<std::uint8_t>(row_b));
}

// Index of the most distinctive descriptor of a set: the one whose median distance to all others is the
// smallest. A landmark keeps it as its representative so matching against the landmark behaves like
// matching against its most typical observation. Returns 0 for sets of one or two; throws
// std::invalid_argument for an empty set.
std::size_t distinctiveDescriptorIndex(std::span<const std::uint8_t* const> descriptors);

}  // namespace modslam
