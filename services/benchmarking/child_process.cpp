#include "services/benchmarking/child_process.hpp"

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <fcntl.h>
#include <spawn.h>
#include <stdexcept>
#include <sys/resource.h>
#include <sys/wait.h>
#include <thread>

extern char** environ;

namespace modslam {

namespace {

double monotonicSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double seconds(const timeval& t) {
  return double(t.tv_sec) + 1e-6 * double(t.tv_usec);
}

}  // namespace

ChildProcess::ChildProcess(const std::vector<std::string>& arguments, const std::filesystem::path& log_file)
    : name_(arguments.empty() ? std::string()
                              : std::filesystem::path(arguments.front()).filename().string()) {
  if (arguments.empty()) throw std::invalid_argument("ChildProcess: no program given");
  std::vector<char*> argv;
  for (const auto& a : arguments)
    argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                   0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  started_ = monotonicSeconds();
  const int error = posix_spawn(&pid_, argv.front(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (error != 0) {
    pid_ = -1;
    throw std::runtime_error("cannot start " + arguments.front() + ": " + std::strerror(error));
  }
}

ChildProcess::~ChildProcess() {
  if (pid_ > 0 && !usage_) {
    ::kill(pid_, SIGKILL);
    reap(true);
  }
}

void ChildProcess::signal(int signal_number) const {
  if (pid_ > 0 && !usage_) ::kill(pid_, signal_number);
}

std::optional<ProcessUsage> ChildProcess::reap(bool block) {
  if (usage_) return usage_;
  int status = 0;
  rusage usage{};
  pid_t reaped = 0;
  do {
    reaped = ::wait4(pid_, &status, block ? 0 : WNOHANG, &usage);
  } while (reaped < 0 && errno == EINTR);
  if (reaped <= 0) return std::nullopt;
  ProcessUsage u;
  u.wall_seconds = monotonicSeconds() - started_;
  u.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  u.user_cpu_seconds = seconds(usage.ru_utime);
  u.system_cpu_seconds = seconds(usage.ru_stime);
  u.peak_rss_mib = double(usage.ru_maxrss) / 1024.0;  // Linux reports kibibytes
  usage_ = u;
  return usage_;
}

ProcessUsage ChildProcess::wait() {
  return *reap(true);
}

std::optional<ProcessUsage> ChildProcess::waitFor(double timeout_seconds) {
  const double deadline = monotonicSeconds() + timeout_seconds;
  while (true) {
    if (auto usage = reap(false)) return usage;
    if (monotonicSeconds() >= deadline) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

}  // namespace modslam
