// LandmarkCuller — role DM: removes recently created landmarks that tracking and mapping do not confirm, so
// spurious points (bad depth, wrong triangulation) do not linger in the map. ORB-SLAM2's recent map-point
// culling. Registered as "recent_landmark_culler".
//
//   inputs:     LandmarkCullingInput: the map version holding the current keyframe, the current keyframe's
//               id, and the landmarks created since the previous call with the keyframe that created each.
//   output:     DataSetChange with remove_landmarks (sorted) and a reason giving the counts per rule.
//   parameters: min_found_ratio (0.25: matched / predicted visible in tracking), min_observations (3
//               keyframes; ORB-SLAM2 asks for 3 in monocular, and with depth counts an observation with
//               right_u twice, so there two keyframes with depth suffice), watch_keyframes (3: keyframes a
//               landmark stays on probation).
//
// Each created landmark is watched from the call that reports it; its age is the number of keyframes since
// its creator (keyframe ids are dense). Per call, each watched landmark is, in this order: dropped when no
// longer in the map; removed when its found ratio is below min_found_ratio; removed when it is at least two
// keyframes old (it had two chances to be observed again) and observed by fewer than min_observations
// keyframes; released when at least watch_keyframes old. A removed landmark is no longer watched.
//
// Not thread-safe: the watch list is the component's state, updated by every call.
#pragma once

#include <cstddef>
#include <functional>
#include <map>
#include <string>

#include "components/mapping/mapping_inputs.hpp"
#include "core/composition/component_registry.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

class LandmarkCuller : public DMComponent<LandmarkCullingInput> {
 public:
  struct Options {
    double min_found_ratio = 0.25;
    int min_observations = 3;
    int watch_keyframes = 3;
  };
  // Both throw ConfigError naming the key for an out-of-range value.
  explicit LandmarkCuller(const Options& options);
  explicit LandmarkCuller(Parameters& parameters);

  // Throws std::invalid_argument without a map, for an invalid current keyframe or an invalid id in
  // `created`.
  DataSetChange decide(const LandmarkCullingInput& input) override;

  // Landmarks still on probation after the last call.
  std::size_t watched() const { return watched_.size(); }
  const Options& options() const { return options_; }
  static void registerWith(ComponentRegistry& registry);

 private:
  LandmarkCuller(const Options& options, const std::function<std::string(const std::string&)>& key_path);

  Options options_;
  std::map<LandmarkId, SampleId> watched_;  // landmark -> the keyframe that created it
};

}  // namespace modslam
