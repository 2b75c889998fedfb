#include "components/tracking/keyframe_decider.hpp"

#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace modslam {
namespace {

struct Case {
  const char* name;
  KeyframeDecisionInput input;
  bool insert;
  const char* reason_contains = "";  // checked when inserting
};

KeyframeDecisionInput make(int frames, int tracked, int reference, bool idle, int close_tracked = 150,
                           int close_untracked = 0) {
  KeyframeDecisionInput in;
  in.frames_since_keyframe = frames;
  in.tracked_landmarks = tracked;
  in.reference_tracked_landmarks = reference;
  in.mapping_idle = idle;
  in.close_tracked = close_tracked;
  in.close_untracked = close_untracked;
  return in;
}

void check(KeyframeDecider& decider, const Case& c) {
  const DataSetChange change = decider.decide(c.input);
  EXPECT_EQ(change.insert_current_sample, c.insert) << c.name;
  // The decision never asks for anything else.
  EXPECT_TRUE(change.remove_samples.empty()) << c.name;
  EXPECT_TRUE(change.remove_landmarks.empty()) << c.name;
  EXPECT_TRUE(change.move_to_long_term.empty()) << c.name;
  EXPECT_TRUE(change.retrieve_from_long_term.empty()) << c.name;
  if (c.insert) {
    EXPECT_FALSE(change.reason.empty()) << c.name;
    EXPECT_NE(change.reason.find(c.reason_contains), std::string::npos) << c.name << ": " << change.reason;
  } else {
    EXPECT_TRUE(change.empty()) << c.name;
  }
}

TEST(KeyframeDecider, EachRuleWithDefaultOptions) {
  // Defaults: min_frames 0, max_frames 30, reference_ratio 0.75, min_tracked 15, close 100 / 70.
  KeyframeDecider decider(KeyframeDecider::Options{});
  const std::vector<Case> cases = {
      // Weaker than the reference ratio, with mapping idle (min_frames 0 passed).
      {"weaker, mapping idle", make(1, 70, 100, true), true, "70"},
      {"weaker, mapping idle, first frame", make(0, 74, 100, true), true, "100"},
      {"just at the reference ratio is not weaker", make(5, 75, 100, true), false},
      // Weaker but mapping busy: only after max_frames, or when much weaker (< 25%).
      {"weaker, mapping busy, few frames", make(5, 70, 100, false), false},
      {"weaker, mapping busy, max_frames reached", make(30, 70, 100, false), true, "70"},
      {"weaker, mapping busy, one frame short", make(29, 70, 100, false), false},
      {"much weaker, mapping busy", make(2, 24, 100, false), true, "24"},
      {"just not much weaker, mapping busy", make(2, 25, 100, false), false},
      // Need-close: few close points tracked, many untracked close ones could be added.
      {"need close, strong tracking, mapping busy", make(1, 200, 200, false, 50, 80), true, "close"},
      {"need close, mapping idle", make(1, 200, 200, true, 99, 71), true, "close"},
      {"close untracked at the threshold is no need", make(1, 200, 200, true, 50, 70), false},
      {"close tracked at the threshold is no need", make(1, 200, 200, true, 100, 200), false},
      // Too few tracked: never, whatever else holds.
      {"too few tracked, everything else true", make(100, 15, 100, true, 0, 500), false},
      {"too few tracked, no reference", make(100, 3, 0, true, 0, 500), false},
      {"one more than min_tracked", make(100, 16, 100, true), true, "16"},
      // Strong tracking: never, however long since the last keyframe.
      {"strong tracking, long since, idle", make(1000, 90, 100, true), false},
      {"strong tracking, no reference", make(1000, 90, 0, true), false},
      {"tracking better than the reference", make(40, 300, 100, true), false},
  };
  for (const Case& c : cases)
    check(decider, c);
}

TEST(KeyframeDecider, MinFramesDelaysTheIdleRule) {
  KeyframeDecider decider(KeyframeDecider::Options{.min_frames = 5});
  const std::vector<Case> cases = {
      {"weaker, idle, before min_frames", make(4, 70, 100, true), false},
      {"weaker, idle, at min_frames", make(5, 70, 100, true), true, "70"},
      {"much weaker overrides min_frames", make(1, 20, 100, true), true, "20"},
      {"need close overrides min_frames", make(1, 200, 200, true, 10, 100), true, "close"},
  };
  for (const Case& c : cases)
    check(decider, c);
}

TEST(KeyframeDecider, OptionsChangeTheThresholds) {
  KeyframeDecider::Options options;
  options.max_frames = 10;
  options.reference_ratio = 0.5;
  options.min_tracked = 40;
  options.close_tracked_threshold = 20;
  options.close_untracked_threshold = 10;
  KeyframeDecider decider(options);
  const std::vector<Case> cases = {
      {"70% is not weaker at ratio 0.5", make(50, 70, 100, true), false},
      {"49% is weaker at ratio 0.5", make(1, 49, 100, true), true, "49"},
      {"max_frames 10 with mapping busy", make(10, 45, 100, false), true, "45"},
      {"below the raised min_tracked", make(10, 40, 100, true, 0, 100), false},
      {"close rule with the new thresholds", make(1, 100, 100, false, 19, 11), true, "close"},
      {"not enough untracked close points", make(1, 100, 100, false, 19, 10), false},
  };
  for (const Case& c : cases)
    check(decider, c);
}

TEST(KeyframeDecider, StrongTrackingNeverInsertsAndTooFewTrackedNeverInserts) {
  KeyframeDecider decider(KeyframeDecider::Options{});
  for (int frames = 0; frames <= 120; frames += 7)
    for (const bool idle : {false, true}) {
      for (int tracked = 75; tracked <= 300; tracked += 25)  // >= 75% of the reference's 100
        EXPECT_FALSE(decider.decide(make(frames, tracked, 100, idle)).insert_current_sample)
            << frames << " frames, tracked " << tracked;
      for (int tracked = 0; tracked <= 15; ++tracked)  // <= min_tracked, with need-close true as well
        EXPECT_FALSE(decider.decide(make(frames, tracked, 100, idle, 0, 1000)).insert_current_sample)
            << frames << " frames, tracked " << tracked;
    }
}

TEST(KeyframeDecider, ParametersAreReadAndBadValuesRejectedNamingTheKey) {
  for (const char* yaml :
       {"{min_frames: -1}", "{max_frames: 0}", "{reference_ratio: 0}", "{reference_ratio: 1.2}",
        "{min_tracked: -3}", "{close_tracked_threshold: -1}", "{close_untracked_threshold: -1}"}) {
    Parameters parameters(YAML::Load(yaml), "tracking.keyframe_decider");
    const std::string key = YAML::Load(yaml).begin()->first.as<std::string>();
    try {
      KeyframeDecider decider(parameters);
      ADD_FAILURE() << yaml << " was accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("tracking.keyframe_decider." + key), std::string::npos)
          << e.what();
    }
  }
  Parameters parameters(YAML::Load("{min_frames: 3, reference_ratio: 0.9, min_tracked: 50}"),
                        "tracking.keyframe_decider");
  KeyframeDecider decider(parameters);
  parameters.finish();
  check(decider, {"reads min_frames", make(2, 85, 100, true), false});
  check(decider, {"reads reference_ratio", make(3, 85, 100, true), true, "85"});
  check(decider, {"reads min_tracked", make(3, 50, 100, true), false});
}

}  // namespace
}  // namespace modslam
