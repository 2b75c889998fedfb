// Derives independent, reproducible random streams (per texture face, per frame and noise channel) from the
// one user seed, so results do not depend on which thread renders what.
#pragma once

#include <cstdint>

namespace modslam::synthetic {

// SplitMix64 finaliser: nearby inputs give unrelated outputs.
inline std::uint64_t splitMix64(std::uint64_t z) {
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

inline std::uint64_t mixSeed(std::uint64_t seed, std::uint64_t stream) {
  return splitMix64(splitMix64(seed) ^ stream);
}

}  // namespace modslam::synthetic
