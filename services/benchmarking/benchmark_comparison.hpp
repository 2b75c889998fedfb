// modslam_bench --compare-config: two compositions' figures side by side, as rows of report["comparison"].
// Both were measured in the same invocation over the same frames, their runs alternating (A, B, A, B, ...)
// so that a machine whose speed varies between sessions slows both alike; so each speed is given beside the
// other as the ratio B / A rather than as an absolute to compare with another session's.
// A figure that a composition has no group for (the ORB-SLAM2-style composition has no memory iterations,
// the RTAB-Map-style one no local mapping) is not applicable to it, with the reason, never a zero.
#pragma once

#include <nlohmann/json.hpp>

namespace modslam {

// `a` and `b` are report["comparison"]["compositions"] entries: {"composition": Composition::name(),
// "aggregate": benchmark_report's aggregate of its runs, "pipeline_process": the resources entry of the
// process that ran its pipeline}. Returns an array of rows in reading order, each
//   {"section": "accuracy" | "tracking" | "per_iteration" | "memory", "figure": what it is,
//    "unit": of the values ("m", "deg", "ms", "s", "MiB", "fps", "count"),
//    "values": [a's, b's] (null where not applicable or not measured),
//    "not_applicable": [why not for a, why not for b] (null where it applies),
//    "ratio_b_over_a": b / a, only on rows that compare like with like (null when either value is missing)}.
nlohmann::json compositionRows(const nlohmann::json& a, const nlohmann::json& b);

}  // namespace modslam
