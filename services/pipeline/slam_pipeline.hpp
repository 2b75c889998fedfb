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
#include "services/pipeline/slam_system.hpp"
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

class SlamPipeline : public SlamSystem {
 public:
  SlamPipeline(Composition& composition, const ComponentRegistry& registry,
               const CameraCalibration& calibration, const PipelineOverrides& overrides = {});
  ~SlamPipeline() override;
  SlamPipeline(const SlamPipeline&) = delete;
  SlamPipeline& operator=(const SlamPipeline&) = delete;

  void start() override;
  using SlamSystem::submit;
  bool submit(TracedFrame frame) override;
  // The map and the tracker's state are kept.
  void startNewStream() override { admission_.startNewStream(); }
  std::optional<TrackingResult> nextResult(std::chrono::microseconds timeout) override {
    return results_.pop(timeout);
  }
  void stop() override;

  std::shared_ptr<const Versioned<KeyframeMap>> map() const override { return store_->snapshot(); }
  SE3 toCalibratedCamera(const SE3& T_world_tracked) const override {
    return tracker_->toCalibratedCamera(T_world_tracked);
  }
  PipelineCounters counters() const override;
  std::shared_ptr<const SavedMap> saveableMap() const override;
  bool setLocalization(bool localization) override {
    tracker_->setLocalization(localization);
    return true;
  }
  bool localization() const override { return tracker_->localization(); }
  // What the mapping group did per keyframe so far.
  std::vector<KeyframeMappingReport> mappingReports() const override { return mapper_->reports(); }
  // What the loop-closing group did so far (empty without a loop_closing section).
  std::vector<PlaceRecognitionReport> placeRecognitionReports() const override {
    return closer_ ? closer_->placeRecognitionReports() : std::vector<PlaceRecognitionReport>{};
  }
  std::vector<LoopClosureReport> loopClosureReports() const override {
    return closer_ ? closer_->loopClosureReports() : std::vector<LoopClosureReport>{};
  }

 private:
  struct Configuration {
    PipelineOptions options;
    TrackingSettings tracking;
    MappingSettings mapping;
    LoopClosingSettings loop_closing;
    bool sequential = false;
    DescriptorKind descriptors;        // the extractor's
    std::string vocabulary_component;  // the loop_closing.vocabulary slot's ("" without one)
    std::shared_ptr<const SavedMap> map;
    bool localization = false;
  };
  static Configuration configure(Composition& composition, const PipelineOverrides& overrides,
                                 const DescriptorKind& descriptors);
  // The loaded map into the store, the id allocators, loop closing and tracking; throws ConfigError when
  // the map does not fit this composition.
  void restore(const SavedMap& saved, const Configuration& configuration);
  MapCamera mapCamera() const;  // the camera tracking uses, as a map file records it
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

  const bool sequential_;
  const DescriptorKind descriptors_;
  const std::string vocabulary_component_;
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

  InputAdmission admission_;  // submit() is called from one producer thread
  std::atomic<std::uint64_t> tracked_{0}, lost_{0}, keyframes_inserted_{0}, mapping_failures_{0},
      loops_closed_{0}, loop_closing_failures_{0};
};

}  // namespace modslam
