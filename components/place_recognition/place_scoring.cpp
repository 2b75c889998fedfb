#include "components/place_recognition/place_scoring.hpp"

#include <algorithm>
#include <unordered_map>

#include "components/place_recognition/visual_vocabulary.hpp"

namespace modslam {

std::vector<PlaceCandidate> scorePlaces(const KeyframeMap& map, const KeyframeIndex& index,
                                        const BowVector& query,
                                        const CorrespondenceSet<C3FeatureSample>& shared,
                                        const std::unordered_set<SampleId>& excluded,
                                        const PlaceScoringOptions& options) {
  std::unordered_map<SampleId, int> common;
  for (const auto& entry : shared)
    if (!excluded.count(entry.sample)) ++common[entry.sample];
  int most = 0;
  for (const auto& [keyframe, count] : common)
    most = std::max(most, count);
  const int needed = static_cast<int>(options.min_common_words_ratio * most);

  std::unordered_map<SampleId, double> scores;
  for (const auto& [keyframe, count] : common) {
    if (count < needed || !map.keyframes.contains(keyframe)) continue;
    const BowVector* bow = index.documents.find(keyframe);
    if (!bow) continue;
    const double score = bowScore(query, *bow);
    if (score >= options.min_score) scores.emplace(keyframe, score);
  }

  std::vector<PlaceCandidate> groups;
  double best_group = 0;
  for (const auto& [keyframe, score] : scores) {
    PlaceCandidate group{keyframe, score, score};
    const Keyframe* k = map.keyframes.find(keyframe);
    const std::size_t neighbours = std::min<std::size_t>(options.group_neighbours, k->covisible.size());
    for (std::size_t n = 0; n < neighbours; ++n) {
      const auto it = scores.find(k->covisible[n].id);
      if (it == scores.end()) continue;
      group.group_score += it->second;
      if (it->second > group.score) group.keyframe = it->first, group.score = it->second;
    }
    best_group = std::max(best_group, group.group_score);
    groups.push_back(group);
  }
  // Several keyframes of one place lead the same group; keep it once, under its best keyframe.
  std::vector<PlaceCandidate> out;
  std::unordered_set<SampleId> leaders;
  std::sort(groups.begin(), groups.end(), [](const PlaceCandidate& a, const PlaceCandidate& b) {
    return a.group_score != b.group_score ? a.group_score > b.group_score : a.keyframe < b.keyframe;
  });
  for (const PlaceCandidate& group : groups)
    if (group.group_score >= options.min_group_ratio * best_group && leaders.insert(group.keyframe).second)
      out.push_back(group);
  return out;
}

}  // namespace modslam
