#include "services/mapping/adjustment_problem.hpp"

#include <algorithm>
#include <unordered_map>
#include <unordered_set>

namespace modslam {

LocalBundleAdjustmentInput adjustmentProblem(const KeyframeMap& map, const std::vector<SampleId>& free,
                                             const PinholeCamera& camera, double bf) {
  std::unordered_map<SampleId, std::shared_ptr<const Keyframe>> window;
  for (const SampleId id : free)
    if (auto keyframe = map.keyframe(id)) window.emplace(id, std::move(keyframe));
  std::vector<LandmarkId> landmarks;
  std::unordered_set<LandmarkId> in_window;
  for (const auto& [kid, kf] : window)
    for (const LandmarkId lid : *kf->landmarks)
      if (lid.valid() && map.points.contains(lid) && in_window.insert(lid).second) landmarks.push_back(lid);
  std::sort(landmarks.begin(), landmarks.end());

  LocalBundleAdjustmentInput input;
  input.camera = camera;
  input.bf = bf;
  std::unordered_map<SampleId, std::shared_ptr<const Keyframe>> fixed;
  for (const LandmarkId lid : landmarks) {
    const MapPoint* point = map.points.find(lid);
    input.landmarks.push_back({lid, point->landmark.position_world});
    for (const C5LandmarkSample& o : point->observations) {
      const Keyframe* observer = nullptr;
      if (const auto it = window.find(o.sample); it != window.end()) {
        observer = it->second.get();
      } else {
        auto [it_fixed, inserted] = fixed.try_emplace(o.sample);
        if (inserted) it_fixed->second = map.keyframe(o.sample);
        observer = it_fixed->second.get();
      }
      // An observation whose feature or octave lies outside its keyframe's arrays is left out rather than
      // read past them; a FeatureSet without a pyramid was detected at one scale (unit variance).
      if (!observer || !observer->sample.features || o.feature >= observer->sample.features->size()) continue;
      const FeatureSet& f = *observer->sample.features;
      const Keypoint& kp = f.keypoints[o.feature];
      const auto& sigma2 = f.pyramid.sigma2;
      if (!sigma2.empty() && (kp.octave < 0 || static_cast<std::size_t>(kp.octave) >= sigma2.size()))
        continue;
      LocalBundleAdjustmentInput::Observation observation;
      observation.keyframe = o.sample;
      observation.landmark = lid;
      observation.feature = o.feature;
      observation.pixel = kp.undistorted.cast<double>();
      observation.right_u = o.feature < f.right_u.size() ? f.right_u[o.feature] : -1.0;
      observation.inv_sigma2 = sigma2.empty() ? 1.0 : 1.0 / sigma2[static_cast<std::size_t>(kp.octave)];
      observation.disparity_inv_sigma2 = f.disparityInformation(o.feature);
      input.observations.push_back(observation);
    }
  }
  std::vector<SampleId> ids;
  for (const auto& [kid, kf] : window)
    ids.push_back(kid);
  std::sort(ids.begin(), ids.end());
  for (const SampleId kid : ids)
    input.keyframes.push_back({kid, window.at(kid)->sample.T_world_camera, !window.at(kid)->parent.valid()});
  std::vector<SampleId> fixed_ids;
  for (const auto& [kid, kf] : fixed)
    if (kf) fixed_ids.push_back(kid);
  std::sort(fixed_ids.begin(), fixed_ids.end());
  for (const SampleId kid : fixed_ids)
    input.keyframes.push_back({kid, fixed.at(kid)->sample.T_world_camera, true});
  return input;
}

}  // namespace modslam
