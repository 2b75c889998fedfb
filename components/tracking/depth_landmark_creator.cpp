#include "components/tracking/depth_landmark_creator.hpp"

#include <algorithm>

namespace modslam {

DepthLandmarkCreator::DepthLandmarkCreator(Parameters& p)
    : DepthLandmarkCreator(Options{
          p.get<double>(
              "close_depth_baselines", 40.0, [](const double& v) { return v > 0; }, "positive"),
          p.get<int>(
              "min_new", 100, [](const int& v) { return v >= 0; }, "non-negative"),
          p.get<double>(
              "min_observed_fraction", 0.5, [](const double& v) { return v >= 0 && v <= 1; }, "in [0, 1]"),
          p.get<int>(
              "max_new", 0, [](const int& v) { return v >= 0; }, "non-negative (0 = no limit)")}) {}

LandmarkEstimates DepthLandmarkCreator::estimate(const DepthLandmarkInput& in) {
  const FeatureSet& f = *in.features;
  std::vector<std::pair<float, FeatureIndex>> by_depth;
  by_depth.reserve(f.size());
  int tracked = 0;
  for (FeatureIndex i = 0; i < f.size(); ++i) {
    if (in.feature_taken && (*in.feature_taken)[i])
      ++tracked;
    else if (f.hasDepth(i))
      by_depth.emplace_back(f.depth[i], i);
  }
  std::sort(by_depth.begin(), by_depth.end());

  const double close = closeDepth(in.baseline);
  const int observed_wanted =
      static_cast<int>(options_.min_observed_fraction * static_cast<double>(f.size()));
  LandmarkEstimates out;
  for (const auto& [depth, i] : by_depth) {
    const int created = static_cast<int>(out.landmarks.size());
    if (depth > close && created >= options_.min_new && tracked + created >= observed_wanted) break;
    if (options_.max_new > 0 && created >= options_.max_new) break;
    const Eigen::Vector3d p_camera = in.camera->unproject(f.keypoints[i].undistorted.cast<double>(), depth);
    out.landmarks.push_back({i, in.T_world_camera * p_camera});
  }
  return out;
}

void DepthLandmarkCreator::registerWith(ComponentRegistry& registry) {
  registry.add<XComponent<DepthLandmarkInput, LandmarkEstimates>, DepthLandmarkCreator>(
      "depth_landmark_creator", "X: landmarks from measured depth, close points first");
}

}  // namespace modslam
