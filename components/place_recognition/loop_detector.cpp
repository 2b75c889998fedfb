#include "components/place_recognition/loop_detector.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "components/place_recognition/visual_vocabulary.hpp"

namespace modslam {

LoopDetector::LoopDetector(const Options& options) : options_(options) {}

LoopDetector::LoopDetector(Parameters& p) {
  const auto positive = [](const int& v) { return v > 0; };
  const auto ratio = [](const double& v) { return v >= 0 && v <= 1; };
  options_.min_consistency = p.get<int>("min_consistency", options_.min_consistency, positive, "positive");
  options_.group_neighbours = p.get<int>("group_neighbours", options_.group_neighbours, positive, "positive");
  options_.min_common_words_ratio =
      p.get<double>("min_common_words_ratio", options_.min_common_words_ratio, ratio, "in [0, 1]");
  options_.min_group_ratio = p.get<double>("min_group_ratio", options_.min_group_ratio, ratio, "in [0, 1]");
}

CorrespondenceSet<C6SampleSample> LoopDetector::match(const LoopDetectionInput& input) {
  if (!input.map || !input.index || !input.bow || !input.shared)
    throw std::invalid_argument("loop detection needs a map, an index, the words and their lookup");
  const Keyframe* current = input.map->keyframes.find(input.current);
  if (!current) throw std::invalid_argument("loop detection: current keyframe not in the map");

  std::unordered_set<SampleId> connected{input.current};
  double min_score = std::numeric_limits<double>::infinity();
  for (const CovisibleKeyframe& neighbour : current->covisible) {
    connected.insert(neighbour.id);
    if (const BowVector* bow = input.index->documents.find(neighbour.id))
      min_score = std::min(min_score, bowScore(*input.bow, *bow));
  }
  CorrespondenceSet<C6SampleSample> hypotheses;
  if (!std::isfinite(min_score)) {  // no neighbour to compare with: nothing says what "alike" means yet
    groups_.clear();
    return hypotheses;
  }
  PlaceScoringOptions scoring{options_.min_common_words_ratio, min_score, options_.min_group_ratio,
                              options_.group_neighbours};
  const auto candidates =
      scorePlaces(*input.map, *input.index, *input.bow, *input.shared, connected, scoring);

  std::vector<ConsistentGroup> groups;
  for (const PlaceCandidate& candidate : candidates) {
    ConsistentGroup group;
    group.keyframes.insert(candidate.keyframe);
    for (const CovisibleKeyframe& neighbour : input.map->keyframes.find(candidate.keyframe)->covisible)
      group.keyframes.insert(neighbour.id);
    for (const ConsistentGroup& previous : groups_) {
      const bool overlaps = std::any_of(group.keyframes.begin(), group.keyframes.end(),
                                        [&](SampleId id) { return previous.keyframes.count(id) > 0; });
      if (overlaps) group.consistency = std::max(group.consistency, previous.consistency + 1);
    }
    if (group.consistency + 1 >= options_.min_consistency)
      hypotheses.items.push_back({input.current, candidate.keyframe, C6SampleSample::Kind::kLoopHypothesis,
                                  candidate.score, std::nullopt, std::nullopt});
    groups.push_back(std::move(group));
  }
  groups_ = std::move(groups);
  return hypotheses;
}

void LoopDetector::registerWith(ComponentRegistry& registry) {
  registry.add<CComponent<LoopDetectionInput, C6SampleSample>, LoopDetector>(
      "covisibility_consistent_loop_detector",
      "C6: loop hypotheses by bag-of-words score, consistent over consecutive keyframes' covisibility "
      "groups");
}

}  // namespace modslam
