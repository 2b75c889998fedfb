// DatasetPlayer publishing short synthetic sequences to readers in the same process, on a DDS domain of
// its own: the calibration and every frame arrive, pacing follows the stamps and the rate, loops keep
// stamps increasing, a late reader is waited for, and no shared-memory file outlives the participants.
// Timing bounds are generous: the build machine is shared, so they catch a wrong schedule, not jitter.
#include "services/dds/dataset_player.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "modslam_idl/sensorsPubSubTypes.h"
#include "services/dds/common_messages.hpp"
#include "services/dds/sample_listener.hpp"
#include "tests/support/dds_test_support.hpp"
#include "tests/support/synthetic_sequences.hpp"

namespace modslam::dds {
namespace {

using Clock = std::chrono::steady_clock;

ParticipantOptions participantOptions(const char* name) {
  ParticipantOptions options;
  options.domain = testing::freshDomainId(200);
  options.name = name;
  return options;
}

struct ReceivedFrame {
  std::uint64_t number = 0;
  double stamp = 0;
  std::int64_t published_ns = 0;
  std::int64_t received_ns = 0;
};

// A camera consumer: takes the calibration and the frames of either kind.
class FrameSink {
 public:
  FrameSink()
      : rgbd_([this](const msg::RgbdFrame& m, const fdds::SampleInfo& info) {
          if (info.valid_data) add(m.frame_number(), m.stamp(), m.publish_time_ns(), m.color().size());
        }),
        stereo_([this](const msg::StereoFrame& m, const fdds::SampleInfo& info) {
          if (info.valid_data) add(m.frame_number(), m.stamp(), m.publish_time_ns(), m.left().size());
        }),
        calibration_([this](const msg::CameraCalibration& m, const fdds::SampleInfo& info) {
          std::lock_guard lock(mutex_);
          if (info.valid_data) calibration_message_ = m;
        }),
        participant_(participantOptions("frame_sink")) {
    participant_.createReader<msg::CameraCalibrationPubSubType>(topics::kCalibration, &calibration_);
    participant_.createReader<msg::RgbdFramePubSubType>(topics::kRgbdFrames, &rgbd_);
    participant_.createReader<msg::StereoFramePubSubType>(topics::kStereoFrames, &stereo_);
  }

  std::vector<ReceivedFrame> frames() const {
    std::lock_guard lock(mutex_);
    return frames_;
  }
  std::size_t frameCount() const {
    std::lock_guard lock(mutex_);
    return frames_.size();
  }
  std::optional<msg::CameraCalibration> calibration() const {
    std::lock_guard lock(mutex_);
    return calibration_message_;
  }
  std::size_t lastImageBytes() const {
    std::lock_guard lock(mutex_);
    return last_image_bytes_;
  }

 private:
  void add(std::uint64_t number, const msg::Time& stamp, std::int64_t published_ns, std::size_t image_bytes) {
    const std::int64_t received_ns = monotonicNanoseconds();
    std::lock_guard lock(mutex_);
    frames_.push_back({number, toSeconds(stamp), published_ns, received_ns});
    last_image_bytes_ = image_bytes;
  }

  mutable std::mutex mutex_;
  std::vector<ReceivedFrame> frames_;
  std::optional<msg::CameraCalibration> calibration_message_;
  std::size_t last_image_bytes_ = 0;
  SampleListener<msg::RgbdFrame> rgbd_;
  SampleListener<msg::StereoFrame> stereo_;
  SampleListener<msg::CameraCalibration> calibration_;
  Participant participant_;
};

std::unique_ptr<Dataset> rgbdSequence() {
  return openDataset(testing::cachedSyntheticSequence("loop", 600, false, 1.0, 45));
}

double median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return values[values.size() / 2];
}

TEST(DatasetPlayer, PublishesCalibrationThenEveryFrameAtTheRecordedPace) {
  const auto dataset = rgbdSequence();
  FrameSink sink;
  PlaybackOptions options;
  options.max_frames = 30;
  options.camera_id = "test_camera";
  options.prefetch_frames = 30;  // pacing, not this (shared) machine's PNG decoding speed, is under test
  PlaybackSummary summary;
  {
    DatasetPlayer player(*dataset, participantOptions("player"), options);
    summary = player.run();
  }
  EXPECT_TRUE(summary.subscriber_matched);
  EXPECT_EQ(summary.frames_published, 30u);
  EXPECT_EQ(summary.passes, 1u);
  ASSERT_TRUE(testing::eventually([&] { return sink.frameCount() >= 30; }, std::chrono::seconds(3)));
  const auto frames = sink.frames();
  ASSERT_EQ(frames.size(), 30u);

  const auto calibration = sink.calibration();
  ASSERT_TRUE(calibration);
  EXPECT_EQ(calibration->camera_id(), "test_camera");
  EXPECT_EQ(calibration->kind(), msg::CAMERA_RGBD);
  EXPECT_DOUBLE_EQ(calibration->left().fx(), std::get<RgbdCamera>(dataset->calibration()).camera.fx());
  EXPECT_EQ(sink.lastImageBytes(), 640u * 480u * 3u);

  // Frames in order with their recorded stamps; each written at its scheduled offset from the first.
  std::vector<double> schedule_error_ms, transport_ms;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i].number, i);
    EXPECT_NEAR(frames[i].stamp, dataset->stamp(i), 1e-6);
    const double written_s = double(frames[i].published_ns - frames[0].published_ns) * 1e-9;
    schedule_error_ms.push_back(std::abs(written_s - (dataset->stamp(i) - dataset->stamp(0))) * 1e3);
    transport_ms.push_back(double(frames[i].received_ns - frames[i].published_ns) * 1e-6);
  }
  const double span_s = dataset->stamp(29) - dataset->stamp(0);
  EXPECT_NEAR(summary.publish_seconds, span_s, 0.25 * span_s);
  EXPECT_NEAR(summary.achieved_rate_hz, 30.0, 6.0);
  EXPECT_NEAR(summary.nominal_rate_hz, 30.0, 0.5);
  EXPECT_LT(median(schedule_error_ms), 5.0);
  EXPECT_LT(summary.lateness_ms.p50, 5.0);
  std::printf(
      "pacing: schedule error median %.3f ms max %.3f ms; late frames %zu; in-process frame delivery "
      "median %.3f ms\n",
      median(schedule_error_ms), *std::max_element(schedule_error_ms.begin(), schedule_error_ms.end()),
      summary.late_frames, median(transport_ms));
}

TEST(DatasetPlayer, RateScalesThePace) {
  const auto dataset = rgbdSequence();
  FrameSink sink;
  PlaybackOptions options;
  options.max_frames = 30;
  options.rate = 2.0;
  options.prefetch_frames = 30;
  DatasetPlayer player(*dataset, participantOptions("player"), options);
  const PlaybackSummary summary = player.run();
  EXPECT_EQ(summary.frames_published, 30u);
  const double span_s = (dataset->stamp(29) - dataset->stamp(0)) / 2.0;
  EXPECT_NEAR(summary.publish_seconds, span_s, 0.3 * span_s);
  EXPECT_NEAR(summary.nominal_rate_hz, 60.0, 1.0);
  EXPECT_NEAR(summary.achieved_rate_hz, 60.0, 15.0);
}

TEST(DatasetPlayer, UnpacedPlaybackSkipsTheSchedule) {
  const auto dataset = rgbdSequence();
  PlaybackOptions options;
  options.max_frames = 10;
  options.rate = 0;
  options.wait_for_subscriber = std::chrono::milliseconds(0);
  DatasetPlayer player(*dataset, participantOptions("player"), options);
  const PlaybackSummary summary = player.run();
  EXPECT_EQ(summary.frames_published, 10u);
  EXPECT_EQ(summary.lateness_ms.count, 0u);
  EXPECT_EQ(summary.nominal_rate_hz, 0.0);
}

TEST(DatasetPlayer, LoopKeepsStampsAndFrameNumbersIncreasingUntilStopped) {
  const auto dataset = rgbdSequence();
  FrameSink sink;
  PlaybackOptions options;
  options.max_frames = 5;
  options.first_frame = 2;
  options.rate = 3.0;
  options.loop = true;
  DatasetPlayer player(*dataset, participantOptions("player"), options);
  PlaybackSummary summary;
  std::thread playing([&] { summary = player.run(); });
  const bool enough = testing::eventually([&] { return sink.frameCount() >= 13; }, std::chrono::seconds(5));
  const auto stop_asked = Clock::now();
  player.stop();
  playing.join();
  const double stop_seconds = std::chrono::duration<double>(Clock::now() - stop_asked).count();
  ASSERT_TRUE(enough);
  EXPECT_GE(summary.passes, 3u);
  EXPECT_LT(stop_seconds, 1.5);  // includes flushing the writer (at most 1 s)

  // Pass p of dataset frame i: stamp(i) + p * (range duration + one period), number i + p * size.
  const double period = (dataset->stamp(6) - dataset->stamp(2)) / 4.0;
  const double pass_seconds = dataset->stamp(6) - dataset->stamp(2) + period;
  const auto frames = sink.frames();
  std::size_t boundaries = 0;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const std::uint64_t index = frames[k].number % dataset->size();
    const std::uint64_t pass = frames[k].number / dataset->size();
    ASSERT_GE(index, 2u);
    ASSERT_LE(index, 6u);
    EXPECT_NEAR(frames[k].stamp, dataset->stamp(index) + double(pass) * pass_seconds, 1e-6);
    if (k > 0) {
      EXPECT_GT(frames[k].number, frames[k - 1].number);
      EXPECT_GT(frames[k].stamp, frames[k - 1].stamp);
    }
    // From the last frame of a pass to the first of the next, stamps advance by one frame period.
    const bool pass_boundary = k > 0 && index == 2 && frames[k - 1].number % dataset->size() == 6 &&
                               frames[k - 1].number / dataset->size() + 1 == pass;
    if (pass_boundary) {
      EXPECT_NEAR(frames[k].stamp - frames[k - 1].stamp, period, 1e-6);
      ++boundaries;
    }
  }
  EXPECT_GE(boundaries, 2u);
}

TEST(DatasetPlayer, WaitsForAFrameReaderThatJoinsLate) {
  const auto dataset = rgbdSequence();
  PlaybackOptions options;
  options.max_frames = 5;
  DatasetPlayer player(*dataset, participantOptions("player"), options);
  PlaybackSummary summary;
  std::thread playing([&] { summary = player.run(); });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  FrameSink sink;
  playing.join();
  EXPECT_TRUE(summary.subscriber_matched);
  ASSERT_TRUE(testing::eventually([&] { return sink.frameCount() >= 5; }, std::chrono::seconds(3)));
  EXPECT_EQ(sink.frames().front().number, 0u);
  EXPECT_TRUE(sink.calibration());  // transient-local: published before the sink existed
}

TEST(DatasetPlayer, PublishesAnywayWhenNoReaderMatchesInTime) {
  const auto dataset = rgbdSequence();
  PlaybackOptions options;
  options.max_frames = 3;
  options.wait_for_subscriber = std::chrono::milliseconds(200);
  DatasetPlayer player(*dataset, participantOptions("player"), options);
  const auto started = Clock::now();
  const PlaybackSummary summary = player.run();
  EXPECT_GE(Clock::now() - started, std::chrono::milliseconds(200));
  EXPECT_FALSE(summary.subscriber_matched);
  EXPECT_EQ(summary.frames_published, 3u);
}

TEST(DatasetPlayer, PlaysStereoSequences) {
  const auto dataset = openDataset(testing::cachedSyntheticSequence("loop", 600, true, 1.0, 8));
  FrameSink sink;
  PlaybackOptions options;
  options.rate = 2.0;
  DatasetPlayer player(*dataset, participantOptions("player"), options);
  EXPECT_EQ(player.run().frames_published, 8u);
  ASSERT_TRUE(testing::eventually([&] { return sink.frameCount() >= 8; }, std::chrono::seconds(3)));
  EXPECT_EQ(sink.lastImageBytes(), 640u * 480u);
  ASSERT_TRUE(sink.calibration());
  EXPECT_EQ(sink.calibration()->kind(), msg::CAMERA_STEREO);
}

TEST(DatasetPlayer, RejectsUnusableOptions) {
  const auto dataset = rgbdSequence();
  PlaybackOptions past_end;
  past_end.first_frame = dataset->size();
  EXPECT_THROW(DatasetPlayer(*dataset, participantOptions("player"), past_end), std::invalid_argument);
  PlaybackOptions negative_rate;
  negative_rate.rate = -1;
  EXPECT_THROW(DatasetPlayer(*dataset, participantOptions("player"), negative_rate), std::invalid_argument);
  PlaybackOptions one_frame_loop;
  one_frame_loop.loop = true;
  one_frame_loop.max_frames = 1;
  EXPECT_THROW(DatasetPlayer(*dataset, participantOptions("player"), one_frame_loop), std::invalid_argument);
}

TEST(DatasetPlayer, LeavesNoSharedMemoryFilesBehind) {
  const auto dataset = rgbdSequence();
  std::set<std::filesystem::path> mapped;
  {
    FrameSink sink;
    PlaybackOptions options;
    options.max_frames = 3;
    DatasetPlayer player(*dataset, participantOptions("player"), options);
    player.run();
    ASSERT_TRUE(testing::eventually([&] { return sink.frameCount() >= 3; }, std::chrono::seconds(3)));
    mapped = testing::sharedMemoryFilesMappedHere();
  }
  EXPECT_FALSE(mapped.empty());  // the participants did use shared memory (discovery at least)
  for (const auto& file : mapped)
    EXPECT_FALSE(std::filesystem::exists(file)) << file << " outlived its participant";
}

}  // namespace
}  // namespace modslam::dds
