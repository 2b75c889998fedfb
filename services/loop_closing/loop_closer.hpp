// The loop-closing group's per-keyframe logic (ORB-SLAM2-style), built only from the components in its
// slots: visual words (F) -> keyframe database lookup (C3) -> loop hypotheses (C6) -> geometric verification
// (C6 constraint) -> feed-forward correction of the current neighbourhood -> loop fusion (C2 -> C4) ->
// essential-graph optimisation (OE). It reads map versions only; the correction leaves as one MapChange
// batch for the mapping thread (the store's single writer), which makes it one new map version.
//
// Keyframes arrive after the mapping group has processed them. A loop is looked for only once the map has
// min_map_keyframes and at least min_keyframes_between_loops after the last closed one (the groups around a
// fresh loop are still changing). The vocabulary learns and the database (DS) stores every keyframe; this
// group is their only user, and after each keyframe it publishes both as one immutable
// PlaceRecognitionVersion, which is all the tracking group's relocalisation reads of them.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "components/loop_closing/loop_closing_inputs.hpp"
#include "components/mapping/mapping_inputs.hpp"
#include "components/place_recognition/inverted_index_lookup.hpp"
#include "components/place_recognition/keyframe_index_store.hpp"
#include "components/place_recognition/loop_detector.hpp"
#include "components/place_recognition/place_recognition_version.hpp"
#include "components/place_recognition/visual_vocabulary.hpp"
#include "components/storage/map_change.hpp"
#include "core/composition/component_registry.hpp"
#include "core/composition/composition.hpp"
#include "services/mapping/local_mapper.hpp"
#include "services/maps/map_file.hpp"

namespace modslam {

// The slots of the `loop_closing` section. A composition without the section has no loop closing (and the
// tracker relocalises against its newest keyframes).
struct LoopClosingSlots {
  std::shared_ptr<VisualVocabulary> vocabulary;
  std::shared_ptr<KeyframeIndexStorage> database;
  std::shared_ptr<KeyframeIndexLookup> database_query;
  // Not a component: the channel the versions for relocalisation go out on, made with the slots so that the
  // tracking group can be given it before the closer exists (the LoopCloser makes one if it is empty).
  std::shared_ptr<PlaceRecognitionVersions> published;
  std::shared_ptr<CComponent<LoopDetectionInput, C6SampleSample>> detector;
  std::shared_ptr<CComponent<LoopVerificationInput, C6SampleSample>> verifier;
  std::shared_ptr<CComponent<LandmarkFusionInput, C2FeatureLandmark>> fuser;  // optional: no loop fusion
  std::shared_ptr<OEComponent<EssentialGraphInput>> graph_optimizer;
  // Optional: after each correction has landed, a bundle adjustment of the whole map (ORB-SLAM2's global BA).
  std::shared_ptr<OEComponent<LocalBundleAdjustmentInput>> global_bundle_adjuster;

  // `descriptors` are those of the tracking group's extractor: the verifier or fuser refusing them throws
  // ConfigError (the descriptor contract).
  static std::optional<LoopClosingSlots> fromComposition(Composition& composition,
                                                         const ComponentRegistry& registry,
                                                         const DescriptorKind& descriptors);
};

struct LoopClosingSettings {
  int min_map_keyframes = 10;
  int min_keyframes_between_loops = 10;
  // Matches between the corrected current neighbourhood and the loop side that make a pair of keyframes a
  // loop edge of the essential graph (the store's covisibility threshold).
  int min_loop_edge_matches = 15;
  // The largest correction a loop may apply to the current keyframe: what the map can have drifted over the
  // keyframe path between the two, max_drift_m + max_drift_ratio * path in translation, max_drift_deg +
  // max_drift_deg_per_m * path in rotation. A verified loop beyond it is refused: a rigid object seen at two
  // places (a person, a car, a door) passes geometric verification as well as a real place does, and the
  // corrections it asks for are metres and tens of degrees where the drift is centimetres.
  double max_drift_m = 0.1;
  double max_drift_ratio = 0.1;
  double max_drift_deg = 5.0;
  double max_drift_deg_per_m = 2.0;
  std::string thread_priority = "idle";

  static LoopClosingSettings fromParameters(Parameters& parameters);
};

// Place recognition of one keyframe.
struct PlaceRecognitionReport {
  SampleId keyframe;
  double words_ms = 0;      // vocabulary: words and bag of words (and learning, when incremental)
  double detection_ms = 0;  // database lookup and loop hypotheses
  double total_ms = 0;      // the above and adding the keyframe to the database
  // Thread CPU time of the whole step: the loop-closing thread runs at idle priority, so on a busy machine
  // its wall time also counts the time tracking and mapping had the cores.
  double cpu_ms = 0;
  int hypotheses = 0;
};

// One loop that passed verification.
struct LoopClosureReport {
  SampleId current, loop;
  double stamp = 0;            // of the current keyframe
  double verification_ms = 0;  // all hypotheses of this keyframe
  double fusion_ms = 0;        // feed-forward correction and loop fusion
  double optimisation_ms = 0;  // essential graph
  double total_ms = 0;         // verification to the correction batch queued
  int inliers = 0;             // of the accepted constraint
  int landmarks_fused = 0, observations_added = 0, loop_edges = 0;
  std::size_t keyframes = 0;                    // in the map version corrected
  std::size_t optimisation_skipped_inputs = 0;  // invalid edges or keyframes the essential graph left out
  double correction_m = 0, correction_deg = 0;  // how far the current keyframe moved
  bool merged_maps = false;  // the loop joined two maps (sessions): the current one moved into the other
  // The global BA that followed (when composed): its time, size and whether a stop interrupted it.
  double global_adjustment_ms = 0;
  std::size_t global_adjustment_keyframes = 0, global_adjustment_landmarks = 0;
  bool global_adjustment_interrupted = false;
  std::size_t global_adjustment_skipped_inputs = 0;
};

class LoopCloser {
 public:
  LoopCloser(LoopClosingSlots slots, LoopClosingSettings settings, MappingCamera camera,
             std::shared_ptr<const KeyframeMapStorage> store,
             std::function<void(MapChange)> submit_correction);

  // Continues a loaded map's place recognition, before the closer's thread starts: the vocabulary restored
  // from the map's contents, the database given each keyframe's bag of words (computed now for one the file
  // has none of), the loop edges kept for later essential graphs. Throws std::runtime_error when the
  // vocabulary refuses the map's (another kind, another trained file).
  void restore(const SavedMap& saved);
  // Every loop the map has closed, oldest first; safe from any thread.
  std::vector<C6SampleSample> loopEdges() const;

  // One keyframe the mapping group has processed. Returns true when it closed a loop.
  bool process(SampleId keyframe);

  // A global BA is due once the last correction is in the map (its batch queued by process() has been
  // applied); adjustGlobally() then runs it on the latest version and queues the result as one more
  // correction batch, so whatever mapping added meanwhile follows it.
  bool globalAdjustmentDue() const;
  bool globalAdjustmentPending() const { return global_adjustment_epoch_.has_value(); }
  void adjustGlobally();
  void cancelGlobalAdjustment();  // the correction never landed (mapping failed on it); logged
  // Makes a running global BA stop at its last accepted iterate (shutdown); safe from any thread.
  void interrupt() { interrupt_.store(true); }

  // The place-recognition versions this closer publishes (the first, version 0, before any keyframe), for
  // the tracking group to read from its own thread; the closer's thread is their only writer.
  std::shared_ptr<const PlaceRecognitionVersions> placeRecognitionVersions() const {
    return slots_.published;
  }
  std::vector<PlaceRecognitionReport> placeRecognitionReports() const;
  std::vector<LoopClosureReport> loopClosureReports() const;
  // Verified loops refused because their correction exceeds what the map can have drifted (logged).
  std::uint64_t implausibleLoops() const { return implausible_loops_.load(); }
  // Loops that joined two maps (sessions) into one.
  std::uint64_t mapsMerged() const { return maps_merged_.load(); }

 private:
  bool close(const KeyframeMap& map, const C6SampleSample& constraint, LoopClosureReport& report);
  void publishPlaceRecognition();

  LoopClosingSlots slots_;
  LoopClosingSettings settings_;
  MappingCamera camera_;
  std::shared_ptr<const KeyframeMapStorage> store_;
  std::function<void(MapChange)> submit_correction_;
  std::shared_ptr<const Versioned<KeyframeMap>>
      last_seen_;  // to erase keyframes culled since from the database
  std::optional<SampleId> last_loop_;
  // Every accepted loop, kept in later essential graphs; written by the closer's thread under
  // reports_mutex_, read by others under it (loopEdges()).
  std::vector<C6SampleSample> loop_constraints_;
  std::optional<std::uint64_t> global_adjustment_epoch_;  // correction epoch a due global BA waits for
  std::atomic<bool> interrupt_{false};
  std::atomic<std::uint64_t> implausible_loops_{0};
  std::atomic<std::uint64_t> maps_merged_{0};

  mutable std::mutex reports_mutex_;  // reports are read by other threads (benchmarks, status)
  std::vector<PlaceRecognitionReport> place_reports_;
  std::vector<LoopClosureReport> loop_reports_;
};

}  // namespace modslam
