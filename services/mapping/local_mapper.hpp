// The mapping group's per-keyframe logic (ORB-SLAM2-style local mapping), built only from the components in
// its slots; it is the map store's single writer. For each batch from tracking, in priority order:
//   1. DS: insert the keyframe (observations both ways, covisibility, spanning tree), so tracking sees it in
//      the very next version;
//   2. DM: cull recently created landmarks that tracking rarely finds or too few keyframes observe;
//   3. C1 + X: triangulate new landmarks with the best covisible neighbours, for features without one;
//   then only while no other keyframe waits:
//   4. C2 + C4: search the neighbours by projection both ways: new observations and fused duplicates;
//   5. OE: local bundle adjustment of the covisible window, interrupted as soon as a keyframe arrives;
//   6. DM: cull neighbours whose landmarks other keyframes already observe.
// Every step that changes the map applies one MapChange, i.e. publishes one immutable version; readers never
// wait for the mapper and it never waits for them. A slot left out of the composition skips its step, so
// `mapping: {store: ...}` alone is "keyframe insertion only" (the tracking-only baseline).
// Sequential and deterministic by itself; SlamPipeline runs it on its own thread.
#pragma once

#include <atomic>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "components/mapping/mapping_inputs.hpp"
#include "components/mapping/triangulation_inputs.hpp"
#include "components/storage/keyframe_map_store.hpp"
#include "core/composition/component_registry.hpp"
#include "core/composition/composition.hpp"
#include "core/entities/id_allocator.hpp"

namespace modslam {

// The slots of the mapping group, from the composition's `mapping` section; all but the store optional.
struct MappingSlots {
  std::shared_ptr<KeyframeMapStorage> store;                           // store
  std::shared_ptr<DMComponent<LandmarkCullingInput>> landmark_culler;  // landmark_culling
  std::shared_ptr<CComponent<EpipolarMatchInput, C1FeatureFeature>>
      epipolar_matcher;                                                             // triangulation_matcher
  std::shared_ptr<XComponent<TriangulationInput, LandmarkEstimates>> triangulator;  // triangulator
  std::shared_ptr<CComponent<LandmarkFusionInput, C2FeatureLandmark>> fuser;        // fuser
  std::shared_ptr<OEComponent<LocalBundleAdjustmentInput>> bundle_adjuster;         // bundle_adjuster
  std::shared_ptr<DMComponent<KeyframeCullingInput>> keyframe_culler;               // keyframe_culling

  // `descriptors` are those of the tracking group's extractor: a slot whose component refuses them throws
  // ConfigError (the descriptor contract). `insertion_only` still reads (and so validates) every configured
  // slot, then leaves all but the store empty: the same composition runs as its own baseline.
  static MappingSlots fromComposition(Composition& composition, const ComponentRegistry& registry,
                                      const DescriptorKind& descriptors, bool insertion_only = false);
};

// From the composition's `mapping.settings`.
struct MappingSettings {
  int triangulation_neighbours = 10;  // best covisible keyframes to triangulate with
  int fusion_neighbours = 10;         // ... to fuse with, plus each one's best `fusion_second_neighbours`
  int fusion_second_neighbours = 5;
  // Keyframe culling counts only landmarks closer than this many baselines (RGB-D/stereo), as tracking's
  // "close" points: far ones are poorly fixed by a single keyframe.
  double close_depth_baselines = 40;
  // Local BA window: the new keyframe and at most this many of its covisible keyframes, strongest first
  // (0: all, as ORB-SLAM2). A long stay in one room makes every keyframe covisible with every other, and
  // the window then grows until BA can never finish between keyframes.
  int local_window_keyframes = 15;
  // Scheduling of the mapping thread, so that on a machine with fewer cores than busy threads tracking (the
  // latency that matters) gets the CPU first and mapping catches up while tracking waits for a frame:
  // "idle" (SCHED_IDLE: it runs only on otherwise idle cores, and a waking tracker preempts it at once),
  // "low" (nice 10) or "normal". Only "idle" lets tracking preempt mapping at once, so tracking's tail
  // latency stays that of tracking alone.
  std::string thread_priority = "idle";

  static MappingSettings fromParameters(Parameters& parameters);
};

// The camera every keyframe was tracked with: ideal pinhole (undistorted or rectified), baseline * fx.
struct MappingCamera {
  PinholeCamera camera;
  double bf = 0;        // 0 for monocular
  double baseline = 0;  // metres
};

// What the mapper did with one keyframe, for the benchmark and the logs.
struct KeyframeMappingReport {
  SampleId keyframe;
  double insertion_ms = 0, landmark_culling_ms = 0, triangulation_ms = 0, fusion_ms = 0,
         bundle_adjustment_ms = 0, keyframe_culling_ms = 0, total_ms = 0;
  // CPU time the mapping thread spent on it: total_ms minus the time other threads had the core.
  double cpu_ms = 0;
  bool bundle_adjusted = false;  // step 5 ran (it is skipped when a keyframe was already waiting)
  bool bundle_adjustment_interrupted = false;
  int bundle_adjustment_keyframes = 0, bundle_adjustment_fixed_keyframes = 0, bundle_adjustment_landmarks = 0,
      bundle_adjustment_observations = 0, rejected_observations = 0;
  int bundle_adjustment_skipped_inputs =
      0;  // invalid keyframes, landmarks, observations it left out (logged)
  int landmarks_culled = 0, landmarks_triangulated = 0, observations_added = 0, landmarks_fused = 0,
      keyframes_culled = 0;
  // The keyframe's sensor stamp, and the map's size once it was mapped (map size over time).
  double stamp = 0;
  std::size_t map_keyframes = 0, map_landmarks = 0;
};

class LocalMapper {
 public:
  LocalMapper(MappingSlots slots, MappingSettings settings, MappingCamera camera,
              IdAllocator<LandmarkId>& landmark_ids);

  // One batch from tracking. `keyframe_waiting` says whether another batch is queued: steps 4-6 are
  // skipped then, and local BA stops early when it turns true (it is polled by interrupt(), see there).
  void process(const MapChange& change, const std::function<bool()>& keyframe_waiting);
  // From any thread: a new keyframe is (about to be) queued, or the pipeline stops; a running local BA
  // returns with what it has. Call it after pushing the keyframe.
  void interrupt() { interrupt_.store(true); }

  // The reports of the most recent kReportHistory keyframes, oldest first (a service runs for days; a
  // recorded sequence has a few hundred keyframes).
  static constexpr std::size_t kReportHistory = 20000;
  std::vector<KeyframeMappingReport> reports() const;

 private:
  using Created = std::vector<std::pair<LandmarkId, SampleId>>;
  void cullLandmarks(SampleId keyframe, KeyframeMappingReport& report);
  void triangulate(SampleId keyframe, const std::function<bool()>& keyframe_waiting,
                   KeyframeMappingReport& report);
  void fuse(SampleId keyframe, KeyframeMappingReport& report);
  void adjustLocalWindow(SampleId keyframe, KeyframeMappingReport& report);
  void cullKeyframes(SampleId keyframe, KeyframeMappingReport& report);
  void apply(const MapChange& change) { slots_.store->apply(change); }

  MappingSlots slots_;
  MappingSettings settings_;
  MappingCamera camera_;
  IdAllocator<LandmarkId>& landmark_ids_;
  std::atomic<bool> interrupt_{false};
  Created created_;  // landmarks created since the last culling, for the landmark culler's watch list

  mutable std::mutex reports_mutex_;
  std::deque<KeyframeMappingReport> reports_;
};

}  // namespace modslam
