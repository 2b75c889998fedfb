// Descriptor matching for any binary descriptor (role C helpers, used by every C component that compares
// descriptors and by the map store). Inputs: descriptor rows of a FeatureSet whose descriptor_kind is binary
// (CV_8UC1, kind.bytes() columns, one row per keypoint), compared by hammingDistance over kind.bytes().
// Outputs: checks of those rows, the most representative descriptor of a set, brute-force C1 matches.
// Thresholds are fractions of the descriptor's bits (distanceInBits converts them per kind), so that one
// composition carries over between ORB's 256 bits, BRISK's 512 and AKAZE's 486. No parameters.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/correspondence/correspondences.hpp"
#include "core/entities/descriptor.hpp"
#include "core/entities/feature.hpp"

namespace modslam {

// The rule of every max_descriptor_distance-like parameter: a fraction of the descriptor's bits in (0, 1].
// These parameters were bit counts of ORB's 256 before; a value above 1 is an old configuration, refused
// with kDistanceFractionExpectation rather than read as "every descriptor matches".
inline bool isDistanceFraction(double fraction) {
  return fraction > 0 && fraction <= 1;
}
inline constexpr const char* kDistanceFractionExpectation =
    "a fraction of the descriptor's bits in (0, 1], no longer a bit count (ORB's 100 of 256 bits is 0.39, "
    "75 is 0.293, 50 is 0.195)";

// Why the descriptors of `features` cannot be compared by Hamming distance (empty: they can): a kind that
// is not binary, or rows that are not one CV_8UC1 row of descriptor_kind.bytes() columns per keypoint.
std::string binaryDescriptorProblem(const FeatureSet& features);

// Why `a` and `b` cannot be matched against each other (empty: they can): either has a
// binaryDescriptorProblem, or their kinds differ. `a_name` and `b_name` say which sets they are in the
// message.
std::string descriptorPairProblem(const FeatureSet& a, const std::string& a_name, const FeatureSet& b,
                                  const std::string& b_name);

// Index of the most distinctive descriptor of a set of `bytes`-byte binary descriptors: the one whose median
// distance to all others is the smallest. A landmark keeps it as its representative so matching against the
// landmark behaves like matching against its most typical observation. Returns 0 for sets of one or two;
// throws std::invalid_argument for an empty set.
std::size_t distinctiveDescriptorIndex(std::span<const std::uint8_t* const> descriptors, int bytes);

// Brute-force C1 matching of the `query_features` of `query` against the `train_features` of `train`, rows
// of `bytes` bytes: each query feature's nearest train feature, kept when within `max_distance` bits and
// closer than `ratio` times the second nearest; a train feature matched twice keeps the closer query
// feature. In query order.
std::vector<C1FeatureFeature> matchNearestDescriptors(const cv::Mat& query,
                                                      const std::vector<FeatureIndex>& query_features,
                                                      const cv::Mat& train,
                                                      const std::vector<FeatureIndex>& train_features,
                                                      int bytes, int max_distance, double ratio);

}  // namespace modslam
