#include "services/daemon/stream_continuity.hpp"

#include <sstream>

namespace modslam {

std::string publisherName(const eprosima::fastdds::dds::InstanceHandle_t& writer) {
  eprosima::fastrtps::rtps::GUID_t guid;
  eprosima::fastrtps::rtps::iHandle2GUID(guid, writer);
  std::ostringstream text;
  text << guid;
  return text.str();
}

std::optional<std::string> StreamContinuity::restartReason(double stamp, const Writer& writer,
                                                           SteadyClock::time_point received) const {
  if (!last_stamp_ || stamp > *last_stamp_) return std::nullopt;
  const bool writer_gone = writer_unmatched_ || received - last_frame_ > kSilenceBeforeNewStream;
  if (writer != writer_ && writer_gone)
    return "a new frame publisher (" + publisherName(writer) + ") replaced " + publisherName(writer_);
  if (stamp < *last_stamp_ && backward_frames_ >= kBackwardFramesBeforeNewStream)
    return std::to_string(backward_frames_) + " consecutive frames were stamped before " +
           std::to_string(*last_stamp_) + " s";
  return std::nullopt;
}

bool StreamContinuity::accepted(double stamp, const Writer& writer, SteadyClock::time_point received) {
  const bool publisher_changed = writer != writer_ && last_stamp_.has_value();
  writer_ = writer;
  writer_unmatched_ = false;
  last_stamp_ = stamp;
  last_frame_ = received;
  backward_frames_ = 0;
  return publisher_changed;
}

void StreamContinuity::rejected(double stamp) {
  if (last_stamp_ && stamp < *last_stamp_) ++backward_frames_;
}

void StreamContinuity::unmatched(const Writer& writer) {
  if (writer == writer_) writer_unmatched_ = true;
}

}  // namespace modslam
