#include "core/logging/log.hpp"

#include <mutex>
#include <stdexcept>

#include <spdlog/sinks/stdout_color_sinks.h>

namespace modslam::log {

namespace {
constexpr const char* kPattern = "[%Y-%m-%d %H:%M:%S.%e] [%n] [%^%l%$] %v";
std::once_flag g_pattern_once;

void applyPatternOnce() {
  std::call_once(g_pattern_once, [] { spdlog::set_pattern(kPattern); });
}
}  // namespace

void configure(const std::string& level) {
  const auto parsed = spdlog::level::from_str(level);
  // from_str maps unknown names to "off"; only accept "off" when it was asked for.
  if (parsed == spdlog::level::off && level != "off")
    throw std::invalid_argument("unknown log level '" + level + "' (trace, debug, info, warn, error, off)");
  applyPatternOnce();
  spdlog::set_level(parsed);
}

std::shared_ptr<spdlog::logger> get(const std::string& name) {
  applyPatternOnce();
  if (auto existing = spdlog::get(name)) return existing;
  // Log to stderr so tools can print results on stdout; two threads racing here both get a valid logger.
  try {
    auto logger = spdlog::stderr_color_mt(name);
    logger->set_pattern(kPattern);
    logger->set_level(spdlog::get_level());
    return logger;
  } catch (const spdlog::spdlog_ex&) {
    return spdlog::get(name);
  }
}

}  // namespace modslam::log
