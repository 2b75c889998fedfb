// The 256-bit ORB descriptor (role F helpers, used by the ORB extractor and by every C component that
// matches its features). "orb256" descriptors are OpenCV's ORB descriptor bit for bit (cv::ORB's learned
// rotated-BRIEF pattern, WTA_K 2), the one DBoW2 ORB vocabularies such as ORB-SLAM2's ORBvoc.txt were
// trained on. Inputs: descriptor rows of a FeatureSet whose descriptor_kind is kOrbDescriptorKind (CV_8UC1,
// 32 bytes per row). Outputs: Hamming distances and the most representative descriptor of a set.
// No parameters.
#pragma once

#include <bit>
#include <cstdint>
#include <cstring>
#include <span>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "core/correspondence/correspondences.hpp"
#include "core/entities/descriptor.hpp"

namespace modslam {

inline constexpr int kOrbDescriptorBytes = 32;
inline const DescriptorKind kOrbDescriptorKind{"orb256", 8 * kOrbDescriptorBytes, DescriptorMetric::kHamming};

// Hamming distance between two 32-byte descriptors. Inline because matchers call it in their innermost loop.
// std::popcount on the four 64-bit words is one POPCNT instruction each where the CPU has one: natively on
// ARM64, and on x86-64 because the build adds -mpopcnt (CMake option MODSLAM_X86_POPCNT, on by default;
// without it std::popcount becomes a library call per word, which is correct but about twice as slow).
inline int orbDistance(const std::uint8_t* a, const std::uint8_t* b) {
  int distance = 0;
  for (int word = 0; word < kOrbDescriptorBytes / 8; ++word) {
    std::uint64_t x, y;  // memcpy: descriptor rows carry no alignment guarantee
    std::memcpy(&x, a + 8 * word, 8);
    std::memcpy(&y, b + 8 * word, 8);
    distance += std::popcount(x ^ y);
  }
  return distance;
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

// Brute-force C1 matching of the `query_features` of `query` against the `train_features` of `train`: each
// query feature's nearest train feature, kept when within `max_distance` bits and closer than `ratio` times
// the second nearest; a train feature matched twice keeps the closer query feature. In query order.
std::vector<C1FeatureFeature> matchNearestDescriptors(const cv::Mat& query,
                                                      const std::vector<FeatureIndex>& query_features,
                                                      const cv::Mat& train,
                                                      const std::vector<FeatureIndex>& train_features,
                                                      int max_distance, double ratio);

}  // namespace modslam
