// Synthetic binary descriptor kinds other than ORB's, for the tests that check a component takes any binary
// length: BRISK's 512 bits and AKAZE's 486 (61 bytes, the last one padded with zeros).
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

#include "core/entities/descriptor.hpp"
#include "core/entities/feature.hpp"

namespace modslam::testing {

inline const DescriptorKind kBinary512{"binary512", 512, DescriptorMetric::kHamming};
inline const DescriptorKind kBinary486{"binary486", 486, DescriptorMetric::kHamming};

// `rows` (CV_8UC1) as descriptors of `kind`: each row's bytes repeated cyclically to kind.bytes() bytes, the
// padding bits of the last byte cleared. From 32-byte rows to 512 bits every distance doubles exactly, so a
// component given fractions of the bits must decide exactly as it did on the 256-bit rows; at 486 bits the
// distances grow by about 486 / 256 and the decisions may differ at the margins.
inline cv::Mat widenedRows(const cv::Mat& rows, const DescriptorKind& kind) {
  cv::Mat wide(rows.rows, kind.bytes(), CV_8UC1);
  const int padding_bits = 8 * kind.bytes() - kind.bits;
  for (int r = 0; r < rows.rows; ++r) {
    const std::uint8_t* from = rows.ptr<std::uint8_t>(r);
    std::uint8_t* to = wide.ptr<std::uint8_t>(r);
    for (int b = 0; b < kind.bytes(); ++b)
      to[b] = from[b % rows.cols];
    to[kind.bytes() - 1] &= static_cast<std::uint8_t>(0xffu >> padding_bits);
  }
  return wide;
}

inline void widenDescriptors(FeatureSet& features, const DescriptorKind& kind) {
  features.descriptors = widenedRows(features.descriptors, kind);
  features.descriptor_kind = kind;
}

}  // namespace modslam::testing
