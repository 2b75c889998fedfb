// The daemon's own counters for the status topic and its report: frames received, its rejections by
// reason, stream restarts, poses published, and the last reason something went wrong. Thread-safe: the DDS
// callbacks, the input thread and the publisher thread all count.
//
// Also the frame rates of a status period, from the pipeline's queue counters.
#pragma once

#include <cstdint>
#include <map>
#include <mutex>
#include <string>

#include "core/concurrency/bounded_queue.hpp"
#include "services/pipeline/slam_system.hpp"

namespace modslam {

struct DaemonCounters {
  std::uint64_t frames_received = 0;              // frame samples taken from DDS, good or bad
  std::map<std::string, std::uint64_t> rejected;  // the daemon's own rejections, by reason
  std::uint64_t stream_restarts = 0;              // frame streams that started again from earlier stamps
  std::uint64_t poses_published = 0;
};

class DaemonHealthCounters {
 public:
  void countReceived();
  // Counts and logs the rejection: the first three of each reason, then every 100th, so a flood of bad
  // input cannot flood the log. The detail becomes the last reason.
  void countRejection(const std::string& reason, const std::string& detail);
  // Returns the number of restarts so far.
  std::uint64_t countStreamRestart();
  // A lost frame or an input the pipeline rejected becomes the last reason.
  void countPublished(const TrackingResult& result);
  void setLastReason(std::string reason);

  DaemonCounters counters() const;
  std::string lastReason() const;

 private:
  mutable std::mutex mutex_;
  DaemonCounters counters_;
  std::string last_reason_;
};

struct FrameRates {
  double input_fps = 0;     // frames the pipeline's input queue accepted, per second
  double tracking_fps = 0;  // results tracking produced, per second
};

// Rates between consecutive status reports.
class FrameRateMeter {
 public:
  // The rates since the previous call (or since the pipeline started, also when it was replaced), over
  // `period_s` seconds; zero rates for a period that is not positive.
  FrameRates update(const PipelineCounters& counters, double period_s);

 private:
  std::uint64_t last_input_pushed_ = 0, last_results_pushed_ = 0;
};

}  // namespace modslam
