// modslamd --report-out: keeps every tracking result (about 300 bytes a frame) and, at stop(), writes what
// modslam_run writes for a dataset (trajectory.txt, final_trajectory.txt, keyframes.txt, timings.json) plus
// daemon.json (the daemon's own counters): what a benchmark of the DDS processes reads afterwards.
#pragma once

#include <filesystem>
#include <vector>

#include "services/daemon/daemon_health.hpp"
#include "services/pipeline/slam_pipeline.hpp"

namespace modslam {

class DaemonReport {
 public:
  explicit DaemonReport(std::filesystem::path directory);  // empty: no report, nothing kept

  bool enabled() const { return !directory_.empty(); }
  // Publisher thread, as each result is published.
  void add(const TrackingResult& result);
  // Once the publisher thread has joined. No pipeline: no calibration ever arrived, so only daemon.json is
  // written. A failure to write is logged, not thrown (the daemon is stopping).
  void write(const DaemonCounters& counters, const SlamPipeline* pipeline);

 private:
  const std::filesystem::path directory_;
  std::vector<TrackingResult> results_;
  SteadyClock::time_point first_result_, last_result_;  // wall time of the report: first to last pose
};

}  // namespace modslam
