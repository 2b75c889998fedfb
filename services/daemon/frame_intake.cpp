#include "services/daemon/frame_intake.hpp"

#include <algorithm>
#include <type_traits>

namespace modslam {

namespace {
// How often a waiting input thread looks whether the intake was closed.
constexpr std::chrono::milliseconds kClosePoll{20};
}  // namespace

FrameIntake::FrameIntake(std::size_t capacity) : queue_(capacity, OverflowPolicy::kDropOldest) {}

bool FrameIntake::push(ReceivedFrame frame) {
  pushing_.fetch_add(1);
  frame.arrival = arrivals_.fetch_add(1);
  const bool accepted = !queue_.closed() && queue_.push(std::move(frame));
  pushing_.fetch_sub(1);
  return accepted;
}

bool FrameIntake::takeQueued() {
  bool any = false;
  while (taken_.size() < queue_.capacity()) {
    auto frame = queue_.tryPop();
    if (!frame) break;
    taken_.push_back(std::move(*frame));
    any = true;
  }
  return any;
}

std::optional<ReceivedFrame> FrameIntake::next() {
  while (taken_.empty()) {
    if (auto frame = queue_.pop(kClosePoll)) {
      taken_.push_back(std::move(*frame));
      break;
    }
    // A push that started before close() has finished once pushing_ reads 0 after closed(); one that starts
    // later sees closed() and refuses. So what is queued now is all there will be.
    if (queue_.closed() && pushing_.load() == 0 && !takeQueued()) return std::nullopt;
  }
  takeQueued();
  const auto earliest = std::min_element(taken_.begin(), taken_.end(),
                                         [](const auto& a, const auto& b) { return a.arrival < b.arrival; });
  ReceivedFrame frame = std::move(*earliest);
  taken_.erase(earliest);
  return frame;
}

void FrameIntake::close() {
  queue_.close();
}

dds::Decoded<SensorFrame> decodeReceivedFrame(const ReceivedFrame& frame,
                                              const std::optional<AcceptedCamera>& camera) {
  return std::visit(
      [&](const auto& message) -> dds::Decoded<SensorFrame> {
        constexpr bool stereo = std::is_same_v<std::decay_t<decltype(message)>, msg::StereoFrame>;
        const std::string frame_name = "frame " + std::to_string(message.frame_number());
        if (!camera)
          return dds::MessageRejection{"missing_calibration", frame_name + " arrived before any calibration"};
        if (stereo != camera->stereo)
          return dds::MessageRejection{"wrong_camera_kind",
                                       frame_name + (stereo ? " is a stereo pair but the camera is RGB-D"
                                                            : " is RGB-D but the camera is a stereo rig")};
        dds::Decoded<SensorFrame> decoded;
        if constexpr (stereo)
          decoded = dds::decodeStereoFrame(message, camera->expectation);
        else
          decoded = dds::decodeRgbdFrame(message, camera->expectation);
        if (auto* rejection = std::get_if<dds::MessageRejection>(&decoded))
          rejection->detail = frame_name + ": " + rejection->detail;
        return decoded;
      },
      frame.message);
}

}  // namespace modslam
