// KeyframeCuller — role DM: removes keyframes whose landmarks are almost all seen as well by other
// keyframes, so the map grows with the explored space rather than with time spent in it. ORB-SLAM2's local
// keyframe culling. Registered as "redundant_keyframe_culler".
//
//   inputs:     KeyframeCullingInput: the map, the current keyframe (its covisible keyframes are the
//               candidates; it is never culled itself) and close_depth (RGB-D/stereo: only landmarks whose
//               feature depth in the candidate lies in (0, close_depth] count; 0 counts all).
//   output:     DataSetChange with remove_samples (sorted) and a reason with the counts.
//   parameters: redundancy (0.9: fraction of a keyframe's counted landmarks that must be redundant; culled
//               only when strictly more), min_observers (3: other keyframes that must see a landmark at the
//               same or a finer scale for it to be redundant).
//
// For a candidate K, a landmark is redundant when at least min_observers other keyframes observe it with a
// keypoint octave at most one above K's (they measure it at least about as precisely). The root of the
// spanning tree (no parent) is never culled. Candidates are judged in id order and a culled one stops
// counting as an observer for the rest, so two keyframes are never culled because of each other: the
// result is what culling them one by one on the live map would give.
//
// Stateless; safe to call from several threads on the same instance.
#pragma once

#include <functional>
#include <string>

#include "components/mapping/mapping_inputs.hpp"
#include "core/composition/component_registry.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

class KeyframeCuller : public DMComponent<KeyframeCullingInput> {
 public:
  struct Options {
    double redundancy = 0.9;
    int min_observers = 3;
  };
  // Both throw ConfigError naming the key for an out-of-range value.
  explicit KeyframeCuller(const Options& options);
  explicit KeyframeCuller(Parameters& parameters);

  // Throws std::invalid_argument without a map. A current keyframe not in the map culls nothing.
  DataSetChange decide(const KeyframeCullingInput& input) override;

  const Options& options() const { return options_; }
  static void registerWith(ComponentRegistry& registry);

 private:
  KeyframeCuller(const Options& options, const std::function<std::string(const std::string&)>& key_path);

  Options options_;
};

}  // namespace modslam
