// Distribution summaries of per-frame durations (milliseconds): what timings.json and the benchmarks report.
#pragma once

#include <cstddef>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace modslam {

struct LatencySummary {
  std::size_t count = 0;
  double mean = 0, p50 = 0, p90 = 0, p99 = 0, max = 0;
};

// Percentiles by linear interpolation between order statistics (numpy's default), so figures agree with
// what users compute from timings.json themselves.
LatencySummary summarizeLatency(std::vector<double> samples_ms);
nlohmann::json toJson(const LatencySummary& summary);

}  // namespace modslam
