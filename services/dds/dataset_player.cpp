#include "services/dds/dataset_player.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "core/logging/log.hpp"
#include "modslam_idl/sensorsPubSubTypes.h"
#include "services/dds/sensor_messages.hpp"

namespace modslam::dds {

namespace {

using Clock = std::chrono::steady_clock;

std::size_t endFrameOf(const Dataset& dataset, const PlaybackOptions& options) {
  if (!(options.rate >= 0) || !std::isfinite(options.rate))
    throw std::invalid_argument("playback rate must be finite and not negative");
  if (options.first_frame >= dataset.size())
    throw std::invalid_argument("first frame " + std::to_string(options.first_frame) +
                                " is past the end of " + dataset.root().string() + " (" +
                                std::to_string(dataset.size()) + " frames)");
  const std::size_t available = dataset.size() - options.first_frame;
  const std::size_t count = options.max_frames > 0 ? std::min(options.max_frames, available) : available;
  if (options.loop && count < 2)
    throw std::invalid_argument("looping needs at least two frames to know the frame period");
  if (options.prefetch_frames == 0) throw std::invalid_argument("prefetch must hold at least one frame");
  return options.first_frame + count;
}

double passSeconds(const Dataset& dataset, std::size_t first, std::size_t end) {
  const std::size_t count = end - first;
  if (count < 2) return 0;
  const double span = dataset.stamp(end - 1) - dataset.stamp(first);
  return span + span / double(count - 1);
}

double depthScaleOf(const CameraCalibration& calibration) {
  const auto* rgbd = std::get_if<RgbdCamera>(&calibration);
  return rgbd ? rgbd->depth_scale : 0.0;
}

double secondsBetween(Clock::time_point from, Clock::time_point to) {
  return std::chrono::duration<double>(to - from).count();
}

}  // namespace

DatasetPlayer::DatasetPlayer(const Dataset& dataset, const ParticipantOptions& participant,
                             PlaybackOptions options)
    : dataset_(dataset),
      options_(std::move(options)),
      end_frame_(endFrameOf(dataset, options_)),
      pass_seconds_(passSeconds(dataset, options_.first_frame, end_frame_)),
      depth_scale_(depthScaleOf(dataset.calibration())),
      participant_(participant),
      loaded_(options_.prefetch_frames, OverflowPolicy::kBlock) {
  calibration_writer_ = participant_.createWriter<msg::CameraCalibrationPubSubType>(topics::kCalibration);
  if (std::holds_alternative<RgbdCamera>(dataset_.calibration()))
    frame_writer_ = participant_.createWriter<msg::RgbdFramePubSubType>(topics::kRgbdFrames);
  else
    frame_writer_ = participant_.createWriter<msg::StereoFramePubSubType>(topics::kStereoFrames);
}

DatasetPlayer::~DatasetPlayer() {
  stop();
  stopLoader();
}

void DatasetPlayer::stop() {
  stop_.request_stop();
  loaded_.close();  // wakes the loader if it waits for room
}

void DatasetPlayer::stopLoader() {
  stop();
  if (loader_.joinable()) loader_.join();
}

bool DatasetPlayer::sleepUntil(Clock::time_point when) {
  std::unique_lock lock(sleep_mutex_);
  sleep_.wait_until(lock, stop_.get_token(), when, [] { return false; });
  return !stop_.stop_requested();
}

bool DatasetPlayer::waitForSubscriber() {
  const auto deadline = Clock::now() + options_.wait_for_subscriber;
  fdds::PublicationMatchedStatus matched;
  for (;;) {
    frame_writer_->get_publication_matched_status(matched);
    if (matched.current_count > 0) break;
    if (Clock::now() >= deadline || !sleepUntil(Clock::now() + std::chrono::milliseconds(10))) return false;
  }
  // The reader's participant usually has a calibration reader too: give it the calibration before the
  // first frame, so that frame is not rejected as uncalibrated. At most a second: this wait ignores stop().
  const auto remaining =
      std::clamp(deadline - Clock::now(), Clock::duration(0), Clock::duration(std::chrono::seconds(1)));
  const auto remaining_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(remaining).count();
  calibration_writer_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(
      std::int32_t(remaining_ns / 1'000'000'000), std::uint32_t(remaining_ns % 1'000'000'000)));
  return true;
}

DatasetPlayer::PreparedFrame DatasetPlayer::prepare(std::size_t index, std::size_t pass) const {
  SensorFrame frame = dataset_.load(index);
  PreparedFrame prepared;
  prepared.stamp = dataset_.stamp(index) + double(pass) * pass_seconds_;
  const double seconds_after_first = prepared.stamp - dataset_.stamp(options_.first_frame);
  if (options_.rate > 0)
    prepared.due = std::chrono::nanoseconds(std::llround(seconds_after_first / options_.rate * 1e9));
  const std::uint64_t frame_number = index + pass * dataset_.size();
  if (auto* rgbd = std::get_if<RgbdFrame>(&frame)) {
    rgbd->stamp = prepared.stamp;
    rgbd->sequence = frame_number;
    prepared.message = encodeRgbdFrame(*rgbd, depth_scale_, options_.camera_id);
  } else {
    auto& stereo = std::get<StereoFrame>(frame);
    stereo.stamp = prepared.stamp;
    stereo.sequence = frame_number;
    prepared.message = encodeStereoFrame(stereo, options_.camera_id);
  }
  return prepared;
}

void DatasetPlayer::loadFrames() {
  try {
    bool accepted = true;  // false once stopped: push() refuses items after stop() closed the queue
    for (std::size_t pass = 0; accepted && (pass == 0 || options_.loop); ++pass)
      for (std::size_t index = options_.first_frame; accepted && index < end_frame_; ++index)
        accepted = !stop_.stop_requested() && loaded_.push(prepare(index, pass));
    if (accepted) loaded_.push(EndOfPlayback{});
  } catch (...) {
    loaded_.push(std::current_exception());
  }
  loader_finished_ = true;
}

bool DatasetPlayer::waitForPrefetch() {
  const std::size_t frames_per_pass = end_frame_ - options_.first_frame;
  const std::size_t target =
      options_.loop ? options_.prefetch_frames : std::min(options_.prefetch_frames, frames_per_pass);
  while (loaded_.depth() < target && !loader_finished_)
    if (!sleepUntil(Clock::now() + std::chrono::milliseconds(1))) return false;
  return true;
}

bool DatasetPlayer::write(PreparedFrame& frame) {
  return std::visit(
      [&](auto& message) {
        message.publish_time_ns(monotonicNanoseconds());
        return frame_writer_->write(&message);
      },
      frame.message);
}

PlaybackSummary DatasetPlayer::run() {
  auto logger = log::get("play");
  PlaybackSummary summary;
  msg::CameraCalibration calibration = encodeCalibration(dataset_.calibration(), options_.camera_id);
  if (!calibration_writer_->write(&calibration))
    throw DdsError(std::string("the writer of ") + topics::kCalibration.name + " refused the calibration");
  summary.subscriber_matched = waitForSubscriber();
  if (stop_.stop_requested()) return summary;
  if (!summary.subscriber_matched)
    logger->warn("no frame reader matched within {} ms; publishing anyway",
                 options_.wait_for_subscriber.count());

  loader_ = std::thread([this] { loadFrames(); });
  if (!waitForPrefetch()) {
    stopLoader();
    return summary;
  }
  std::vector<double> lateness_ms;
  Clock::time_point start, first_written, last_written;
  double first_stamp = 0, last_stamp = 0;
  try {
    while (!stop_.stop_requested()) {
      auto item = loaded_.pop(std::chrono::milliseconds(50));
      if (!item) continue;
      if (std::holds_alternative<EndOfPlayback>(*item)) break;
      if (auto* error = std::get_if<std::exception_ptr>(&*item)) std::rethrow_exception(*error);
      auto& frame = std::get<PreparedFrame>(*item);
      if (summary.frames_published == 0) start = Clock::now();
      const auto due = start + frame.due;
      const bool decoded_in_time = Clock::now() <= due;
      if (options_.rate > 0 && !sleepUntil(due)) break;
      const auto written = Clock::now();
      if (!write(frame)) ++summary.frames_refused;
      if (options_.rate > 0) {
        const double late_ms = std::chrono::duration<double, std::milli>(written - due).count();
        lateness_ms.push_back(late_ms);
        if (written - due > kLateFrameThreshold) {
          ++summary.late_frames;
          if (!decoded_in_time) ++summary.late_from_decoding;
        }
      }
      if (summary.frames_published == 0) {
        first_written = written;
        first_stamp = frame.stamp;
      }
      last_written = written;
      last_stamp = frame.stamp;
      if (summary.frames_published % (end_frame_ - options_.first_frame) == 0) ++summary.passes;
      ++summary.frames_published;
    }
  } catch (...) {
    stopLoader();
    throw;
  }
  stopLoader();
  // Frames are written asynchronously: let the last ones leave before the participant goes away.
  frame_writer_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(1, 0));

  if (summary.frames_published > 1) {
    summary.publish_seconds = secondsBetween(first_written, last_written);
    if (summary.publish_seconds > 0)
      summary.achieved_rate_hz = double(summary.frames_published - 1) / summary.publish_seconds;
    if (options_.rate > 0 && last_stamp > first_stamp)
      summary.nominal_rate_hz =
          double(summary.frames_published - 1) * options_.rate / (last_stamp - first_stamp);
  }
  summary.lateness_ms = summarizeLatency(std::move(lateness_ms));
  return summary;
}

}  // namespace modslam::dds
