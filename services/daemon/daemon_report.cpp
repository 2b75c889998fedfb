#include "services/daemon/daemon_report.hpp"

#include <fstream>

#include <nlohmann/json.hpp>

#include "core/logging/log.hpp"
#include "services/offline/dataset_runner.hpp"

namespace modslam {

DaemonReport::DaemonReport(std::filesystem::path directory) : directory_(std::move(directory)) {}

void DaemonReport::add(const TrackingResult& result) {
  if (!enabled()) return;
  last_result_ = SteadyClock::now();
  if (results_.empty()) first_result_ = last_result_;
  results_.push_back(result);
}

void DaemonReport::write(const DaemonCounters& counters, const SlamPipeline* pipeline) {
  if (!enabled()) return;
  const nlohmann::json counts = {{"frames_received", counters.frames_received},
                                 {"rejected", counters.rejected},
                                 {"stream_restarts", counters.stream_restarts},
                                 {"poses_published", counters.poses_published}};
  try {
    std::filesystem::create_directories(directory_);
    std::ofstream(directory_ / "daemon.json") << counts.dump(1) << "\n";
    if (!pipeline) return;
    DatasetRunResult run;
    run.results = std::move(results_);
    run.frames_submitted = counters.frames_received;
    run.wall_seconds = std::chrono::duration<double>(last_result_ - first_result_).count();
    completeRun(run, *pipeline);
    writeRunOutputs(run, directory_);
  } catch (const std::exception& e) {
    log::get("daemon")->error("cannot write the report to {}: {}", directory_.string(), e.what());
  }
}

}  // namespace modslam
