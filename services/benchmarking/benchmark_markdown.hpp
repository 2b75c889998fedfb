// report.md and the terminal summary of modslam_bench, rendered from report.json alone (benchmark_report.hpp)
// so that every number shown is one measured in that run. Figures: ATE / RPE in cm (and deg), durations in
// ms, memory in MiB; "-" where a figure does not exist (no ground truth, no loop, no baseline).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace modslam {

std::string benchmarkMarkdown(const nlohmann::json& report);
// The lines a terminal shows at the end: accuracy and time per frame beside each baseline, with ratios,
// and the end-to-end latency.
std::string benchmarkSummary(const nlohmann::json& report);

}  // namespace modslam
