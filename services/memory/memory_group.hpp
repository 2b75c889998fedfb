// The RTAB-Map-style composition's memory group, one iteration per location (at the detection rate):
//   F   visual words (the shared vocabulary slot; incremental: RTAB-Map's growing dictionary)
//   DM  rehearsal: a location like the previous one is merged into it (weight + 1) instead of stored
//   DS  working memory: the location and its odometry link to the previous one
//   C6  loop-closure detection (Bayes filter over working memory): the highest hypothesis
//   DM  memory management: retrieval of the hypothesis's neighbours from long-term memory, and transfer of
//       old, light locations to it when the iteration is over its time budget or memory over its size
//   C6  loop verification of an accepted hypothesis (the rigid verifier shared with ORB-SLAM2's loop
//       closing) on working memory's keyframe-map view: a loop link with its transform and covariance
//   OE  pose graph over working memory when a loop closed; loop links it rejects are removed
// and then the map correction (map <- odom) for the odometry group, as a versioned snapshot. It is the only
// writer of working and long-term memory; other groups read snapshots.
#pragma once

#include <memory>
#include <mutex>
#include <set>
#include <vector>

#include "components/loop_closing/loop_closing_inputs.hpp"
#include "components/memory/long_term_memory.hpp"
#include "components/memory/working_memory_store.hpp"
#include "components/place_recognition/inverted_index_lookup.hpp"
#include "components/place_recognition/keyframe_index_store.hpp"
#include "components/place_recognition/visual_vocabulary.hpp"
#include "core/composition/component_registry.hpp"
#include "core/composition/composition.hpp"
#include "core/concurrency/versioned_snapshot.hpp"
#include "services/memory/memory_report.hpp"
#include "services/odometry/odometry_group.hpp"

namespace modslam {

struct MemorySlots {
  std::shared_ptr<VisualVocabulary> vocabulary;
  std::shared_ptr<DMComponent<RehearsalInput>> rehearsal;
  std::shared_ptr<WorkingMemoryStorage> working_memory;
  std::shared_ptr<LongTermMemory> long_term_memory;
  // DS and C3 of place recognition, the ORB-SLAM2-style composition's keyframe database classes: an index of
  // working memory's bags, and the lookup loop detection finds shared words with.
  std::shared_ptr<KeyframeIndexStorage> database;
  std::shared_ptr<KeyframeIndexLookup> database_query;
  std::shared_ptr<CComponent<MemoryLoopDetectionInput, C6SampleSample>> loop_detector;
  std::shared_ptr<DMComponent<MemoryManagementInput>> memory_manager;
  std::shared_ptr<CComponent<LoopVerificationInput, C6SampleSample>> verifier;
  std::shared_ptr<OEComponent<PoseGraphInput>> graph_optimizer;

  // `long_term_memory_file` fills memory.long_term_memory's `file` when the composition does not set it.
  // Throws ConfigError when a slot refuses the extractor's descriptors.
  static MemorySlots fromComposition(Composition& composition, const ComponentRegistry& registry,
                                     const DescriptorKind& descriptors,
                                     const std::string& long_term_memory_file);
};

class MemoryGroup {
 public:
  MemoryGroup(MemorySlots slots, PinholeCamera camera, double bf);

  // One iteration for the location (the memory thread only).
  void process(const LocationCandidate& candidate);

  // map <- odom after the latest iteration, read by the odometry group.
  const VersionedSnapshot<SE3>& mapCorrection() const { return map_correction_; }
  std::shared_ptr<const Versioned<WorkingMemory>> workingMemory() const {
    return slots_.working_memory->snapshot();
  }
  std::vector<MemoryIterationReport> reports() const;
  MemoryTotals totals() const;
  std::uint64_t loopsClosed() const { return loops_closed_.load(); }

 private:
  // Verifies the accepted hypothesis and, with a loop link, optimises the graph; true when a loop closed.
  bool closeLoop(SampleId current, SampleId candidate, bool retrieved, MemoryIterationReport& report);
  void retrieve(const std::vector<SampleId>& ids, MemoryIterationReport& report);
  void transfer(const std::vector<SampleId>& ids, MemoryIterationReport& report);
  // Applies the change and adds its time to the report's working_memory_ms.
  void applyToWorkingMemory(const WorkingMemoryChange& change, MemoryIterationReport& report);

  MemorySlots slots_;
  PinholeCamera camera_;
  double bf_;
  VersionedSnapshot<SE3> map_correction_;
  std::vector<SampleId> retrieved_;
  std::set<SampleId> indexed_;  // the locations slots_.database holds  // locations retrieved so far (to
                                // report loops closed with them)
  mutable std::mutex reports_mutex_;
  std::vector<MemoryIterationReport> reports_;
  MemoryTotals totals_;
  std::atomic<std::uint64_t> loops_closed_{0};
};

}  // namespace modslam
