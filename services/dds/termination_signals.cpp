#include "services/dds/termination_signals.hpp"

#include <csignal>
#include <pthread.h>

namespace modslam::dds {

namespace {
sigset_t terminationSignals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  return set;
}
}  // namespace

void blockTerminationSignals() {
  const sigset_t set = terminationSignals();
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
}

std::optional<int> waitForTerminationSignal(std::chrono::milliseconds timeout) {
  const sigset_t set = terminationSignals();
  const auto seconds = std::chrono::duration_cast<std::chrono::seconds>(timeout);
  const timespec wait{static_cast<time_t>(seconds.count()),
                      static_cast<long>(std::chrono::nanoseconds(timeout - seconds).count())};
  // EAGAIN (timeout) and EINTR (another signal) both mean "not asked to stop": callers poll in a loop.
  const int signal = sigtimedwait(&set, nullptr, &wait);
  if (signal > 0) return signal;
  return std::nullopt;
}

}  // namespace modslam::dds
