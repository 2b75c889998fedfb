// Hands out dense, unique ids from any thread (tracking creates landmarks from depth, mapping creates them by
// triangulation). Dense ids keep the map's PersistentTable chunks full.
#pragma once

#include <atomic>
#include <cstdint>

namespace modslam {

template <class IdType>
class IdAllocator {
 public:
  IdType next() { return IdType(next_.fetch_add(1, std::memory_order_relaxed)); }
  std::uint64_t allocated() const { return next_.load(std::memory_order_relaxed); }
  // Ids from `next` on, when a loaded map holds those before it (before any thread allocates).
  void continueFrom(std::uint64_t next) {
    if (next > next_.load(std::memory_order_relaxed)) next_.store(next, std::memory_order_relaxed);
  }

 private:
  std::atomic<std::uint64_t> next_{0};
};

}  // namespace modslam
