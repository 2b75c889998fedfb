// Role DM: decides whether the current frame becomes a keyframe (ORB-SLAM2's policy, for RGB-D/stereo).
// A keyframe is inserted when tracking weakens relative to the reference keyframe (fewer than
// `reference_ratio` of its well-observed landmarks are tracked) or too few close points are tracked while
// enough untracked close points could be added, and either enough frames passed or mapping is idle.
// Input: KeyframeDecisionInput (counts tracking measured this frame). Output: DataSetChange with
// insert_current_sample and the reason. Parameters: min_frames (0), max_frames (30 = camera fps),
// reference_ratio (0.75), min_tracked (15), close_tracked_threshold (100), close_untracked_threshold (70).
#pragma once

#include "core/composition/component_registry.hpp"
#include "core/roles/roles.hpp"

namespace modslam {

struct KeyframeDecisionInput {
  int frames_since_keyframe = 0;
  int tracked_landmarks = 0;            // inlier C2 matches of the current frame
  int reference_tracked_landmarks = 0;  // landmarks of the reference keyframe observed by >= 2-3 keyframes
  int close_tracked = 0;                // close-depth features matched to landmarks
  int close_untracked = 0;              // close-depth features without a landmark
  bool mapping_idle = true;             // the mapping group's keyframe queue is empty
};

class KeyframeDecider : public DMComponent<KeyframeDecisionInput> {
 public:
  struct Options {
    int min_frames = 0;
    int max_frames = 30;
    double reference_ratio = 0.75;
    int min_tracked = 15;
    int close_tracked_threshold = 100;
    int close_untracked_threshold = 70;
  };
  explicit KeyframeDecider(const Options& options) : options_(options) {}
  explicit KeyframeDecider(Parameters& parameters);

  DataSetChange decide(const KeyframeDecisionInput& input) override;

  static void registerWith(ComponentRegistry& registry);

 private:
  Options options_;
};

}  // namespace modslam
