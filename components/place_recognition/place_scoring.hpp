// Scoring of keyframes that share visual words with a query, common to loop detection and relocalisation:
// keyframes that share enough words are scored by bag-of-words similarity, then each is credited with the
// scores of its covisible neighbours, so a place seen by several keyframes outranks a lone lucky match.
#pragma once

#include <unordered_set>
#include <vector>

#include "components/place_recognition/keyframe_index_store.hpp"
#include "components/storage/keyframe_map.hpp"

namespace modslam {

struct PlaceCandidate {
  SampleId keyframe;       // the best-scoring keyframe of its covisibility group
  double score = 0;        // its own similarity to the query
  double group_score = 0;  // the accumulated similarity of the group it leads
};

struct PlaceScoringOptions {
  double min_common_words_ratio = 0.8;  // of the most words any keyframe shares with the query
  double min_score = 0;                 // a keyframe's own similarity must reach this
  double min_group_ratio = 0.75;        // of the best group score
  int group_neighbours = 10;            // strongest covisible neighbours credited to a group
};

// `shared` is the C3 lookup of the query's words; keyframes in `excluded` or absent from `map` are ignored.
// Candidates best group first.
std::vector<PlaceCandidate> scorePlaces(const KeyframeMap& map, const KeyframeIndex& index,
                                        const BowVector& query,
                                        const CorrespondenceSet<C3FeatureSample>& shared,
                                        const std::unordered_set<SampleId>& excluded,
                                        const PlaceScoringOptions& options);

}  // namespace modslam
