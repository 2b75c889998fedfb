// What the daemon knows about each frame it handed to the pipeline (when it was published and received),
// so the frame's pose can carry its whole latency trace. The input thread records a frame before it
// submits it (its result can be out before submit() returns); the publisher thread takes the entry of each
// result.
//
// A FIFO fits: results come in submission order, so the entry of a result is the oldest one left once the
// entries of frames that produced no result are skipped: frames the pipeline's input queue dropped, and
// frames it rejected (their entries stay until the next result skips them; a queue cannot take back its
// newest item). One producer and one consumer, so the BoundedQueue's order is exact; its bound (drop
// oldest) holds the table in check should results stop coming.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/concurrency/bounded_queue.hpp"
#include "services/dds/slam_messages.hpp"

namespace modslam {

class InFlightFrames {
 public:
  explicit InFlightFrames(std::size_t capacity) : entries_(capacity, OverflowPolicy::kDropOldest) {}

  // Input thread, before the frame is submitted.
  void record(std::uint64_t sequence, double stamp, const dds::InputStamps& stamps);
  // Publisher thread: the stamps of the frame with this result; empty stamps if it was not recorded (the
  // bound dropped it).
  dds::InputStamps take(std::uint64_t sequence, double stamp);

 private:
  struct Entry {
    std::uint64_t sequence = 0;
    double stamp = 0;
    dds::InputStamps stamps;
  };
  BoundedQueue<Entry> entries_;
};

}  // namespace modslam
