#include "components/place_recognition/inverted_index_lookup.hpp"

#include <stdexcept>

#include "core/composition/component_registry.hpp"

namespace modslam {

InvertedIndexLookup::InvertedIndexLookup(Parameters&) {}

CorrespondenceSet<C3FeatureSample> InvertedIndexLookup::match(const KeyframeQuery& query) {
  if (!query.index || !query.bow) throw std::invalid_argument("inverted_index_lookup: no index or no words");
  CorrespondenceSet<C3FeatureSample> out;
  for (const auto& [word, weight] : *query.bow)
    if (const std::vector<SampleId>* list = query.index->postings.find(word))
      for (const SampleId keyframe : *list)
        out.items.push_back({word, keyframe});
  return out;
}

void InvertedIndexLookup::registerWith(ComponentRegistry& registry) {
  registry.add<KeyframeIndexLookup, InvertedIndexLookup>(
      "inverted_index_lookup",
      "C3: keyframes of a place-recognition database version sharing visual words with a bag of words");
}

}  // namespace modslam
