#include "components/tracking/keyframe_decider.hpp"

namespace modslam {

KeyframeDecider::KeyframeDecider(Parameters& p)
    : KeyframeDecider(Options{
          p.get<int>(
              "min_frames", 0, [](const int& v) { return v >= 0; }, "non-negative"),
          p.get<int>(
              "max_frames", 30, [](const int& v) { return v >= 1; }, "at least 1"),
          p.get<double>(
              "reference_ratio", 0.75, [](const double& v) { return v > 0 && v <= 1; }, "in (0, 1]"),
          p.get<int>(
              "min_tracked", 15, [](const int& v) { return v >= 0; }, "non-negative"),
          p.get<int>(
              "close_tracked_threshold", 100, [](const int& v) { return v >= 0; }, "non-negative"),
          p.get<int>(
              "close_untracked_threshold", 70, [](const int& v) { return v >= 0; }, "non-negative")}) {}

DataSetChange KeyframeDecider::decide(const KeyframeDecisionInput& in) {
  DataSetChange change;
  const bool need_close = in.close_tracked < options_.close_tracked_threshold &&
                          in.close_untracked > options_.close_untracked_threshold;
  const bool long_since = in.frames_since_keyframe >= options_.max_frames;
  const bool idle_and_allowed = in.frames_since_keyframe >= options_.min_frames && in.mapping_idle;
  const bool much_weaker = in.tracked_landmarks < 0.25 * in.reference_tracked_landmarks;
  const bool weaker = in.tracked_landmarks < options_.reference_ratio * in.reference_tracked_landmarks;
  const bool enough = in.tracked_landmarks > options_.min_tracked;

  if (!((long_since || idle_and_allowed || much_weaker || need_close) && (weaker || need_close) && enough))
    return change;
  change.insert_current_sample = true;
  // Inserting needs `weaker || need_close`, so one of the two explains it.
  change.reason = need_close ? "too few close points tracked"
                             : "tracked " + std::to_string(in.tracked_landmarks) + " of reference's " +
                                   std::to_string(in.reference_tracked_landmarks);
  return change;
}

void KeyframeDecider::registerWith(ComponentRegistry& registry) {
  registry.add<DMComponent<KeyframeDecisionInput>, KeyframeDecider>(
      "orbslam_keyframe_policy", "DM: ORB-SLAM2-style keyframe decision for RGB-D/stereo");
}

}  // namespace modslam
