// Per-frame latency trace: each stage stamps the steady clock when it finishes with a frame. Fixed-size and
// allocation-free so it can ride along with every frame through the queues.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <optional>
#include <string_view>

namespace modslam {

using SteadyClock = std::chrono::steady_clock;

// The stages a frame passes, in pipeline order. Names are what timings.json and the DDS timing topic use.
enum class Stage : std::uint8_t {
  kReceived,         // frame entered modslam (DDS callback or dataset reader)
  kDequeued,         // tracking thread took it off its input queue
  kFeaturesDone,     // F: features extracted and depth/stereo associated
  kMotionTracked,    // C + X: matched against the last frame / reference keyframe and pose optimised
  kLocalMapTracked,  // C2 + X: local map projected, matched and pose re-optimised
  kKeyframeDecided,  // DM: keyframe decision made
  kPosePublished,    // result handed to the output queue / DDS writer
  kCount
};

constexpr std::array<std::string_view, static_cast<std::size_t>(Stage::kCount)> kStageNames = {
    "received", "dequeued", "features", "motion_tracking", "local_map", "keyframe_decision", "published"};

constexpr std::string_view stageName(Stage stage) {
  return kStageNames[static_cast<std::size_t>(stage)];
}

class FrameTrace {
 public:
  void stamp(Stage stage) { stamp(stage, SteadyClock::now()); }
  void stamp(Stage stage, SteadyClock::time_point when) {
    const auto i = static_cast<std::size_t>(stage);
    times_[i] = when;
    present_ |= static_cast<std::uint16_t>(1u << i);
  }
  bool has(Stage stage) const { return present_ & (1u << static_cast<std::size_t>(stage)); }
  // Milliseconds from `from` to `to`; nullopt when either stage was skipped (e.g. no local map when LOST).
  std::optional<double> millisecondsBetween(Stage from, Stage to) const {
    if (!has(from) || !has(to)) return std::nullopt;
    return std::chrono::duration<double, std::milli>(times_[static_cast<std::size_t>(to)] -
                                                     times_[static_cast<std::size_t>(from)])
        .count();
  }
  // Duration of `stage` itself: from the latest earlier stage that was stamped to this one.
  std::optional<double> stageMilliseconds(Stage stage) const {
    for (int i = static_cast<int>(stage) - 1; i >= 0; --i)
      if (has(static_cast<Stage>(i))) return millisecondsBetween(static_cast<Stage>(i), stage);
    return std::nullopt;
  }

 private:
  std::array<SteadyClock::time_point, static_cast<std::size_t>(Stage::kCount)> times_{};
  std::uint16_t present_ = 0;
};

static_assert(static_cast<std::size_t>(Stage::kCount) <= 16, "FrameTrace keeps its stage mask in 16 bits");

}  // namespace modslam
