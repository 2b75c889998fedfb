// Single-writer, many-reader publication of immutable versions. The writer builds a new value (sharing
// unchanged parts with the previous one, see PersistentTable) and publishes it with one atomic pointer swap;
// readers take the latest version with one atomic load and may keep it as long as they like. Neither side
// ever waits for the other to finish its work: the only shared step is the pointer exchange itself
// (libstdc++ implements atomic<shared_ptr> with a short internal spin lock around the reference-count
// update, which is bounded and never held across user code).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <thread>

namespace modslam {

template <class T>
struct Versioned {
  std::uint64_t version = 0;  // 0 is the empty initial version; every publish adds one
  T value;
};

template <class T>
class VersionedSnapshot {
 public:
  using Snapshot = std::shared_ptr<const Versioned<T>>;

  explicit VersionedSnapshot(T initial = T{})
      : latest_(std::make_shared<const Versioned<T>>(Versioned<T>{0, std::move(initial)})) {}

  Snapshot latest() const { return latest_.load(std::memory_order_acquire); }
  std::uint64_t version() const { return latest()->version; }

  // Publishes `value` as the next version and returns its number. Only one thread may publish; a second
  // writer thread is a design error and throws.
  std::uint64_t publish(T value) {
    checkSingleWriter();
    const std::uint64_t next = latest_.load(std::memory_order_relaxed)->version + 1;
    latest_.store(std::make_shared<const Versioned<T>>(Versioned<T>{next, std::move(value)}),
                  std::memory_order_release);
    return next;
  }

  // Lets ownership of the writer role move to another thread (e.g. from a start-up thread to the mapper).
  void releaseWriter() { writer_.store(std::thread::id(), std::memory_order_release); }

 private:
  void checkSingleWriter() {
    const auto me = std::this_thread::get_id();
    std::thread::id expected;
    if (writer_.compare_exchange_strong(expected, me, std::memory_order_acq_rel)) return;
    if (expected != me) throw std::logic_error("VersionedSnapshot published from a second writer thread");
  }

  std::atomic<std::shared_ptr<const Versioned<T>>> latest_;
  std::atomic<std::thread::id> writer_{};
};

}  // namespace modslam
