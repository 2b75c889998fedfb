// The pieces SlamDaemon is composed of, each alone: the receive path's order and lossless close, the
// decoding checks, the stream-restart rules, the in-flight table and the health counters.
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "services/daemon/daemon_health.hpp"
#include "services/daemon/frame_intake.hpp"
#include "services/daemon/in_flight_frames.hpp"
#include "services/daemon/stream_continuity.hpp"

namespace modslam {
namespace {

using namespace std::chrono_literals;

eprosima::fastdds::dds::InstanceHandle_t writerNumber(unsigned char n) {
  eprosima::fastdds::dds::InstanceHandle_t handle;
  handle.value[0] = n;
  handle.value[15] = 1;  // a handle with any byte set is defined
  return handle;
}

ReceivedFrame rgbdSample(std::uint64_t frame_number) {
  msg::RgbdFrame message;
  message.frame_number(frame_number);
  return {message, SteadyClock::now(), writerNumber(1)};
}

std::uint64_t frameNumber(const ReceivedFrame& frame) {
  return std::visit([](const auto& message) { return message.frame_number(); }, frame.message);
}

TEST(FrameIntake, HandsOutInPushOrderAndDropsTheOldestWhenFull) {
  FrameIntake intake(3);
  for (std::uint64_t n = 1; n <= 5; ++n)
    ASSERT_TRUE(intake.push(rgbdSample(n)));
  intake.close();
  std::vector<std::uint64_t> handed_out;
  while (const auto frame = intake.next())
    handed_out.push_back(frameNumber(*frame));
  EXPECT_EQ(handed_out, (std::vector<std::uint64_t>{3, 4, 5}));
  const QueueCounters counters = intake.counters();
  EXPECT_EQ(counters.pushed, 5u);
  EXPECT_EQ(counters.dropped, 2u);
  EXPECT_EQ(counters.capacity, 3u);
}

TEST(FrameIntake, RefusesAfterCloseAndKeepsWhatWasAccepted) {
  FrameIntake intake(4);
  ASSERT_TRUE(intake.push(rgbdSample(1)));
  intake.close();
  EXPECT_FALSE(intake.push(rgbdSample(2)));
  const auto first = intake.next();
  ASSERT_TRUE(first);
  EXPECT_EQ(frameNumber(*first), 1u);
  EXPECT_FALSE(intake.next());
}

TEST(FrameIntake, SamplesFromSeveralThreadsLeaveInTheOrderTheyWerePushed) {
  // Two producer threads take turns (a mutex hands the turn over), as two DDS receive threads delivering one
  // stream would; the consumer waits until all are queued, so only the intake's ordering is tested.
  FrameIntake intake(8);
  std::mutex turn;
  std::uint64_t next_number = 1;
  auto producer = [&] {
    for (int i = 0; i < 4; ++i) {
      std::lock_guard lock(turn);
      ASSERT_TRUE(intake.push(rgbdSample(next_number++)));
    }
  };
  std::thread a(producer), b(producer);
  a.join();
  b.join();
  intake.close();
  std::vector<std::uint64_t> handed_out;
  while (const auto frame = intake.next())
    handed_out.push_back(frameNumber(*frame));
  EXPECT_EQ(handed_out, (std::vector<std::uint64_t>{1, 2, 3, 4, 5, 6, 7, 8}));
}

TEST(FrameIntake, NextWaitsForASampleUntilClosed) {
  FrameIntake intake(4);
  std::thread producer([&] {
    std::this_thread::sleep_for(30ms);
    intake.push(rgbdSample(7));
    std::this_thread::sleep_for(30ms);
    intake.close();
  });
  const auto frame = intake.next();
  ASSERT_TRUE(frame);
  EXPECT_EQ(frameNumber(*frame), 7u);
  EXPECT_FALSE(intake.next());
  producer.join();
}

TEST(DecodeReceivedFrame, RejectsFramesBeforeACalibrationAndOfTheOtherCameraKind) {
  const ReceivedFrame frame = rgbdSample(12);
  const auto uncalibrated = decodeReceivedFrame(frame, std::nullopt);
  ASSERT_TRUE(std::holds_alternative<dds::MessageRejection>(uncalibrated));
  EXPECT_EQ(std::get<dds::MessageRejection>(uncalibrated).reason, "missing_calibration");
  EXPECT_NE(std::get<dds::MessageRejection>(uncalibrated).detail.find("frame 12"), std::string::npos);

  const auto stereo_camera = decodeReceivedFrame(frame, AcceptedCamera{true, {640, 480, 5000}});
  ASSERT_TRUE(std::holds_alternative<dds::MessageRejection>(stereo_camera));
  EXPECT_EQ(std::get<dds::MessageRejection>(stereo_camera).reason, "wrong_camera_kind");

  // The right kind goes to the decoder, whose reason (an empty image is the wrong size) is passed on with
  // the frame named.
  const auto rgbd_camera = decodeReceivedFrame(frame, AcceptedCamera{false, {640, 480, 5000}});
  ASSERT_TRUE(std::holds_alternative<dds::MessageRejection>(rgbd_camera));
  EXPECT_NE(std::get<dds::MessageRejection>(rgbd_camera).reason, "wrong_camera_kind");
  EXPECT_EQ(std::get<dds::MessageRejection>(rgbd_camera).detail.rfind("frame 12: ", 0), 0u);
}

TEST(StreamContinuity, TheFirstAndLaterFramesContinueTheStream) {
  StreamContinuity stream;
  const auto t0 = SteadyClock::now();
  EXPECT_FALSE(stream.restartReason(5.0, writerNumber(1), t0));
  EXPECT_FALSE(stream.accepted(5.0, writerNumber(1), t0));
  EXPECT_FALSE(stream.restartReason(5.1, writerNumber(1), t0 + 33ms));
  // A later frame from a second live publisher continues too (the pipeline orders by stamp).
  EXPECT_FALSE(stream.restartReason(5.2, writerNumber(2), t0 + 40ms));
  EXPECT_TRUE(stream.accepted(5.2, writerNumber(2), t0 + 40ms));  // another publisher than the last
}

TEST(StreamContinuity, AnEarlierFrameFromANewWriterRestartsOnlyOnceTheOldOneIsGone) {
  StreamContinuity stream;
  const auto t0 = SteadyClock::now();
  stream.accepted(10.0, writerNumber(1), t0);
  // The old writer is live (sent 100 ms ago): the new writer's earlier frame is a stray, not a restart.
  EXPECT_FALSE(stream.restartReason(1.0, writerNumber(2), t0 + 100ms));
  // Silent for longer than kSilenceBeforeNewStream: gone.
  const auto later = t0 + kSilenceBeforeNewStream + 1ms;
  const auto why = stream.restartReason(1.0, writerNumber(2), later);
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("new frame publisher"), std::string::npos);
  // Or unmatched by DDS, however recently it sent.
  EXPECT_FALSE(stream.restartReason(1.0, writerNumber(2), t0 + 100ms));
  stream.unmatched(writerNumber(2));  // another writer leaving changes nothing
  EXPECT_FALSE(stream.restartReason(1.0, writerNumber(2), t0 + 100ms));
  stream.unmatched(writerNumber(1));
  EXPECT_TRUE(stream.restartReason(1.0, writerNumber(2), t0 + 100ms));
  // The same writer stamped backwards is not "new", however long it was silent.
  EXPECT_FALSE(stream.restartReason(1.0, writerNumber(1), later));
}

TEST(StreamContinuity, TheSameWriterRestartsAfterEnoughConsecutiveBackwardFrames) {
  StreamContinuity stream;
  const auto t0 = SteadyClock::now();
  stream.accepted(100.0, writerNumber(1), t0);
  for (int i = 0; i < kBackwardFramesBeforeNewStream; ++i) {
    EXPECT_FALSE(stream.restartReason(1.0 + i, writerNumber(1), t0)) << "backward frame " << i;
    stream.rejected(1.0 + i);
  }
  const auto why = stream.restartReason(40.0, writerNumber(1), t0);
  ASSERT_TRUE(why);
  EXPECT_NE(why->find(std::to_string(kBackwardFramesBeforeNewStream) + " consecutive"), std::string::npos);
  // An accepted frame resets the count.
  stream.accepted(40.0, writerNumber(1), t0);
  stream.rejected(39.0);
  EXPECT_FALSE(stream.restartReason(39.5, writerNumber(1), t0));
}

TEST(StreamContinuity, AFrameAtTheLastStampDoesNotCountAsBackward) {
  StreamContinuity stream;
  const auto t0 = SteadyClock::now();
  stream.accepted(100.0, writerNumber(1), t0);
  for (int i = 0; i < 2 * kBackwardFramesBeforeNewStream; ++i)
    stream.rejected(100.0);  // a repeated frame: not earlier
  EXPECT_FALSE(stream.restartReason(50.0, writerNumber(1), t0));
}

TEST(InFlightFrames, ResultsTakeTheirFramesStampsSkippingFramesWithoutAResult) {
  InFlightFrames ordered(8);
  ordered.record(1, 0.1, {11, 12});
  ordered.record(2, 0.2, {21, 22});
  ordered.record(3, 0.3, {31, 32});
  EXPECT_EQ(ordered.take(1, 0.1).received_ns, 12);
  EXPECT_EQ(ordered.take(3, 0.3).received_ns, 32);  // frame 2 produced no result
  EXPECT_EQ(ordered.take(4, 0.4).received_ns, 0);   // never recorded
}

TEST(InFlightFrames, TheBoundDropsTheOldestEntries) {
  InFlightFrames in_flight(2);
  in_flight.record(1, 0.1, {11, 12});
  in_flight.record(2, 0.2, {21, 22});
  in_flight.record(3, 0.3, {31, 32});
  EXPECT_EQ(in_flight.take(1, 0.1).received_ns, 0);
  in_flight.record(2, 0.2, {21, 22});
  in_flight.record(3, 0.3, {31, 32});
  EXPECT_EQ(in_flight.take(2, 0.2).received_ns, 22);
}

TEST(DaemonHealthCounters, CountsByReasonAndKeepsTheLastReason) {
  DaemonHealthCounters health;
  health.countReceived();
  health.countReceived();
  health.countRejection("size_mismatch", "frame 3: 10x10, expected 640x480");
  health.countRejection("size_mismatch", "frame 4: 10x10, expected 640x480");
  health.countRejection("missing_calibration", "frame 5 arrived before any calibration");
  EXPECT_EQ(health.countStreamRestart(), 1u);
  EXPECT_EQ(health.countStreamRestart(), 2u);
  EXPECT_EQ(health.lastReason(), "missing_calibration: frame 5 arrived before any calibration");

  TrackingResult tracked;
  tracked.sequence = 6;
  tracked.state = TrackingState::kOk;
  health.countPublished(tracked);
  EXPECT_EQ(health.lastReason(), "missing_calibration: frame 5 arrived before any calibration");
  TrackingResult lost;
  lost.sequence = 7;
  lost.state = TrackingState::kLost;
  lost.reason = "too few matches";
  health.countPublished(lost);
  EXPECT_EQ(health.lastReason(), "frame 7: too few matches");

  const DaemonCounters counters = health.counters();
  EXPECT_EQ(counters.frames_received, 2u);
  EXPECT_EQ(counters.rejected.at("size_mismatch"), 2u);
  EXPECT_EQ(counters.rejected.at("missing_calibration"), 1u);
  EXPECT_EQ(counters.stream_restarts, 2u);
  EXPECT_EQ(counters.poses_published, 2u);
}

TEST(FrameRateMeter, RatesAreTheCountsSinceTheLastReportOverThePeriod) {
  FrameRateMeter meter;
  PipelineCounters counters;
  counters.input.pushed = 30;
  counters.results.pushed = 27;
  FrameRates rates = meter.update(counters, 1.0);
  EXPECT_DOUBLE_EQ(rates.input_fps, 30);
  EXPECT_DOUBLE_EQ(rates.tracking_fps, 27);
  counters.input.pushed = 45;
  counters.results.pushed = 47;
  rates = meter.update(counters, 0.5);
  EXPECT_DOUBLE_EQ(rates.input_fps, 30);
  EXPECT_DOUBLE_EQ(rates.tracking_fps, 40);
  counters.input.pushed = 50;
  rates = meter.update(counters, 0);  // no time passed: no rate, but the counts are taken
  EXPECT_DOUBLE_EQ(rates.input_fps, 0);
  rates = meter.update(counters, 1.0);
  EXPECT_DOUBLE_EQ(rates.input_fps, 0);
}

}  // namespace
}  // namespace modslam
