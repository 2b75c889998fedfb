// Strongly typed identifiers, so a landmark id cannot be passed where a sample id is expected.
#pragma once

#include <compare>
#include <cstdint>
#include <functional>
#include <limits>

namespace modslam {

template <class Tag>
struct Id {
  static constexpr std::uint64_t kInvalid = std::numeric_limits<std::uint64_t>::max();
  std::uint64_t value = kInvalid;

  constexpr Id() = default;
  constexpr explicit Id(std::uint64_t v) : value(v) {}
  constexpr bool valid() const { return value != kInvalid; }
  constexpr auto operator<=>(const Id&) const = default;
};

using SampleId = Id<struct SampleTag>;
using LandmarkId = Id<struct LandmarkTag>;
using WordId = Id<struct WordTag>;

// Index of a feature inside the FeatureSet of one frame or sample.
using FeatureIndex = std::uint32_t;

}  // namespace modslam

template <class Tag>
struct std::hash<modslam::Id<Tag>> {
  std::size_t operator()(const modslam::Id<Tag>& id) const noexcept {
    return std::hash<std::uint64_t>{}(id.value);
  }
};
