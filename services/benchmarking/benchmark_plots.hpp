// The PNG plots of modslam_bench's report, drawn with the OpenCV chart renderer (services/reporting/chart):
// the trajectory from above against the ground truth, the ATE over time, the latency histogram, the stage
// timings over the sequence, the map size over time and, for the RTAB-Map-style composition, its memory
// (working and long-term memory, vocabulary, iteration time). They show the median run
// (benchmark_report.hpp), the compared composition's median run (--compare-config) and the baselines, so a
// person sees at a glance what happened: where it drifted, when a loop closed, which stage took the time.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "services/benchmarking/benchmark_report.hpp"

namespace modslam {

// Writes the plots into `directory`; returns their file names, in reading order.
std::vector<std::string> writeBenchmarkPlots(const BenchmarkInputs& inputs,
                                             const std::filesystem::path& directory);

}  // namespace modslam
