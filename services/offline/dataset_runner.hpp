// Runs the pipeline over a recorded dataset: feeds its frames in one of four modes (paced at the recorded
// rate without dropping, the default; realtime, dropping as a live camera's queue does; unpaced; sequential),
// collects every tracking result, and writes the run's outputs (trajectory.txt, keyframes.txt, timings.json).
// A frame the dataset cannot load ends the run cleanly (or is skipped and counted): the frames before it
// keep their results. Used by modslam_run, the tests and the benchmarks.
#pragma once

#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "services/datasets/dataset.hpp"
#include "services/pipeline/slam_system.hpp"
#include "services/reporting/latency_statistics.hpp"

namespace modslam {

// How the threaded pipeline is fed. The mapping and loop-closing threads run at idle priority beside
// tracking, so how many keyframes they can process depends on the wall time between frames: the mode decides
// whether a run's result depends on how fast the machine tracks.
enum class Pacing {
  // A live camera's timing without its losses: each frame is submitted no earlier than its recorded interval
  // after the previous one, but the input queue blocks instead of dropping. Every frame is tracked on any
  // machine, and mapping and loop closing get at least the wall time per frame a live camera gives them. When
  // tracking falls behind, the reader waits (DatasetRunResult::lateness_ms says by how much) and the run
  // takes longer than the recording; it never catches up in a burst, which would shorten mapping's time.
  // Wall time, not CPU: the idle-priority threads still yield to other processes loading the machine, as they
  // would live; only `sequential` gives the same result under any load.
  kPaced,
  // A live camera: frames on the recorded schedule into the composition's input policy (drop_oldest), so the
  // frames tracking cannot keep up with are dropped (counters.input.dropped).
  kRealtime,
  // As fast as tracking takes them (the queue blocks): the quickest run, but mapping and loop closing may see
  // fewer keyframes than a live camera would give them, so the result depends on the machine's speed.
  kUnpaced,
};
const char* pacingName(Pacing pacing);        // "paced", "realtime", "unpaced"
Pacing parsePacing(const std::string& name);  // throws std::invalid_argument

// What to do with a frame the dataset cannot load (DatasetError: a missing, truncated or undecodable file).
enum class UnreadableFramePolicy {
  kStop,  // end the run there: the frames before it are processed and reported
  kSkip,  // leave the frame out (a gap in time, as a camera that lost a frame) and count it
};

// A reader's lateness above this counts the frame as late (modslam_play counts its frames the same way).
inline constexpr std::chrono::milliseconds kLateFrameThreshold{5};

struct DatasetRunOptions {
  Pacing pacing = Pacing::kPaced;
  // Tracking, mapping and loop closing on the caller's thread, one frame at a time (deterministic); `pacing`
  // is then not used.
  bool sequential = false;
  bool insertion_only_mapping = false;  // the tracking-only baseline: mapping only inserts keyframes
  bool without_loop_closing = false;    // mapping as composed, loop closing left out
  std::size_t first_frame = 0;
  std::size_t max_frames = 0;  // 0 = all
  UnreadableFramePolicy unreadable = UnreadableFramePolicy::kStop;
  // The RTAB-Map-style composition's long-term memory database, when its composition names no file
  // (modslam_run: OUT/long_term_memory.db); empty: in memory.
  std::string long_term_memory_file;
  // The recorded external odometry the RTAB-Map-style composition's `external_odometry` estimator reads
  // (modslam_run: --odometry FILE or the dataset's odometry.txt), complete and closed; null: none.
  std::shared_ptr<const OdometryStream> external_odometry;
  // A map to continue (modslam_run --map), localisation only (--localization), and where to save the map
  // when the run ends (--save-map; empty: not saved).
  std::shared_ptr<const SavedMap> map;
  bool localization = false;
  std::filesystem::path save_map_file;
  // Lets a test replace frame i (e.g. a black frame) before it is submitted.
  std::function<void(std::size_t index, SensorFrame& frame)> modify_frame;
};

// "sequential", or the pacing's name: how the run fed its frames, as timings.json records it.
std::string runModeName(const DatasetRunOptions& options);

struct UnreadableFrame {
  std::size_t index = 0;  // in the dataset
  double stamp = 0;
  std::string error;  // the DatasetError's message, which names the file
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
  std::vector<MemoryIterationReport> memory;  // RTAB-Map-style: one per memory iteration
  std::shared_ptr<const Versioned<KeyframeMap>> map;
  // runModeName() of the options; "live" for a stream the pipeline did not feed itself (modslamd's report).
  std::string mode = "live";
  std::size_t frames_in_range = 0;  // frames the options selected (first_frame, max_frames)
  std::size_t frames_submitted = 0;
  // With UnreadableFramePolicy::kStop: the frame the run stopped at (nothing after it was submitted).
  std::optional<UnreadableFrame> stopped_at;
  std::vector<UnreadableFrame> skipped;  // with UnreadableFramePolicy::kSkip, in order
  // Paced and realtime runs: per submitted frame, how long after it was due the reader handed it over (it
  // waited for room in the queue, or loading took longer than the frame interval); empty otherwise.
  LatencySummary lateness_ms;
  std::size_t late_frames = 0;  // lateness above kLateFrameThreshold
  // How much later than the recording's timing the last frame was handed over: what the paced reader's waits
  // added up to (0 when tracking kept up).
  double behind_seconds = 0;
  double recorded_seconds = 0;  // stamp span of the submitted frames
  double wall_seconds = 0;
  // With DatasetRunOptions::save_map_file: the file written, or why it was not (the run's results stand).
  std::optional<MapFileWrite> map_saved;
  std::string map_save_error;
};

DatasetRunResult runOnDataset(const Dataset& dataset, Composition& composition,
                              const ComponentRegistry& registry, const CameraCalibration& calibration,
                              const DatasetRunOptions& options);

// Per-frame stage durations and their summaries, and per-keyframe mapping durations and counts with
// theirs, as written to timings.json; also how the frames were fed (mode, reader lateness, unreadable
// frames).
nlohmann::json timingsJson(const DatasetRunResult& run);
void writeRunOutputs(const DatasetRunResult& run, const std::filesystem::path& directory);

}  // namespace modslam
