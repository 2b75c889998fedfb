// InvertedIndexLookup — role C (C3 feature-sample): which keyframes of a place-recognition database share
// visual words with a query, for loop detection and relocalisation to score. Registered as
// "inverted_index_lookup" (for the KeyframeIndexLookup interface).
//
//   inputs:     KeyframeQuery: a version of the database (keyframe_index_store.hpp) and a query bag of words.
//   output:     CorrespondenceSet<C3FeatureSample>: one (word, keyframe) entry per word of the query and
//               keyframe of the index holding it, grouped by word in the query's order, keyframes in id order
//               (the shared word counts place scoring needs).
//   parameters: none.
//
// Stateless: it reads only the version it is given, so each thread group has its own instance and none
// waits for the database's writer.
#pragma once

#include "components/place_recognition/keyframe_index_store.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

class ComponentRegistry;
class Parameters;

struct KeyframeQuery {
  const KeyframeIndex* index = nullptr;
  const BowVector* bow = nullptr;
};

using KeyframeIndexLookup = CComponent<KeyframeQuery, C3FeatureSample>;

class InvertedIndexLookup : public KeyframeIndexLookup {
 public:
  InvertedIndexLookup() = default;
  explicit InvertedIndexLookup(Parameters& parameters);

  // Throws std::invalid_argument without an index or a query.
  CorrespondenceSet<C3FeatureSample> match(const KeyframeQuery& query) override;

  static void registerWith(ComponentRegistry& registry);
};

}  // namespace modslam
