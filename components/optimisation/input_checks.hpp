// What the Ceres components check before data reaches Ceres. Ceres CHECK-fails, which aborts the process
// and cannot be caught, on a residual naming one parameter block twice and on a manifold or constant set on
// a block it does not hold; one non-finite parameter value makes the whole solve fail, and a non-finite
// measurement fails every evaluation. So each component leaves such an item out (counting it, naming the
// first few for the caller's log) or refuses the whole problem, and Ceres only ever sees valid data.
#pragma once

#include <cstddef>
#include <string>
#include <utility>

#include "core/geometry/se3.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

inline bool isFinite(const SE3& pose) {
  return pose.rotation().coeffs().allFinite() && pose.translation().allFinite();
}

// The inputs an optimiser left out, for MapEstimate::skipped_inputs and skipped_detail.
class SkippedInputs {
 public:
  static constexpr std::size_t kNamed = 3;

  // `describe()` says what was left out and why; it is called for the first kNamed only, so a problem with
  // thousands of bad items builds three strings.
  template <class Describe>
  void add(Describe&& describe) {
    if (count_++ >= kNamed) return;
    if (!detail_.empty()) detail_ += "; ";
    detail_ += std::forward<Describe>(describe)();
  }
  std::size_t count() const { return count_; }

  void writeTo(MapEstimate& estimate) const {
    estimate.skipped_inputs = count_;
    estimate.skipped_detail = count_ > kNamed ? detail_ + "; ..." : detail_;
  }

 private:
  std::size_t count_ = 0;
  std::string detail_;
};

}  // namespace modslam
