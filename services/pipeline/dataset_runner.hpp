// Runs the pipeline over a recorded dataset: feeds its frames (as fast as tracking keeps up, or paced at the
// recorded rate), collects every tracking result, and writes the run's outputs (trajectory.txt,
// keyframes.txt, timings.json). Used by modslam_run, the tests and the benchmarks.
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "services/datasets/dataset.hpp"
#include "services/pipeline/slam_pipeline.hpp"

namespace modslam {

struct DatasetRunOptions {
  bool realtime = false;    // pace frames at the dataset's rate (frames may then be dropped by policy)
  bool sequential = false;  // tracking and mapping on the caller's thread (deterministic)
  bool insertion_only_mapping = false;  // the tracking-only baseline: mapping only inserts keyframes
  bool without_loop_closing = false;    // mapping as composed, loop closing left out
  std::size_t first_frame = 0;
  std::size_t max_frames = 0;  // 0 = all
  // Lets a test replace frame i (e.g. a black frame) before it is submitted.
  std::function<void(std::size_t index, SensorFrame& frame)> modify_frame;
};

struct DatasetRunResult {
  std::vector<TrackingResult> results;  // one per submitted frame that reached tracking, in order
  Trajectory trajectory;                // camera poses of the frames with a valid pose, as tracked (online)
  // The same frames re-expressed through their reference keyframes in the final map: what every later local
  // BA and loop correction made of them (ORB-SLAM2's saved trajectory). A frame whose reference keyframe the
  // final map does not know keeps its tracked pose (counted in final_unreferenced).
  Trajectory final_trajectory;
  std::size_t final_unreferenced = 0;
  Trajectory keyframes;  // keyframe poses in the final map version
  PipelineCounters counters;
  std::vector<KeyframeMappingReport> mapping;             // one per keyframe the mapping group processed
  std::vector<PlaceRecognitionReport> place_recognition;  // one per keyframe loop closing looked up
  std::vector<LoopClosureReport> loop_closures;
  std::shared_ptr<const Versioned<KeyframeMap>> map;
  std::size_t frames_submitted = 0;
  double wall_seconds = 0;
};

DatasetRunResult runOnDataset(const Dataset& dataset, Composition& composition,
                              const ComponentRegistry& registry, const CameraCalibration& calibration,
                              const DatasetRunOptions& options);

// Fills everything but `results`, `frames_submitted` and `wall_seconds` from a stopped pipeline and the
// results it produced (also used by modslamd --report-out, so both write the same outputs).
void completeRun(DatasetRunResult& run, const SlamPipeline& pipeline);

// Per-frame stage durations and their summaries, and per-keyframe mapping durations and counts with
// theirs, as written to timings.json.
nlohmann::json timingsJson(const DatasetRunResult& run);
void writeRunOutputs(const DatasetRunResult& run, const std::filesystem::path& directory);

}  // namespace modslam
