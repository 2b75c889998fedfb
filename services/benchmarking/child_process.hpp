// A child process for the benchmarks: started with posix_spawn, its stdout and stderr sent to a log file,
// reaped with wait4 so that its own CPU time and peak resident set size are known exactly (each benchmark
// run is a separate process, so one run's memory does not hide in another's).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <sys/types.h>
#include <vector>

namespace modslam {

struct ProcessUsage {
  int exit_code = -1;       // the exit status, or 128 + signal when a signal ended it
  double wall_seconds = 0;  // spawn to reaped
  double user_cpu_seconds = 0, system_cpu_seconds = 0;
  double peak_rss_mib = 0;  // ru_maxrss of the process (its children not included)
  double cpuSeconds() const { return user_cpu_seconds + system_cpu_seconds; }
  // Mean number of cores busy over its lifetime.
  double cpuLoad() const { return wall_seconds > 0 ? cpuSeconds() / wall_seconds : 0.0; }
};

class ChildProcess {
 public:
  // Starts `arguments[0]` (a path) with `arguments`; throws std::runtime_error naming the program if it
  // cannot be started.
  ChildProcess(const std::vector<std::string>& arguments, const std::filesystem::path& log_file);
  ~ChildProcess();  // a child still running is killed (SIGKILL) and reaped
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  void signal(int signal_number) const;
  // Blocks until the child ends.
  ProcessUsage wait();
  // The usage once it ended within `timeout_seconds`, else nullopt (it keeps running).
  std::optional<ProcessUsage> waitFor(double timeout_seconds);
  const std::string& name() const { return name_; }

 private:
  std::optional<ProcessUsage> reap(bool block);

  std::string name_;
  pid_t pid_ = -1;
  double started_ = 0;
  std::optional<ProcessUsage> usage_;
};

}  // namespace modslam
