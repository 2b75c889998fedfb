// SIGINT/SIGTERM handling for the DDS tools: the signals are blocked and then waited for synchronously, so
// no handler runs inside Fast DDS's threads and shutdown happens on the tool's own thread, in order.
#pragma once

#include <chrono>
#include <optional>

namespace modslam::dds {

// Blocks SIGINT and SIGTERM in the calling thread. Threads started afterwards inherit the mask, so call
// it first thing in main(), before a DDS participant starts its threads: then only
// waitForTerminationSignal() ever sees the signals.
void blockTerminationSignals();

// Waits up to `timeout` (zero: just polls) for a blocked SIGINT or SIGTERM; returns the signal number.
std::optional<int> waitForTerminationSignal(std::chrono::milliseconds timeout);

}  // namespace modslam::dds
