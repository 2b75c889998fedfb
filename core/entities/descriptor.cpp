#include "core/entities/descriptor.hpp"

namespace modslam {

std::string describe(const DescriptorKind& kind) {
  const char* metric = kind.metric == DescriptorMetric::kHamming ? "binary, Hamming" : "unknown metric";
  return (kind.name.empty() ? std::string("unnamed") : kind.name) + " (" + std::to_string(kind.bits) +
         "-bit " + metric + ")";
}

std::string binaryDescriptorRefusal(const std::string& component, const DescriptorKind& kind) {
  if (kind.binary()) return {};
  return component + " compares binary descriptors by Hamming distance and cannot take " + describe(kind);
}

namespace detail {
int hammingAnyLength(const std::uint8_t* a, const std::uint8_t* b, int bytes) {
  int distance = 0;
  int byte = 0;
  for (; byte + 8 <= bytes; byte += 8) {
    std::uint64_t x, y;
    std::memcpy(&x, a + byte, 8);
    std::memcpy(&y, b + byte, 8);
    distance += std::popcount(x ^ y);
  }
  for (; byte < bytes; ++byte)
    distance += std::popcount(static_cast<unsigned>(a[byte] ^ b[byte]));
  return distance;
}
}  // namespace detail

}  // namespace modslam
