#include "services/benchmarking/benchmark_comparison.hpp"

#include <optional>
#include <string>

namespace modslam {

namespace {

using nlohmann::json;

// The background group a figure comes from; a composition without it has no such figure.
enum class Group {
  kAny,          // every composition: accuracy, tracking, frames, CPU, process memory, the final map
  kPerKeyframe,  // ORB-SLAM2-style local mapping and loop closing, one report per keyframe
  kMemory,       // RTAB-Map-style memory: one iteration per location, working and long-term memory
};

struct RowSpec {
  const char* section;
  const char* figure;
  const char* unit;
  const char* pointer;  // into a composition's entry
  Group group = Group::kAny;
  bool ratio = false;  // like with like: B / A is given
  // Where a composition with the memory group counts the same figure, when elsewhere (its loops).
  const char* memory_pointer = nullptr;
};

bool hasMemoryGroup(const std::string& composition) {
  return composition == "rtabmap";
}

// Why `composition` has no figure of `group`; nothing when it has.
std::optional<std::string> notApplicable(Group group, const std::string& composition) {
  if (group == Group::kMemory && !hasMemoryGroup(composition))
    return composition == "orbslam2"
               ? "ORB-SLAM2-style: no memory group (no memory iterations, working or long-term memory); its "
                 "background work is per keyframe, local mapping and loop closing"
               : composition + ": no memory group";
  if (group == Group::kPerKeyframe && composition != "orbslam2")
    return hasMemoryGroup(composition) ? "RTAB-Map-style: no local-mapping or loop-closing group; its memory "
                                         "iteration does both, per location"
                                       : composition + ": no local-mapping or loop-closing group";
  return std::nullopt;
}

const std::vector<RowSpec>& rowSpecs() {
  static const std::vector<RowSpec> rows = {
      {"accuracy", "ATE RMSE, final", "m", "/aggregate/accuracy/final/ate_rmse_m", Group::kAny, true},
      {"accuracy", "ATE RMSE, online", "m", "/aggregate/accuracy/online/ate_rmse_m", Group::kAny, true},
      {"accuracy", "RPE(1 s) translation RMSE, final", "m", "/aggregate/accuracy/final/rpe_trans_rmse_m",
       Group::kAny, true},
      {"accuracy", "RPE(1 s) translation RMSE, online", "m", "/aggregate/accuracy/online/rpe_trans_rmse_m",
       Group::kAny, true},
      {"accuracy", "RPE(1 s) rotation RMSE, final", "deg", "/aggregate/accuracy/final/rpe_rot_rmse_deg",
       Group::kAny, true},
      {"accuracy", "RPE(1 s) rotation RMSE, online", "deg", "/aggregate/accuracy/online/rpe_rot_rmse_deg",
       Group::kAny, true},
      {"accuracy", "matched poses, final", "count", "/aggregate/accuracy/final/matched_poses"},

      {"tracking", "tracking thread p50", "ms", "/aggregate/latency_ms/tracking/p50_ms", Group::kAny, true},
      {"tracking", "tracking thread p90", "ms", "/aggregate/latency_ms/tracking/p90_ms", Group::kAny, true},
      {"tracking", "tracking thread p99", "ms", "/aggregate/latency_ms/tracking/p99_ms", Group::kAny, true},
      {"tracking", "features p50", "ms", "/aggregate/latency_ms/features/p50_ms", Group::kAny, true},
      {"tracking", "end to end p50", "ms", "/aggregate/latency_ms/end_to_end/p50_ms", Group::kAny, true},
      {"tracking", "end to end p99", "ms", "/aggregate/latency_ms/end_to_end/p99_ms", Group::kAny, true},
      {"tracking", "tracking thread CPU per frame", "ms", "/aggregate/compute/tracking_cpu_ms_per_frame",
       Group::kAny, true},
      {"tracking", "background groups' CPU per frame", "ms", "/aggregate/compute/background_cpu_ms_per_frame",
       Group::kAny, true},
      {"tracking", "all threads' CPU per frame", "ms", "/aggregate/compute/cpu_ms_per_frame", Group::kAny,
       true},
      {"tracking", "achieved fps", "fps", "/aggregate/frames/fps_median", Group::kAny, true},
      {"tracking", "frames with a pose", "count", "/aggregate/frames/with_pose_median"},
      {"tracking", "frames dropped", "count", "/aggregate/frames/dropped_median"},
      {"tracking", "frames lost", "count", "/aggregate/frames/lost_median"},

      {"per_iteration", "memory iterations per run", "count", "/aggregate/memory/iterations_median",
       Group::kMemory},
      {"per_iteration", "memory iteration p50", "ms", "/aggregate/memory/iteration_ms/p50_ms", Group::kMemory,
       true},
      {"per_iteration", "memory iteration p99", "ms", "/aggregate/memory/iteration_ms/p99_ms", Group::kMemory,
       true},
      {"per_iteration", "memory iteration max", "ms", "/aggregate/memory/iteration_ms/max_ms", Group::kMemory,
       true},
      {"per_iteration", "memory iteration CPU p50", "ms", "/aggregate/memory/iteration_cpu_ms/p50_ms",
       Group::kMemory, true},
      {"per_iteration", "memory iteration CPU p99", "ms", "/aggregate/memory/iteration_cpu_ms/p99_ms",
       Group::kMemory, true},
      {"per_iteration", "keyframes mapped per run", "count", "/aggregate/mapping/keyframes_median",
       Group::kPerKeyframe},
      {"per_iteration", "local mapping per keyframe p50", "ms", "/aggregate/mapping/keyframe_ms/p50_ms",
       Group::kPerKeyframe, true},
      {"per_iteration", "local mapping per keyframe p99", "ms", "/aggregate/mapping/keyframe_ms/p99_ms",
       Group::kPerKeyframe, true},
      {"per_iteration", "local mapping per keyframe max", "ms", "/aggregate/mapping/keyframe_ms/max_ms",
       Group::kPerKeyframe, true},
      {"per_iteration", "local mapping CPU per keyframe p50", "ms",
       "/aggregate/mapping/keyframe_cpu_ms/p50_ms", Group::kPerKeyframe, true},
      {"per_iteration", "place recognition per keyframe p50", "ms",
       "/aggregate/loop_closing/place_recognition_ms/p50_ms", Group::kPerKeyframe, true},
      {"per_iteration", "place recognition per keyframe p99", "ms",
       "/aggregate/loop_closing/place_recognition_ms/p99_ms", Group::kPerKeyframe, true},
      {"per_iteration", "loop correction max", "ms", "/aggregate/loop_closing/correction_ms/max_ms",
       Group::kPerKeyframe, true},

      {"memory", "pipeline process peak RSS", "MiB", "/pipeline_process/peak_rss_mib_median", Group::kAny,
       true},
      {"memory", "pipeline process CPU", "s", "/pipeline_process/cpu_s_median", Group::kAny, true},
      {"memory", "keyframes in the final map (RTAB-Map-style: working memory's)", "count",
       "/aggregate/map/keyframes_median"},
      {"memory", "map points in the final map", "count", "/aggregate/map/landmarks_median"},
      {"memory", "loops closed", "count", "/aggregate/loop_closing/loops_median", Group::kAny, false,
       "/aggregate/memory/loops_closed_median"},
      {"memory", "working memory, max (locations)", "count", "/aggregate/memory/working_memory_max_median",
       Group::kMemory},
      {"memory", "long-term memory at the end (locations)", "count",
       "/aggregate/memory/long_term_memory_median", Group::kMemory},
      {"memory", "transferred to long-term memory", "count", "/aggregate/memory/transferred_median",
       Group::kMemory},
      {"memory", "retrieved from long-term memory", "count", "/aggregate/memory/retrieved_median",
       Group::kMemory},
      {"memory", "merged by rehearsal", "count", "/aggregate/memory/merged_median", Group::kMemory},
  };
  return rows;
}

// The number at `pointer` in a composition's entry; null when it is missing (not measured: no ground truth,
// a failed run, over DDS a report not on the topics), not a number, or a percentile of no samples (no loop
// to correct), which latency summaries give as 0.
json valueAt(const json& entry, const char* pointer) {
  const json::json_pointer at(pointer);
  if (!entry.contains(at) || !entry[at].is_number()) return json();
  const json& parent = entry[at.parent_pointer()];
  if (parent.contains("count") && parent["count"] == 0) return json();
  return entry[at];
}

}  // namespace

json compositionRows(const json& a, const json& b) {
  json rows = json::array();
  for (const RowSpec& spec : rowSpecs()) {
    json values = json::array(), not_applicable = json::array();
    for (const json* entry : {&a, &b}) {
      const std::string composition = entry->value("composition", std::string());
      const std::optional<std::string> reason = notApplicable(spec.group, composition);
      const char* pointer =
          spec.memory_pointer && hasMemoryGroup(composition) ? spec.memory_pointer : spec.pointer;
      values.push_back(reason ? json() : valueAt(*entry, pointer));
      not_applicable.push_back(reason ? json(*reason) : json());
    }
    json row = {{"section", spec.section},
                {"figure", spec.figure},
                {"unit", spec.unit},
                {"values", values},
                {"not_applicable", not_applicable}};
    if (spec.ratio)
      row["ratio_b_over_a"] = values[0].is_number() && values[1].is_number() && values[0].get<double>() > 0
                                  ? json(values[1].get<double>() / values[0].get<double>())
                                  : json();
    rows.push_back(std::move(row));
  }
  return rows;
}

}  // namespace modslam
