// Helpers for in-process DDS tests: a domain id no other test process is likely to use, and the
// shared-memory files this process maps, so a test can check its participants removed them all.
#pragma once

#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <thread>
#include <unistd.h>

namespace modslam::testing {

// `base` separates test files (each test case runs in its own process under CTest); the pid separates
// concurrent runs. Ids span [base, base + 30); domain ids above 232 do not map to valid UDP ports.
inline int freshDomainId(int base) {
  return base + static_cast<int>(::getpid() % 30);
}

// Every /dev/shm file mapped into this process now (Fast DDS maps its segments and port queues).
inline std::set<std::filesystem::path> sharedMemoryFilesMappedHere() {
  std::set<std::filesystem::path> files;
  std::ifstream maps("/proc/self/maps");
  for (std::string line; std::getline(maps, line);) {
    const auto at = line.find("/dev/shm/");
    if (at != std::string::npos) files.insert(line.substr(at));
  }
  return files;
}

// Polls `condition` until it holds or `timeout` passes; returns whether it held.
template <class Condition>
bool eventually(Condition condition, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!condition()) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

}  // namespace modslam::testing
