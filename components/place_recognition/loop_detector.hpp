// LoopDetector — role C (C6 sample-sample, hypotheses): proposes earlier keyframes that may show the place
// the current keyframe sees, for geometric verification. Registered as
// "covisibility_consistent_loop_detector".
//
//   inputs:     LoopDetectionInput: the map version holding the current keyframe, the keyframe index version
//               that holds its covisible neighbours, the current keyframe's id and bag of words, and the C3
//               lookup of its words in that index.
//   output:     CorrespondenceSet<C6SampleSample> of kind kLoopHypothesis (from = current, to = candidate,
//               weight = bag-of-words score), best first; empty most of the time.
//   parameters: min_consistency (3: consecutive keyframes whose candidate groups overlap), group_neighbours
//               (10), min_common_words_ratio (0.8), min_group_ratio (0.75).
//
// As in ORB-SLAM2: the bar is the lowest similarity between the current keyframe and its own covisible
// neighbours (a revisited place must look at least as alike as the views the keyframe was just built from),
// and keyframes connected to the current one are never candidates. Candidates are scored with their
// covisibility groups (place_scoring.hpp). A candidate becomes a hypothesis only when its group (it and its
// covisible keyframes) overlaps a group that was a candidate for each of the previous min_consistency - 1
// keyframes: a single similar-looking keyframe is not a loop, a place seen consistently while walking is.
//
// Not thread-safe: the consistent groups of the previous keyframe are the component's state.
#pragma once

#include <unordered_set>
#include <vector>

#include "components/place_recognition/keyframe_index_store.hpp"
#include "components/place_recognition/place_scoring.hpp"
#include "components/storage/keyframe_map.hpp"
#include "core/composition/component_registry.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

struct LoopDetectionInput {
  const KeyframeMap* map = nullptr;
  const KeyframeIndex* index = nullptr;
  SampleId current;
  const BowVector* bow = nullptr;
  const CorrespondenceSet<C3FeatureSample>* shared = nullptr;
};

class LoopDetector : public CComponent<LoopDetectionInput, C6SampleSample> {
 public:
  struct Options {
    int min_consistency = 3;
    int group_neighbours = 10;
    double min_common_words_ratio = 0.8;
    double min_group_ratio = 0.75;
  };
  explicit LoopDetector(const Options& options);
  explicit LoopDetector(Parameters& parameters);  // throws ConfigError naming the key

  // Throws std::invalid_argument for missing inputs or a current keyframe not in the map.
  CorrespondenceSet<C6SampleSample> match(const LoopDetectionInput& input) override;

  const Options& options() const { return options_; }
  static void registerWith(ComponentRegistry& registry);

 private:
  struct ConsistentGroup {
    std::unordered_set<SampleId> keyframes;
    int consistency = 0;
  };
  Options options_;
  std::vector<ConsistentGroup> groups_;  // the previous keyframe's candidate groups
};

}  // namespace modslam
