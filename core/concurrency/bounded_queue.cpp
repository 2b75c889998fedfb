#include "core/concurrency/bounded_queue.hpp"

namespace modslam {

OverflowPolicy parseOverflowPolicy(const std::string& name) {
  if (name == "drop_newest") return OverflowPolicy::kDropNewest;
  if (name == "drop_oldest") return OverflowPolicy::kDropOldest;
  if (name == "block") return OverflowPolicy::kBlock;
  throw std::invalid_argument("unknown overflow policy '" + name + "' (drop_newest, drop_oldest, block)");
}

const char* overflowPolicyName(OverflowPolicy policy) {
  switch (policy) {
    case OverflowPolicy::kDropNewest:
      return "drop_newest";
    case OverflowPolicy::kDropOldest:
      return "drop_oldest";
    case OverflowPolicy::kBlock:
      return "block";
  }
  return "unknown";
}

}  // namespace modslam
