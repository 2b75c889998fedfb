#include "components/mapping/landmark_culler.hpp"

#include <cstdint>
#include <iterator>
#include <stdexcept>
#include <string>

namespace modslam {

namespace {

// A landmark gets two keyframes after its creator to be observed again before the observation rule applies.
constexpr std::uint64_t kObservationGraceKeyframes = 2;

LandmarkCuller::Options readOptions(Parameters& p) {
  const LandmarkCuller::Options defaults;
  return LandmarkCuller::Options{
      p.get<double>("min_found_ratio", defaults.min_found_ratio),
      p.get<int>("min_observations", defaults.min_observations),
      p.get<int>("watch_keyframes", defaults.watch_keyframes),
  };
}

}  // namespace

LandmarkCuller::LandmarkCuller(const Options& options)
    : LandmarkCuller(options, [](const std::string& key) { return "recent_landmark_culler." + key; }) {}

LandmarkCuller::LandmarkCuller(Parameters& parameters)
    : LandmarkCuller(readOptions(parameters),
                     [&parameters](const std::string& key) { return parameters.keyPath(key); }) {}

LandmarkCuller::LandmarkCuller(const Options& options,
                               const std::function<std::string(const std::string&)>& key_path)
    : options_(options) {
  const auto require = [&](bool ok, const std::string& key, const std::string& expectation) {
    if (!ok) throw ConfigError(key_path(key) + ": must be " + expectation);
  };
  require(options_.min_found_ratio >= 0 && options_.min_found_ratio <= 1, "min_found_ratio", "in [0, 1]");
  require(options_.min_observations >= 1, "min_observations", "at least 1");
  require(options_.watch_keyframes >= 1, "watch_keyframes", "at least 1");
}

DataSetChange LandmarkCuller::decide(const LandmarkCullingInput& in) {
  if (!in.map) throw std::invalid_argument("recent_landmark_culler: map is required");
  if (!in.current_keyframe.valid())
    throw std::invalid_argument("recent_landmark_culler: current_keyframe is invalid");
  for (const auto& [landmark, creator] : in.created) {
    if (!landmark.valid() || !creator.valid())
      throw std::invalid_argument("recent_landmark_culler: a created landmark or its creator is invalid");
    watched_.emplace(landmark, creator);
  }

  DataSetChange change;
  std::size_t low_ratio = 0, few_observations = 0, released = 0, gone = 0;
  for (auto it = watched_.begin(); it != watched_.end();) {
    const auto& [landmark, creator] = *it;
    // Unsigned ids: a creator reported after the current keyframe is simply new.
    const std::uint64_t age =
        in.current_keyframe.value > creator.value ? in.current_keyframe.value - creator.value : 0;
    const MapPoint* point = in.map->points.find(landmark);
    bool stop = true;
    if (!point) {
      ++gone;
    } else if (point->landmark.foundRatio() < options_.min_found_ratio) {
      change.remove_landmarks.push_back(landmark);
      ++low_ratio;
    } else if (age >= kObservationGraceKeyframes &&
               point->observations.size() < static_cast<std::size_t>(options_.min_observations)) {
      change.remove_landmarks.push_back(landmark);
      ++few_observations;
    } else if (age >= static_cast<std::uint64_t>(options_.watch_keyframes)) {
      ++released;
    } else {
      stop = false;
    }
    it = stop ? watched_.erase(it) : std::next(it);
  }

  // The watch list is ordered by id, so remove_landmarks already is.
  change.reason = "removed " + std::to_string(change.remove_landmarks.size()) + " recent landmarks (" +
                  std::to_string(low_ratio) + " found ratio, " + std::to_string(few_observations) +
                  " observations); released " + std::to_string(released) + ", gone " + std::to_string(gone) +
                  ", watching " + std::to_string(watched_.size());
  return change;
}

void LandmarkCuller::registerWith(ComponentRegistry& registry) {
  registry.add<DMComponent<LandmarkCullingInput>, LandmarkCuller>(
      "recent_landmark_culler",
      "DM: removes recently created landmarks that tracking rarely finds or few keyframes observe");
}

}  // namespace modslam
