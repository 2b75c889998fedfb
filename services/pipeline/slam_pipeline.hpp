// The ORB-SLAM2-style composition as running threads: the tracking, mapping and loop-closing groups, joined
// by bounded lock-free queues, with the map store behind its versioned snapshot interface.
//
//   submit() --[input queue]--> tracking thread --[result queue]--> nextResult()
//                                   |  reads map snapshots              ^ map snapshots
//                                   +--[keyframe queue, block]--> mapping thread (LocalMapper, the single
//                                   |                             writer of the map store)
//                                   |                                   | [loop queue] keyframes mapped
//                                   |                                   v
//                                   |   loop-closing thread (LoopCloser): reads map snapshots, queues
//                                   |   each loop correction into the keyframe queue as one batch
//                                   +-- relocalisation queries the loop closer's keyframe database versions
//
// `sequential` runs the same stages on the caller's thread (tracking, then mapping and loop closing drain
// their queues) for deterministic tests; otherwise each group has its own thread. Inputs that cannot be
// tracked (wrong type or size, non-increasing stamps) are rejected with a counted reason and never reach the
// tracker.
#pragma once

#include <array>
#include <atomic>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "components/storage/keyframe_map_store.hpp"
#include "core/composition/component_registry.hpp"
#include "core/composition/composition.hpp"
#include "core/concurrency/bounded_queue.hpp"
#include "services/loop_closing/loop_closer.hpp"
#include "services/mapping/local_mapper.hpp"
#include "services/tracking/tracker.hpp"

namespace modslam {

// Queue sizes and policies, from the composition's `tracking.settings` (input_queue, input_overflow,
// result_queue, keyframe_queue).
struct PipelineOptions {
  std::size_t input_capacity = 4;
  OverflowPolicy input_policy = OverflowPolicy::kDropOldest;  // live cameras: keep the freshest frame
  std::size_t result_capacity = 64;
  OverflowPolicy result_policy = OverflowPolicy::kDropOldest;
  std::size_t keyframe_capacity = 16;  // keyframes are never dropped: tracking waits if mapping lags
};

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
  QueueCounters input, results, keyframes, loop_keyframes;
  std::map<std::string, std::uint64_t> rejected;  // reason name -> count
  std::uint64_t tracked = 0, lost = 0, keyframes_inserted = 0;
  std::uint64_t mapping_failures = 0;  // batches a mapping component threw on (logged as errors)
  std::uint64_t loops_closed = 0;
  std::uint64_t loops_refused = 0;  // verified, but asking for more correction than the drift explains
  std::uint64_t loop_closing_failures = 0;  // keyframes a loop-closing component threw on (logged)
  // Thread CPU time each group spent on its work (tracking frames, mapping batches, loop lookups, corrections
  // and global adjustments), in seconds: the whole compute behind the frames, beside tracking's latency.
  double tracking_cpu_s = 0, mapping_cpu_s = 0, loop_closing_cpu_s = 0;
};

class SlamPipeline {
 public:
  SlamPipeline(Composition& composition, const ComponentRegistry& registry,
               const CameraCalibration& calibration, const PipelineOverrides& overrides = {});
  ~SlamPipeline();
  SlamPipeline(const SlamPipeline&) = delete;
  SlamPipeline& operator=(const SlamPipeline&) = delete;

  void start();
  // Accepts a frame (stamped `received` now). Returns false if it was rejected or dropped by the queue.
  bool submit(SensorFrame frame);
  bool submit(TracedFrame frame);
  // The next submitted frame may be stamped earlier than the last one: a restarted camera or player begins a
  // new stream. Called from the submitting thread; the map and the tracker's state are kept.
  void startNewStream() { last_stamp_.reset(); }
  template <class Rep, class Period>
  std::optional<TrackingResult> nextResult(std::chrono::duration<Rep, Period> timeout) {
    return results_.pop(timeout);
  }
  // Processes everything already accepted, then joins the threads. Idempotent.
  void stop();

  std::shared_ptr<const Versioned<KeyframeMap>> map() const { return store_->snapshot(); }
  // Map poses are of the camera as tracked (the rectified left camera for raw stereo rigs); this gives the
  // pose of the camera as calibrated, the frame ground truth is expressed in.
  SE3 toCalibratedCamera(const SE3& T_world_tracked) const {
    return tracker_->toCalibratedCamera(T_world_tracked);
  }
  PipelineCounters counters() const;
  // What the mapping group did per keyframe so far.
  std::vector<KeyframeMappingReport> mappingReports() const { return mapper_->reports(); }
  // What the loop-closing group did so far (empty without a loop_closing section).
  std::vector<PlaceRecognitionReport> placeRecognitionReports() const {
    return closer_ ? closer_->placeRecognitionReports() : std::vector<PlaceRecognitionReport>{};
  }
  std::vector<LoopClosureReport> loopClosureReports() const {
    return closer_ ? closer_->loopClosureReports() : std::vector<LoopClosureReport>{};
  }

 private:
  struct Configuration {
    PipelineOptions options;
    TrackingSettings tracking;
    MappingSettings mapping;
    LoopClosingSettings loop_closing;
    bool sequential = false;
  };
  static Configuration configure(Composition& composition, const PipelineOverrides& overrides);
  // `descriptors`: the tracking extractor's kind, read once for the mapping and loop-closing groups'
  // contract.
  SlamPipeline(Composition& composition, const ComponentRegistry& registry,
               const CameraCalibration& calibration, const PipelineOverrides& overrides,
               const DescriptorKind& descriptors);
  SlamPipeline(Composition& composition, const ComponentRegistry& registry,
               const CameraCalibration& calibration, const Configuration& configuration,
               MappingSlots mapping_slots, std::optional<LoopClosingSlots> loop_slots);

  void trackingLoop();
  void mappingLoop();
  void loopClosingLoop();
  void closeLoops(SampleId keyframe);  // the loop-closing group's step for one mapped keyframe
  void adjustGlobally();
  void drainSequentially();
  void process(TracedFrame frame);
  void map(const MapChange& change);  // the mapping group's step for one batch
  void reject(RejectReason reason, const std::string& detail);

  const bool sequential_;
  const std::string mapping_priority_, loop_closing_priority_;
  std::shared_ptr<KeyframeMapStorage> store_;
  IdAllocator<SampleId> sample_ids_;
  IdAllocator<LandmarkId> landmark_ids_;
  BoundedQueue<TracedFrame> input_;
  BoundedQueue<TrackingResult> results_;
  BoundedQueue<MapChange> keyframes_;
  // Mapped keyframes for loop closing. Mapping never waits on it (drop_newest, counted): were both groups
  // to wait on each other's full queue, neither would move.
  BoundedQueue<SampleId> loop_keyframes_;
  // Thread CPU per group, in ms (PipelineCounters): each is added to only by the thread doing that group's
  // work (all three by the caller in sequential mode), read by any.
  std::atomic<double> tracking_cpu_ms_{0}, mapping_cpu_ms_{0}, loop_closing_cpu_ms_{0};
  std::atomic<std::uint64_t> batches_mapped_{0};  // keyframe-queue batches mapping has finished
  std::atomic<bool> mapping_busy_{false};  // mapping is working on a batch (read by the keyframe decision)
  std::unique_ptr<Tracker> tracker_;
  std::unique_ptr<LocalMapper> mapper_;
  std::unique_ptr<LoopCloser> closer_;
  std::thread tracking_thread_, mapping_thread_, loop_closing_thread_;
  std::atomic<bool> stopping_{false};
  bool started_ = false;

  std::optional<double> last_stamp_;  // submit() is called from one producer thread
  std::array<std::atomic<std::uint64_t>, static_cast<std::size_t>(RejectReason::kCount)> rejected_{};
  std::atomic<std::uint64_t> tracked_{0}, lost_{0}, keyframes_inserted_{0}, mapping_failures_{0},
      loops_closed_{0}, loop_closing_failures_{0};
};

}  // namespace modslam
