// The daemon's receive path: frame samples as DDS delivered them, queued from the DDS callbacks to the
// daemon's input thread, and the checks that turn one into a SensorFrame for the pipeline.
//
// The queue is a BoundedQueue (drop oldest: a live camera's freshest frame matters most), so a receive
// stall costs the oldest frames, counted as drops on the status topic. Closing it is lossless: close()
// refuses new samples, and next() returns every sample accepted before, including one a callback was
// pushing while close() ran.
//
// Order: Fast DDS calls listeners from several receive threads (one per transport port), and the queue is
// FIFO per producer thread only. So each sample is numbered as it is pushed, and next() hands out the
// lowest-numbered of all samples queued at that moment: a frame is never overtaken by a later one waiting
// beside it (submitting out of order would get it rejected for its stamp). Up to `capacity` samples wait in
// the queue and as many again in that ordering buffer.
#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include <fastdds/dds/subscriber/DataReader.hpp>

#include "core/concurrency/bounded_queue.hpp"
#include "core/sensor/measurement.hpp"
#include "core/timing/frame_trace.hpp"
#include "modslam_idl/sensors.h"
#include "services/dds/sensor_messages.hpp"

namespace modslam {

// A frame sample as DDS delivered it, waiting for the input thread.
struct ReceivedFrame {
  std::variant<msg::RgbdFrame, msg::StereoFrame> message;
  SteadyClock::time_point received;
  eprosima::fastdds::dds::InstanceHandle_t writer;
  std::uint64_t arrival = 0;  // set by FrameIntake::push: the order of the pushes
};

class FrameIntake {
 public:
  explicit FrameIntake(std::size_t capacity);

  // DDS callbacks (any thread). False once closed: the sample is not taken in.
  bool push(ReceivedFrame frame);
  // Input thread (one consumer): the next sample, waiting for one; nullopt once closed and every accepted
  // sample has been handed out.
  std::optional<ReceivedFrame> next();
  void close();

  QueueCounters counters() const { return queue_.counters(); }

 private:
  // Moves queued samples to taken_, up to the capacity (the input thread keeps up with the queue, so the
  // freshest frames are still those waiting); returns whether there was any.
  bool takeQueued();

  BoundedQueue<ReceivedFrame> queue_;
  std::atomic<std::uint64_t> arrivals_{0};
  std::vector<ReceivedFrame> taken_;  // input thread only: popped, not yet handed out
  // Callbacks between their closed() check and the end of their push: next() must not report the end while
  // one may still add a sample.
  std::atomic<int> pushing_{0};
};

// The camera the daemon accepts frames for: known once a calibration is.
struct AcceptedCamera {
  bool stereo = false;
  dds::FrameExpectation expectation;
};

// The frame for the pipeline, or why it is rejected (missing_calibration, wrong_camera_kind, or the
// decoder's reason); the pixels are copied out of the sample.
dds::Decoded<SensorFrame> decodeReceivedFrame(const ReceivedFrame& frame,
                                              const std::optional<AcceptedCamera>& camera);

}  // namespace modslam
