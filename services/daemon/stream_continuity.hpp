// Tells a frame publisher that restarted (a new process, or the same writer looping its recording) from a
// stray frame, from the stamps and writers of the frames the pipeline accepted.
//
// A restarted publisher sends stamps from earlier than the last frame; the pipeline rejects those as out
// of order, which would wedge the daemon for as long as the new stream runs behind the old one. A new
// stream starts (the pipeline forgets its last stamp; map and tracker state stay, so tracking relocalises
// or continues against the map) when a frame stamped at or before the last accepted one arrives
//   - from a writer other than the last accepted frame's, and that writer has unmatched or been silent for
//     kSilenceBeforeNewStream (two live publishers still interleave and are rejected, as they should), or
//   - after kBackwardFramesBeforeNewStream consecutive backward frames (the same writer started over).
// Not thread-safe: the daemon calls it under its input mutex.
#pragma once

#include <chrono>
#include <optional>
#include <string>

#include <fastdds/dds/subscriber/DataReader.hpp>

#include "core/sensor/measurement.hpp"
#include "core/timing/frame_trace.hpp"

namespace modslam {

// A frame publisher that has sent nothing for this long is gone, even if DDS has not noticed yet (a killed
// process is unmatched only when its lease expires, 20 s by default).
inline constexpr std::chrono::seconds kSilenceBeforeNewStream{1};
// Consecutive frames stamped before the stream's last accepted frame after which the stream is taken to
// have restarted: one second at 30 Hz, far more than a reordered or stray frame.
inline constexpr int kBackwardFramesBeforeNewStream = 30;

// The writer's GUID, for log lines.
std::string publisherName(const eprosima::fastdds::dds::InstanceHandle_t& writer);

class StreamContinuity {
 public:
  using Writer = eprosima::fastdds::dds::InstanceHandle_t;

  // Why a frame stamped `stamp` from `writer` starts a new stream; nullopt when it continues this one (or
  // is a stray frame the pipeline will reject).
  std::optional<std::string> restartReason(double stamp, const Writer& writer,
                                           SteadyClock::time_point received) const;
  // The pipeline took the frame. Returns true when it came from another publisher than the last one.
  bool accepted(double stamp, const Writer& writer, SteadyClock::time_point received);
  // The pipeline rejected the frame (its stamp did not follow the last accepted one).
  void rejected(double stamp);
  // DDS says this publisher left.
  void unmatched(const Writer& writer);

 private:
  Writer writer_;
  bool writer_unmatched_ = false;
  std::optional<double> last_stamp_;
  SteadyClock::time_point last_frame_;
  int backward_frames_ = 0;  // consecutive frames stamped before last_stamp_
};

}  // namespace modslam
