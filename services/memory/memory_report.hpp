// What the RTAB-Map-style memory group did in one iteration (one location at the detection rate), as
// timings.json's `memory` section reports it.
#pragma once

#include <cstddef>
#include <string>

#include "core/entities/ids.hpp"

namespace modslam {

struct MemoryIterationReport {
  SampleId location;  // the new location, or the one rehearsal merged it into
  double stamp = 0;   // sensor time of the frame the location was made from
  // Wall time of the whole iteration and of its steps; CPU time of the memory thread for the iteration.
  double total_ms = 0, cpu_ms = 0;
  double words_ms = 0, rehearsal_ms = 0, detection_ms = 0, retrieval_ms = 0, verification_ms = 0,
         optimisation_ms = 0, transfer_ms = 0, management_ms = 0;
  // Time spent applying changes to working memory (its snapshot and keyframe-map view), within the steps.
  double working_memory_ms = 0;
  bool merged = false;  // rehearsal merged the location into the previous one
  // Sizes after the iteration, and what memory management moved in it.
  std::size_t working_memory = 0, long_term_memory = 0, transferred = 0, retrieved = 0;
  std::size_t vocabulary_words = 0;  // words in the vocabulary after the iteration (it forgets with transfer)
  // The Bayes filter's highest hypothesis (invalid when it had no candidate) and its posterior.
  SampleId highest_hypothesis;
  double hypothesis_probability = 0;
  bool hypothesis_accepted = false;  // above the detector's threshold: verification ran
  // The loop closed this iteration (verified, kept by the pose graph), with the verifier's inliers; why a
  // hypothesis that was verified did not close one.
  bool loop_closed = false;
  SampleId loop_location;
  int loop_inliers = 0;
  bool loop_location_was_retrieved = false;  // the loop's location came back from long-term memory
  std::string loop_refusal;
};

// Sizes after the latest iteration and totals since the start, kept as iterations complete (for the status
// topic, without copying every iteration's report).
struct MemoryTotals {
  std::uint64_t iterations = 0;
  std::size_t working_memory = 0, long_term_memory = 0, vocabulary_words = 0;
  std::uint64_t transferred = 0, retrieved = 0, merged = 0, loops_closed = 0, loops_closed_with_retrieved = 0;
  double last_iteration_ms = 0;
};

}  // namespace modslam
