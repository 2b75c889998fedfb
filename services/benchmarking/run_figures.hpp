// The figures of one benchmark run, read back from its folder: accuracy of the final and the online
// trajectory against the dataset's ground truth (the same evaluation as modslam_eval), per-frame stage
// latencies, frames processed / dropped / lost, achieved fps, and the processes' CPU time and peak memory.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "services/benchmarking/benchmark_runs.hpp"
#include "services/datasets/dataset.hpp"
#include "services/evaluation/trajectory_evaluation.hpp"

namespace modslam {

struct RunFigures {
  int index = 0;
  bool succeeded = false;
  std::string failure;
  // Final: every frame through the final map (after local BA and loop corrections); online: each pose as it
  // was published (in dds mode: as the subscriber received it). Empty without ground truth or poses.
  std::optional<TrajectoryEvaluation> final_accuracy, online_accuracy;
  std::string accuracy_note;  // why there is no accuracy, when there is none
  // Per-frame durations (ms) under timings.json's names; in dds mode also "publish_to_receive" (sensor
  // publish -> pose received by the subscriber) and "transport" (sensor publish -> frame in modslamd).
  std::map<std::string, std::vector<double>> stage_ms;
  nlohmann::json timings;            // the run's timings.json
  std::size_t frames_expected = 0;   // frames the dataset fed
  std::size_t frames_processed = 0;  // that came out as a result (in dds mode: a pose received)
  std::size_t frames_with_pose = 0, frames_lost = 0, frames_rejected = 0;
  double fps = 0;  // processed frames per second of the run's wall time
  std::vector<ProcessRecord> processes;
  std::size_t framesDropped() const {
    return frames_expected > frames_processed ? frames_expected - frames_processed : 0;
  }
};

// j[path[0]][path[1]]..., or null when a key is missing (const operator[] on a missing key is undefined;
// an older or partial timings.json may lack a section).
const nlohmann::json& jsonAt(const nlohmann::json& j, std::initializer_list<const char*> path);

RunFigures analyseRun(const RunRecord& run, const Dataset& dataset, std::size_t frames_expected);

// The per-frame stage names the reports list, in pipeline order, with what each covers.
struct StageDescription {
  const char* name;
  const char* covers;
};
const std::vector<StageDescription>& reportedStages();

}  // namespace modslam
