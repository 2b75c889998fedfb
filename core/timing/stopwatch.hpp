// Wall and thread-CPU clocks for the per-step timings the thread groups report.
#pragma once

#include <chrono>
#include <ctime>

namespace modslam {

// CPU time of the calling thread, in milliseconds: what a step cost, whatever else shared the cores.
inline double threadCpuMs() {
  timespec now{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &now);
  return 1e3 * double(now.tv_sec) + 1e-6 * double(now.tv_nsec);
}

// Wall time between laps (steady clock), in milliseconds.
class Stopwatch {
 public:
  double lapMs() {
    const auto now = std::chrono::steady_clock::now();
    const double ms = std::chrono::duration<double, std::milli>(now - last_).count();
    last_ = now;
    return ms;
  }

 private:
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

}  // namespace modslam
