// Single-writer, many-reader publication of immutable versions. The writer builds a new value (sharing
// unchanged parts with the previous one, see PersistentTable) and publishes it by exchanging one pointer;
// readers take the latest version by copying that pointer and may keep it as long as they like. Neither side
// ever waits for the other's work: the only shared step is the pointer exchange itself, guarded by a spin
// flag held for a reference-count increment or a pointer swap, never across user code, allocation or
// destruction (an old version is freed by whoever drops the last reference, outside the guard).
//
// Why not std::atomic<std::shared_ptr>: libstdc++ 12 implements it with the same kind of lock bit but
// releases it with a relaxed store after reading, which is a data race by the C++ memory model (and
// ThreadSanitizer reports it). This guard uses acquire/release on both sides.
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

  Snapshot latest() const {
    lock();
    Snapshot copy = latest_;
    unlock();
    return copy;
  }
  std::uint64_t version() const { return latest()->version; }

  // Publishes `value` as the next version and returns its number. Only one thread may publish; a second
  // writer thread is a design error and throws.
  std::uint64_t publish(T value) {
    checkSingleWriter();
    // Only this thread writes latest_, so reading its version without the guard is safe.
    const std::uint64_t next = latest_->version + 1;
    Snapshot replacement = std::make_shared<const Versioned<T>>(Versioned<T>{next, std::move(value)});
    lock();
    latest_.swap(replacement);
    unlock();
    return next;  // `replacement` now holds the previous version and is released here, outside the guard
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

  void lock() const {
    for (int spins = 0; guard_.test_and_set(std::memory_order_acquire); ++spins)
      if (spins > 64) std::this_thread::yield();  // the holder was preempted; let it finish
  }
  void unlock() const { guard_.clear(std::memory_order_release); }

  mutable std::atomic_flag guard_ = ATOMIC_FLAG_INIT;
  Snapshot latest_;
  std::atomic<std::thread::id> writer_{};
};

}  // namespace modslam
