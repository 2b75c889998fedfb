#include "components/mapping/keyframe_culler.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <vector>

namespace modslam {

namespace {

KeyframeCuller::Options readOptions(Parameters& p) {
  const KeyframeCuller::Options defaults;
  return KeyframeCuller::Options{
      p.get<double>("redundancy", defaults.redundancy),
      p.get<int>("min_observers", defaults.min_observers),
  };
}

}  // namespace

KeyframeCuller::KeyframeCuller(const Options& options)
    : KeyframeCuller(options, [](const std::string& key) { return "redundant_keyframe_culler." + key; }) {}

KeyframeCuller::KeyframeCuller(Parameters& parameters)
    : KeyframeCuller(readOptions(parameters),
                     [&parameters](const std::string& key) { return parameters.keyPath(key); }) {}

KeyframeCuller::KeyframeCuller(const Options& options,
                               const std::function<std::string(const std::string&)>& key_path)
    : options_(options) {
  const auto require = [&](bool ok, const std::string& key, const std::string& expectation) {
    if (!ok) throw ConfigError(key_path(key) + ": must be " + expectation);
  };
  require(options_.redundancy > 0 && options_.redundancy <= 1, "redundancy", "in (0, 1]");
  require(options_.min_observers >= 1, "min_observers", "at least 1");
}

DataSetChange KeyframeCuller::decide(const KeyframeCullingInput& in) {
  if (!in.map) throw std::invalid_argument("redundant_keyframe_culler: map is required");
  const KeyframeMap& map = *in.map;
  DataSetChange change;
  const Keyframe* current = map.keyframes.find(in.current_keyframe);
  if (!current) {
    change.reason = "current keyframe not in the map";
    return change;
  }

  std::vector<SampleId> candidates;
  for (const CovisibleKeyframe& edge : current->covisible)
    if (edge.id != in.current_keyframe) candidates.push_back(edge.id);
  std::sort(candidates.begin(), candidates.end());
  candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());

  // Filled in id order, so it stays sorted for the lookups and is remove_samples as it stands.
  std::vector<SampleId>& culled = change.remove_samples;
  const auto isCulled = [&](SampleId id) { return std::binary_search(culled.begin(), culled.end(), id); };
  const auto min_observers = static_cast<std::size_t>(options_.min_observers);

  for (const SampleId id : candidates) {
    const Keyframe* keyframe = map.keyframes.find(id);
    if (!keyframe || !keyframe->parent.valid() || !keyframe->landmarks || !keyframe->sample.features)
      continue;
    const FeatureSet& features = *keyframe->sample.features;
    const std::vector<LandmarkId>& landmarks = *keyframe->landmarks;
    int counted = 0, redundant = 0;
    for (FeatureIndex i = 0; i < landmarks.size() && i < features.size(); ++i) {
      const MapPoint* point = map.points.find(landmarks[i]);
      if (!point) continue;
      if (in.close_depth > 0 && !(features.hasDepth(i) && features.depth[i] <= in.close_depth)) continue;
      ++counted;
      // K itself is one of the observations, so min_observers others need more than min_observers.
      if (point->observations.size() <= min_observers) continue;
      const int octave = features.keypoints[i].octave;
      std::size_t observers = 0;
      for (const C5LandmarkSample& observation : point->observations) {
        if (observation.sample == id || isCulled(observation.sample)) continue;
        const Keyframe* other = map.keyframes.find(observation.sample);
        if (!other || !other->sample.features || observation.feature >= other->sample.features->size())
          continue;
        if (other->sample.features->keypoints[observation.feature].octave <= octave + 1 &&
            ++observers >= min_observers)
          break;
      }
      if (observers >= min_observers) ++redundant;
    }
    if (counted > 0 && redundant > options_.redundancy * counted) culled.push_back(id);
  }

  change.reason = "culled " + std::to_string(culled.size()) + " of " + std::to_string(candidates.size()) +
                  " covisible keyframes as redundant";
  return change;
}

void KeyframeCuller::registerWith(ComponentRegistry& registry) {
  registry.add<DMComponent<KeyframeCullingInput>, KeyframeCuller>(
      "redundant_keyframe_culler",
      "DM: removes covisible keyframes whose landmarks other keyframes see at the same or a finer scale");
}

}  // namespace modslam
