// What every composition's running threads offer the services that feed and read them (modslamd,
// modslam_run, the benchmarks): frames in, one tracking result per accepted frame out, the map as versioned
// snapshots, counters and the groups' reports. makeSlamSystem() builds the composition the YAML names
// (`composition: orbslam2` or `rtabmap`), so a service never knows which one it runs.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "components/storage/keyframe_map.hpp"
#include "core/camera/calibration.hpp"
#include "core/composition/component_registry.hpp"
#include "core/composition/composition.hpp"
#include "core/concurrency/bounded_queue.hpp"
#include "core/concurrency/versioned_snapshot.hpp"
#include "core/sensor/odometry_stream.hpp"
#include "services/loop_closing/loop_closer.hpp"
#include "services/mapping/local_mapper.hpp"
#include "services/maps/map_file.hpp"
#include "services/memory/memory_report.hpp"
#include "services/tracking/tracking_result.hpp"

namespace modslam {

// What a caller may change about how the composition runs (not what it computes).
struct PipelineOverrides {
  bool sequential = false;
  // Mapping inserts keyframes and does nothing else (no triangulation, fusion, local BA or culling); with
  // without_loop_closing, the tracking-only baseline of the same composition, for comparisons.
  bool insertion_only_mapping = false;
  // The composition's loop_closing section is read and checked but not run (mapping without loop closing).
  bool without_loop_closing = false;
  std::optional<OverflowPolicy> input_policy;  // offline runs block instead of dropping frames
  std::optional<OverflowPolicy> result_policy;
  // The RTAB-Map-style composition's long-term memory file, when the composition does not name one
  // (modslam_run puts it in its output folder).
  std::string long_term_memory_file;
  // The external odometry source the RTAB-Map-style composition's `external_odometry` estimator reads
  // (filled by the caller: a whole file offline, a topic live). The ORB-SLAM2-style composition reads none.
  std::shared_ptr<const OdometryStream> external_odometry;
  // A map to continue (loaded from a map file by the caller): the composition starts with it and relocalises
  // in it from the first frame. Refused (ConfigError) when it was made by another composition, camera or
  // descriptor kind, or the composition cannot load maps.
  std::shared_ptr<const SavedMap> map;
  bool localization = false;  // start in localisation-only mode (setLocalization)
};

enum class RejectReason : std::uint8_t {
  kInvalidStamp,
  kDuplicateStamp,
  kOutOfOrderStamp,
  kBadFrame,
  kCount
};
const char* rejectReasonName(RejectReason reason);  // "invalid_stamp", ... as the status topic reports them

struct PipelineCounters {
  // ORB-SLAM2-style: input -> tracking -> results, keyframes -> mapping -> loop_keyframes -> loop closing.
  // RTAB-Map-style: input -> odometry -> results, keyframes = locations -> memory (loop_keyframes unused).
  QueueCounters input, results, keyframes, loop_keyframes;
  std::map<std::string, std::uint64_t> rejected;  // reason name -> count
  std::uint64_t tracked = 0, lost = 0, keyframes_inserted = 0;
  std::uint64_t mapping_failures = 0;  // batches a mapping component threw on (logged as errors)
  std::uint64_t loops_closed = 0;
  std::uint64_t loops_refused = 0;  // verified, but asking for more correction than the drift explains
  std::uint64_t loop_closing_failures = 0;  // keyframes a loop-closing component threw on (logged)
  // Multi-session: maps started after a long loss, and loops that merged two maps.
  std::uint64_t maps_started = 0, maps_merged = 0;
  // Thread CPU time each group spent on its work (tracking frames, mapping batches, loop lookups, corrections
  // and global adjustments; RTAB-Map-style: odometry frames, memory iterations), in seconds: the whole
  // compute behind the frames, beside tracking's latency.
  double tracking_cpu_s = 0, mapping_cpu_s = 0, loop_closing_cpu_s = 0;
  std::optional<MemoryTotals> memory;  // RTAB-Map-style: the memory group's sizes and totals
};

// The stamp checks every composition applies before a frame reaches its threads, with the rejection counts
// by reason (logged: the first few of each reason, then every 100th). Called from the one submitting thread.
class InputAdmission {
 public:
  // False (counted, logged) for a non-finite stamp or one not after the previous accepted frame's.
  bool admit(double stamp);
  void startNewStream() { last_stamp_.reset(); }
  void reject(RejectReason reason, const std::string& detail);
  std::map<std::string, std::uint64_t> rejected() const;

 private:
  std::optional<double> last_stamp_;
  std::array<std::atomic<std::uint64_t>, static_cast<std::size_t>(RejectReason::kCount)> rejected_{};
};

class SlamSystem {
 public:
  virtual ~SlamSystem() = default;

  virtual void start() = 0;
  // Accepts a frame (stamped `received` now). Returns false if it was rejected or dropped by the queue.
  bool submit(SensorFrame frame);
  virtual bool submit(TracedFrame frame) = 0;
  // The next submitted frame may be stamped earlier than the last one: a restarted camera or player begins a
  // new stream. Called from the submitting thread; the map is kept.
  virtual void startNewStream() = 0;
  virtual std::optional<TrackingResult> nextResult(std::chrono::microseconds timeout) = 0;
  // Processes everything already accepted, then joins the threads. Idempotent.
  virtual void stop() = 0;

  // The map as keyframes and points (RTAB-Map-style: working memory's locations and their own points).
  virtual std::shared_ptr<const Versioned<KeyframeMap>> map() const = 0;
  // Map poses are of the camera as tracked (the rectified left camera for raw stereo rigs); this gives the
  // pose of the camera as calibrated, the frame ground truth is expressed in.
  virtual SE3 toCalibratedCamera(const SE3& T_world_tracked) const = 0;
  virtual PipelineCounters counters() const = 0;

  // The map as a map file holds it, from immutable snapshots (tracking never waits for it), for the caller
  // to write with saveMap(); from any thread. Null for a composition that cannot save its map.
  virtual std::shared_ptr<const SavedMap> saveableMap() const { return nullptr; }
  // Localisation only from the next frame on (true), or mapping again (false); from any thread. False when
  // the composition has no such mode.
  virtual bool setLocalization(bool /*localization*/) { return false; }
  virtual bool localization() const { return false; }

  // The groups' reports so far; a composition without such a group reports none.
  virtual std::vector<KeyframeMappingReport> mappingReports() const { return {}; }
  virtual std::vector<PlaceRecognitionReport> placeRecognitionReports() const { return {}; }
  virtual std::vector<LoopClosureReport> loopClosureReports() const { return {}; }
  virtual std::vector<MemoryIterationReport> memoryReports() const { return {}; }
};

// "idle" (SCHED_IDLE: only when no other thread wants the core), "low" (nice 10) or "normal", for the calling
// thread; a failure is harmless and only logged.
void lowerThisThreadsPriority(const std::string& priority, const char* thread);

// The composition's threads, by its `composition:` name; throws ConfigError for an unknown one.
std::unique_ptr<SlamSystem> makeSlamSystem(Composition& composition, const ComponentRegistry& registry,
                                           const CameraCalibration& calibration,
                                           const PipelineOverrides& overrides = {});

}  // namespace modslam
