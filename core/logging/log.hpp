// Logging through spdlog with one format for every process: time, logger (thread group or tool), level,
// message. Loggers are named after the part of the system that speaks ("tracking", "mapping", "dds", ...).
#pragma once

#include <memory>
#include <string>

#include <spdlog/spdlog.h>

namespace modslam::log {

// Sets the global level ("trace", "debug", "info", "warn", "error", "off") and the common pattern. Safe to
// call more than once; throws std::invalid_argument for an unknown level name.
void configure(const std::string& level = "info");

// The named logger, created on first use with the common sink and pattern. Thread-safe.
std::shared_ptr<spdlog::logger> get(const std::string& name);

}  // namespace modslam::log
