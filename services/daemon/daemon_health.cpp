#include "services/daemon/daemon_health.hpp"

#include "core/logging/log.hpp"

namespace modslam {

void DaemonHealthCounters::countReceived() {
  std::lock_guard lock(mutex_);
  ++counters_.frames_received;
}

void DaemonHealthCounters::countRejection(const std::string& reason, const std::string& detail) {
  std::uint64_t count = 0;
  {
    std::lock_guard lock(mutex_);
    count = ++counters_.rejected[reason];
    last_reason_ = reason + ": " + detail;
  }
  if (count <= 3 || count % 100 == 0)
    log::get("daemon")->warn("rejected input ({}, {} so far): {}", reason, count, detail);
}

std::uint64_t DaemonHealthCounters::countStreamRestart() {
  std::lock_guard lock(mutex_);
  return ++counters_.stream_restarts;
}

void DaemonHealthCounters::countPublished(const TrackingResult& result) {
  std::lock_guard lock(mutex_);
  ++counters_.poses_published;
  if (result.state == TrackingState::kLost || result.input_rejected)
    last_reason_ = "frame " + std::to_string(result.sequence) + ": " + result.reason;
}

void DaemonHealthCounters::setLastReason(std::string reason) {
  std::lock_guard lock(mutex_);
  last_reason_ = std::move(reason);
}

DaemonCounters DaemonHealthCounters::counters() const {
  std::lock_guard lock(mutex_);
  return counters_;
}

std::string DaemonHealthCounters::lastReason() const {
  std::lock_guard lock(mutex_);
  return last_reason_;
}

FrameRates FrameRateMeter::update(const PipelineCounters& counters, double period_s) {
  FrameRates rates;
  // Counts that went down belong to a new pipeline (a map loaded, a reset): they count from its start.
  const auto since = [](std::uint64_t now, std::uint64_t last) { return now >= last ? now - last : now; };
  if (period_s > 0) {
    rates.input_fps = double(since(counters.input.pushed, last_input_pushed_)) / period_s;
    rates.tracking_fps = double(since(counters.results.pushed, last_results_pushed_)) / period_s;
  }
  last_input_pushed_ = counters.input.pushed;
  last_results_pushed_ = counters.results.pushed;
  return rates;
}

}  // namespace modslam
