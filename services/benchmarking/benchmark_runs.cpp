#include "services/benchmarking/benchmark_runs.hpp"

#include <csignal>
#include <random>
#include <unistd.h>

namespace modslam {

namespace {

std::string binary(const BenchmarkSettings& settings, const char* name) {
  return (settings.binaries / name).string();
}

void expectSuccess(const ProcessRecord& process, const std::filesystem::path& log) {
  if (process.usage.exit_code != 0)
    throw std::runtime_error(process.name + " exited with status " + std::to_string(process.usage.exit_code) +
                             " (see " + log.string() + ")");
}

void runInProcess(const BenchmarkSettings& settings, RunRecord& run) {
  std::vector<std::string> arguments = {binary(settings, "modslam_run"),
                                        "--config",
                                        settings.config.string(),
                                        "--dataset",
                                        settings.dataset.string(),
                                        "--out",
                                        run.directory.string(),
                                        "--log-level",
                                        "warn"};
  // modslam_run's mode flags are the pacings' names; paced is its default.
  if (settings.pacing != Pacing::kPaced) arguments.push_back(std::string("--") + pacingName(settings.pacing));
  if (settings.max_frames)
    arguments.insert(arguments.end(), {"--max-frames", std::to_string(settings.max_frames)});
  const auto log = run.directory / "modslam_run.log";
  ChildProcess child(arguments, log);
  run.processes.push_back({child.name(), child.wait()});
  expectSuccess(run.processes.back(), log);
}

// A domain of its own per run, so that neither another benchmark nor a daemon running on this machine is
// matched (Fast DDS domains 0-232 are valid with the default port mapping).
int privateDomain() {
  std::mt19937 random(static_cast<unsigned>(::getpid()) ^ std::random_device{}());
  return 150 + static_cast<int>(random() % 80);
}

void runOverDds(const BenchmarkSettings& settings, RunRecord& run, std::size_t frames_in_dataset) {
  const std::string domain = std::to_string(privateDomain());
  const std::size_t frames =
      settings.max_frames ? std::min(settings.max_frames, frames_in_dataset) : frames_in_dataset;
  run.received_latency_csv = run.directory / "received_latency.csv";
  const auto daemon_log = run.directory / "modslamd.log";
  const auto record_log = run.directory / "modslam_record.log";
  const auto play_log = run.directory / "modslam_play.log";
  ChildProcess daemon({binary(settings, "modslamd"), "--config", settings.config.string(), "--domain", domain,
                       "--log-level", "warn"},
                      daemon_log);
  // The recorder keeps everything modslamd publishes until modslamd leaves, and writes modslam_run's
  // outputs from it; --expect makes it exit 1 when poses are missing. The timeout covers a daemon that
  // never leaves, at three times the sequence's length.
  ChildProcess recorder({binary(settings, "modslam_record"), "--domain", domain, "--latency-csv",
                         run.received_latency_csv.string(), "--run-out", run.directory.string(),
                         "--until-publisher-gone", "--expect", std::to_string(frames), "--timeout",
                         std::to_string(60 + 3 * frames / 10), "--log-level", "warn"},
                        record_log);
  std::vector<std::string> play = {binary(settings, "modslam_play"),
                                   "--domain",
                                   domain,
                                   "--dataset",
                                   settings.dataset.string(),
                                   "--rate",
                                   "1.0",
                                   "--wait-subscribers",
                                   "20",
                                   "--log-level",
                                   "warn"};
  if (settings.max_frames) play.insert(play.end(), {"--max-frames", std::to_string(settings.max_frames)});
  ChildProcess player(play, play_log);
  run.processes.push_back({player.name(), player.wait()});
  // The player leaves once its frames are acknowledged, i.e. in modslamd's reader; modslamd stops on
  // SIGINT after tracking and mapping everything it took, and publishes its last poses and final map.
  daemon.signal(SIGINT);
  auto stopped = daemon.waitFor(60);
  if (!stopped) {
    daemon.signal(SIGKILL);
    stopped = daemon.wait();
  }
  const ProcessUsage recorded = recorder.wait();
  run.processes.push_back({recorder.name(), recorded});
  run.processes.push_back({daemon.name(), *stopped});
  expectSuccess(run.processes[0], play_log);
  expectSuccess(run.processes[2], daemon_log);
  // The recorder exits 1 when fewer poses than frames arrived; that is a figure (frames lost), not a failure.
  if (recorded.exit_code > 1) expectSuccess(run.processes[1], record_log);
}

}  // namespace

const char* benchmarkModeName(BenchmarkMode mode) {
  return mode == BenchmarkMode::dds ? "dds" : "inprocess";
}

RunRecord runPipelineOnce(const BenchmarkSettings& settings, int index, std::size_t frames_in_dataset) {
  RunRecord run;
  run.index = index;
  run.directory = settings.out / settings.runs_folder / std::to_string(index);
  try {
    std::filesystem::create_directories(run.directory);
    if (settings.mode == BenchmarkMode::dds)
      runOverDds(settings, run, frames_in_dataset);
    else
      runInProcess(settings, run);
    run.succeeded = std::filesystem::exists(run.directory / "timings.json");
    if (!run.succeeded) run.failure = "no timings.json in " + run.directory.string();
  } catch (const std::exception& e) {
    run.failure = e.what();
  }
  return run;
}

}  // namespace modslam
