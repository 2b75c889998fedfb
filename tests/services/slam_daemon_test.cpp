// modslamd's service in one process, on a DDS domain of its own: a camera participant publishes a
// synthetic RGB-D clip (calibration after a first, early frame), an observer participant reads poses,
// status and the map. Every good frame's pose must arrive; a frame before the calibration, a mis-sized,
// a wrong-encoding, an out-of-order and a stereo frame must be counted on the status topic while the run
// goes on; a restarted camera (new participant, stamps from the start again) and a writer whose stamps
// jump back for good must be tracked again; a late map subscriber must receive every keyframe; stop()
// must be clean and leave no shared memory behind.
#include "services/daemon/slam_daemon.hpp"

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <fstream>
#include <functional>
#include <limits>
#include <mutex>
#include <set>
#include <type_traits>
#include <unistd.h>

#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "modslam_idl/sensorsPubSubTypes.h"
#include "modslam_idl/slamPubSubTypes.h"
#include "services/datasets/dataset.hpp"
#include "services/dds/command_client.hpp"
#include "services/dds/common_messages.hpp"
#include "services/dds/sensor_messages.hpp"
#include "services/maps/map_file.hpp"
#include "services/synthetic/drifting_odometry.hpp"
#include "tests/support/synthetic_sequences.hpp"

namespace modslam {
namespace {

using namespace std::chrono_literals;
namespace fdds = eprosima::fastdds::dds;

constexpr std::size_t kFrames = 60;
constexpr auto kPoseTimeout = 5s;
constexpr auto kStatusTimeout = 5s;

// Private to this test process, so parallel test runs never see each other's samples.
int testDomain() {
  return 100 + static_cast<int>(::getpid() % 100);
}

dds::ParticipantOptions participantOptions(const std::string& name) {
  dds::ParticipantOptions options;
  options.domain = testDomain();
  options.name = name;
  return options;
}

// The /dev/shm files this process has mapped: its participants' segments, port queues and their
// semaphores. Other processes on the machine create and remove their own at any time, so only these are
// checked for being left behind.
std::set<std::string> sharedMemoryMappedHere() {
  std::set<std::string> names;
  std::ifstream maps("/proc/self/maps");
  for (std::string line; std::getline(maps, line);) {
    const auto at = line.find("/dev/shm/");
    if (at == std::string::npos) continue;
    std::string name = line.substr(at + std::string("/dev/shm/").size());
    if (const auto deleted = name.find(" (deleted)"); deleted != std::string::npos) name.resize(deleted);
    names.insert(name);
  }
  return names;
}

// Keeps every sample of one topic; its listener is detached before the collector goes away (the reader
// itself goes with the participant).
template <class Message, class PubSubType>
class Collector : public fdds::DataReaderListener {
 public:
  Collector(dds::Participant& participant, const dds::TopicSpec& spec) {
    reader_ = participant.createReader<PubSubType>(spec, this);
  }
  ~Collector() override { reader_->set_listener(nullptr, fdds::StatusMask::none()); }

  bool waitForWriter() {
    for (auto deadline = SteadyClock::now() + 5s; SteadyClock::now() < deadline;
         std::this_thread::sleep_for(10ms)) {
      fdds::SubscriptionMatchedStatus matched;
      reader_->get_subscription_matched_status(matched);
      if (matched.current_count > 0) return true;
    }
    return false;
  }

  void on_data_available(fdds::DataReader* reader) override {
    Message message;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&message, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      std::lock_guard lock(mutex_);
      samples_.push_back(message);
      arrived_.notify_all();
    }
  }

  // Waits until `done(samples)` holds; false on timeout.
  bool waitFor(const std::function<bool(const std::vector<Message>&)>& done,
               std::chrono::milliseconds timeout) {
    std::unique_lock lock(mutex_);
    return arrived_.wait_for(lock, timeout, [&] { return done(samples_); });
  }
  std::vector<Message> samples() {
    std::lock_guard lock(mutex_);
    return samples_;
  }

 private:
  fdds::DataReader* reader_ = nullptr;
  std::mutex mutex_;
  std::condition_variable arrived_;
  std::vector<Message> samples_;
};

using PoseCollector = Collector<msg::PoseEstimate, msg::PoseEstimatePubSubType>;
using StatusCollector = Collector<msg::Status, msg::StatusPubSubType>;
using KeyframeCollector = Collector<msg::Keyframe, msg::KeyframePubSubType>;
using ChunkCollector = Collector<msg::MapPointChunk, msg::MapPointChunkPubSubType>;
using OdometryCollector = Collector<msg::Odometry, msg::OdometryPubSubType>;

std::uint64_t rejectedCount(const msg::Status& status, const std::string& reason) {
  for (const auto& entry : status.rejected())
    if (entry.name() == reason) return entry.count();
  return 0;
}

std::uint64_t queuePushed(const msg::Status& status, const std::string& queue) {
  for (const auto& entry : status.queues())
    if (entry.name() == queue) return entry.pushed();
  return 0;
}

// The camera side: a participant with the input writers, as a driver or modslam_play has.
struct Camera {
  Camera() : participant(participantOptions("test_camera")) {
    calibration = participant.createWriter<msg::CameraCalibrationPubSubType>(dds::topics::kCalibration);
    rgbd = participant.createWriter<msg::RgbdFramePubSubType>(dds::topics::kRgbdFrames);
    stereo = participant.createWriter<msg::StereoFramePubSubType>(dds::topics::kStereoFrames);
  }
  // The daemon's frame readers have matched the writers.
  bool waitForDaemon() {
    for (auto deadline = SteadyClock::now() + 5s; SteadyClock::now() < deadline;
         std::this_thread::sleep_for(10ms)) {
      fdds::PublicationMatchedStatus rgbd_status, stereo_status;
      rgbd->get_publication_matched_status(rgbd_status);
      stereo->get_publication_matched_status(stereo_status);
      if (rgbd_status.current_count > 0 && stereo_status.current_count > 0) return true;
    }
    return false;
  }
  void publish(msg::RgbdFrame message) {
    message.publish_time_ns(dds::monotonicNanoseconds());
    ASSERT_TRUE(rgbd->write(&message));
  }

  dds::Participant participant;
  fdds::DataWriter* calibration = nullptr;
  fdds::DataWriter* rgbd = nullptr;
  fdds::DataWriter* stereo = nullptr;
};

// A daemon on this test's domain with one of bringup/config's files, status every 200 ms, started.
std::unique_ptr<SlamDaemon> startedDaemon(const std::string& config,
                                          const std::function<void(DaemonOptions&)>& adjust = {}) {
  DaemonOptions options;
  options.config = std::string(MODSLAM_SOURCE_DIR) + "/bringup/config/" + config;
  options.participant.domain = testDomain();
  options.status_period = 200ms;
  if (adjust) adjust(options);
  auto daemon = std::make_unique<SlamDaemon>(options, builtinComponents());
  daemon->start();
  return daemon;
}

// Frames are best effort: publishes `frame` again, up to 20 times 500 ms apart (the first may go before the
// calibration), until `arrived` holds for what `collector` has.
template <class Message, class PubSubType>
bool publishUntil(Camera& camera, const msg::RgbdFrame& frame, Collector<Message, PubSubType>& collector,
                  const std::type_identity_t<std::function<bool(const std::vector<Message>&)>>& arrived) {
  for (int attempt = 0; attempt < 20; ++attempt) {
    camera.publish(frame);
    if (collector.waitFor(arrived, 500ms)) return true;
  }
  return false;
}

bool hasPose(const std::vector<msg::PoseEstimate>& poses, std::uint64_t frame_number,
             std::size_t occurrence) {
  std::size_t seen = 0;
  for (const auto& pose : poses)
    seen += pose.frame_number() == frame_number;
  return seen >= occurrence;
}

TEST(SlamDaemon, TracksALiveStreamCountsBadFramesSurvivesARestartAndStopsCleanly) {
  const auto dataset = openDataset(testing::cachedSyntheticSequence("loop", 600, false, 1.0, int(kFrames)));
  ASSERT_EQ(dataset->size(), kFrames);
  const auto& camera_model = std::get<RgbdCamera>(dataset->calibration());
  std::vector<msg::RgbdFrame> frames;
  for (std::size_t i = 0; i < kFrames; ++i)
    frames.push_back(
        dds::encodeRgbdFrame(std::get<RgbdFrame>(dataset->load(i)), camera_model.depth_scale, "synthetic"));

  DaemonOptions options;
  options.config = std::string(MODSLAM_SOURCE_DIR) + "/bringup/config/synthetic_rgbd.yaml";
  options.participant.domain = testDomain();
  options.status_period = 200ms;
  options.points_per_chunk = 64;  // many chunk instances: more than Fast DDS's default 10 per topic
  auto daemon = std::make_unique<SlamDaemon>(options, builtinComponents());
  daemon->start();

  auto observer = std::make_unique<dds::Participant>(participantOptions("test_observer"));
  auto poses = std::make_unique<PoseCollector>(*observer, dds::topics::kPose);
  auto status = std::make_unique<StatusCollector>(*observer, dds::topics::kStatus);
  const auto latest_status = [&](const std::function<bool(const msg::Status&)>& condition) {
    return status->waitFor([&](const auto& all) { return !all.empty() && condition(all.back()); },
                           kStatusTimeout);
  };

  auto camera = std::make_unique<Camera>();
  ASSERT_TRUE(camera->waitForDaemon());

  ASSERT_TRUE(poses->waitForWriter());
  ASSERT_TRUE(status->waitForWriter());

  // A frame before any calibration is counted, not tracked. Frames are best effort, so the first may go
  // before the daemon's reader has matched this writer: repeat until one is counted.
  bool counted = false;
  for (int attempt = 0; attempt < 50 && !counted; ++attempt) {
    camera->publish(frames[0]);
    counted = status->waitFor(
        [](const auto& all) { return !all.empty() && rejectedCount(all.back(), "missing_calibration") >= 1; },
        100ms);
  }
  ASSERT_TRUE(counted);
  EXPECT_FALSE(status->samples().back().calibrated());

  msg::CameraCalibration calibration = dds::encodeCalibration(dataset->calibration(), "synthetic");
  ASSERT_TRUE(camera->calibration->write(&calibration));
  ASSERT_TRUE(latest_status([](const msg::Status& s) { return s.calibrated(); }));

  msg::RgbdFrame mis_sized = frames[0];
  mis_sized.width(mis_sized.width() / 2);
  mis_sized.height(mis_sized.height() / 2);
  mis_sized.color().resize(mis_sized.color().size() / 4);
  mis_sized.depth().resize(mis_sized.depth().size() / 4);
  msg::RgbdFrame wrong_encoding = frames[0];
  wrong_encoding.color_encoding(static_cast<msg::ColorEncoding>(7));
  msg::RgbdFrame out_of_order = frames[10];
  msg::StereoFrame stereo_pair;
  stereo_pair.width(mis_sized.width());
  stereo_pair.height(mis_sized.height());

  const auto run_start = SteadyClock::now();
  std::vector<double> sensor_to_pose_ms;
  for (std::size_t i = 0; i < kFrames; ++i) {
    camera->publish(frames[i]);
    ASSERT_TRUE(poses->waitFor([&](const auto& all) { return hasPose(all, i, 1); }, kPoseTimeout))
        << "no pose for frame " << i;
    if (i == 20) camera->publish(mis_sized);
    if (i == 30) camera->publish(wrong_encoding);
    if (i == 40) {
      out_of_order.frame_number(1000);  // stamped as frame 10
      camera->publish(out_of_order);
    }
    if (i == 45) {
      ASSERT_TRUE(camera->stereo->write(&stereo_pair));
    }
  }
  const double run_seconds = std::chrono::duration<double>(SteadyClock::now() - run_start).count();
  std::size_t valid = 0;
  for (const auto& pose : poses->samples()) {
    valid += pose.pose_valid();
    EXPECT_GT(pose.trace().received_ns(), 0);
    EXPECT_GE(pose.trace().pose_published_ns(), pose.trace().received_ns());
    if (pose.trace().published_by_sensor_ns() > 0)
      sensor_to_pose_ms.push_back(
          double(pose.trace().pose_published_ns() - pose.trace().published_by_sensor_ns()) * 1e-6);
  }
  EXPECT_EQ(poses->samples().size(), kFrames) << "the bad frames produced no pose";
  EXPECT_GE(valid, kFrames - 5);
  ASSERT_TRUE(latest_status([](const msg::Status& s) {
    // The status that counts every good frame's result and every bad frame.
    return queuePushed(s, "results") >= kFrames && rejectedCount(s, "size_mismatch") >= 1 &&
           rejectedCount(s, "unknown_encoding") >= 1 && rejectedCount(s, "out_of_order_stamp") >= 1 &&
           rejectedCount(s, "wrong_camera_kind") >= 1;
  }));
  const msg::Status after_run = status->samples().back();
  EXPECT_GE(rejectedCount(after_run, "missing_calibration"), 1u);
  EXPECT_GE(after_run.frames_tracked(), kFrames - 5);
  EXPECT_GE(after_run.frames_received(), kFrames + 5);  // one or more before the calibration, 4 bad ones
  EXPECT_GT(after_run.map_keyframes(), 0u);
  EXPECT_GT(after_run.map_points(), 0u);

  // The camera restarts: a new participant whose stamps start from the beginning again.
  camera.reset();
  camera = std::make_unique<Camera>();
  ASSERT_TRUE(camera->waitForDaemon());
  ASSERT_TRUE(camera->calibration->write(&calibration));  // the same calibration again: not a change
  // Matching completes on the writer's side first; a best-effort frame sent before the daemon's reader
  // knows the new writer is lost, so the first frame is repeated until it is tracked (repeats after that
  // are duplicate stamps, rejected).
  bool restarted = false;
  for (int attempt = 0; attempt < 20 && !restarted; ++attempt) {
    camera->publish(frames[0]);
    restarted = poses->waitFor([&](const auto& all) { return hasPose(all, 0, 2); }, 250ms);
  }
  ASSERT_TRUE(restarted) << "no pose for the restarted camera's first frame";
  constexpr std::size_t kReplayed = 10;
  for (std::size_t i = 1; i < kReplayed; ++i) {
    camera->publish(frames[i]);
    ASSERT_TRUE(poses->waitFor([&](const auto& all) { return hasPose(all, i, 2); }, kPoseTimeout))
        << "no pose for frame " << i << " after the camera restarted";
  }
  EXPECT_EQ(daemon->counters().stream_restarts, 1u);

  // The same writer goes back in time without restarting (a camera whose clock was reset): after 30
  // frames stamped behind (the daemon's threshold, a second at 30 Hz) its stream starts again.
  for (std::size_t i = 50; i < kFrames; ++i) {
    camera->publish(frames[i]);
    ASSERT_TRUE(poses->waitFor([&](const auto& all) { return hasPose(all, i, 2); }, kPoseTimeout));
  }
  constexpr std::size_t kBehind = 40;
  for (std::size_t i = 0; i <= kBehind; ++i) {
    camera->publish(frames[i]);
    std::this_thread::sleep_for(5ms);  // paced like a camera, so the receive queue drops none
  }
  EXPECT_TRUE(poses->waitFor([&](const auto& all) { return hasPose(all, kBehind, 2); }, kPoseTimeout))
      << "the stream stayed wedged behind its last stamp";
  EXPECT_EQ(daemon->counters().stream_restarts, 2u);

  // A late subscriber receives the whole current map (keyed, transient-local).
  const std::size_t results = poses->samples().size();  // the status that has counted all of them
  ASSERT_TRUE(latest_status([&](const msg::Status& s) { return queuePushed(s, "results") >= results; }));
  const msg::Status final_status = status->samples().back();
  EXPECT_EQ(rejectedCount(final_status, "calibration_changed"), 0u);
  EXPECT_GE(rejectedCount(final_status, "out_of_order_stamp"), 1u + 30u);
  auto keyframes = std::make_unique<KeyframeCollector>(*observer, dds::topics::kKeyframes);
  auto chunks = std::make_unique<ChunkCollector>(*observer, dds::topics::kMapPoints);
  EXPECT_TRUE(
      keyframes->waitFor([&](const auto& all) { return all.size() >= final_status.map_keyframes(); }, 5s));
  EXPECT_TRUE(chunks->waitFor(
      [&](const auto& all) {
        std::size_t points = 0;
        for (const auto& chunk : all)
          points += chunk.points().size();
        return points >= final_status.map_points();
      },
      5s));
  EXPECT_GT(chunks->samples().size(), 10u);

  const std::set<std::string> shared_memory = sharedMemoryMappedHere();
  EXPECT_FALSE(shared_memory.empty()) << "the default transports include shared memory";
  const auto stop_start = SteadyClock::now();
  daemon->stop();
  const double stop_seconds = std::chrono::duration<double>(SteadyClock::now() - stop_start).count();
  EXPECT_LT(stop_seconds, 5.0);
  daemon.reset();
  camera.reset();
  keyframes.reset();
  chunks.reset();
  poses.reset();
  status.reset();
  observer.reset();

  std::vector<std::string> left_behind;
  for (const auto& name : shared_memory)
    for (const std::string& file : {name, name + "_el"})  // Fast DDS keeps a lock file next to each
      if (std::filesystem::exists(std::filesystem::path("/dev/shm") / file)) left_behind.push_back(file);
  EXPECT_TRUE(left_behind.empty()) << left_behind.size() << " shared-memory files left, e.g. "
                                   << left_behind.front();

  std::sort(sensor_to_pose_ms.begin(), sensor_to_pose_ms.end());
  if (!sensor_to_pose_ms.empty())
    std::printf(
        "[ figures  ] %zu frames in %.1f s; frame published -> pose written median %.1f ms, max %.1f ms; "
        "stop %.2f s\n",
        kFrames, run_seconds, sensor_to_pose_ms[sensor_to_pose_ms.size() / 2], sensor_to_pose_ms.back(),
        stop_seconds);
}

// The RTAB-Map-style composition through the same daemon: every frame's pose on modslam/pose and its
// odometry on modslam/odometry, with the same stamp; before any loop the map correction is the identity,
// so the two poses agree, and the odometry carries the frame-to-map odometry's covariance (from the second
// frame on).
TEST(SlamDaemon, TheRtabmapCompositionPublishesOdometryBesideEveryPose) {
  constexpr std::size_t kOdometryFrames = 30;
  const auto dataset = openDataset(testing::cachedSyntheticSequence("loop", 600, false, 1.0, int(kFrames)));
  const auto& camera_model = std::get<RgbdCamera>(dataset->calibration());
  auto daemon = startedDaemon("synthetic_rgbd_rtabmap.yaml");
  auto observer = std::make_unique<dds::Participant>(participantOptions("test_observer"));
  auto poses = std::make_unique<PoseCollector>(*observer, dds::topics::kPose);
  auto odometry = std::make_unique<OdometryCollector>(*observer, dds::topics::kOdometry);
  auto camera = std::make_unique<Camera>();
  ASSERT_TRUE(camera->waitForDaemon());
  ASSERT_TRUE(poses->waitForWriter());
  ASSERT_TRUE(odometry->waitForWriter());
  msg::CameraCalibration calibration = dds::encodeCalibration(dataset->calibration(), "synthetic");
  ASSERT_TRUE(camera->calibration->write(&calibration));

  for (std::size_t i = 0; i < kOdometryFrames; ++i) {
    const msg::RgbdFrame frame =
        dds::encodeRgbdFrame(std::get<RgbdFrame>(dataset->load(i)), camera_model.depth_scale, "synthetic");
    ASSERT_TRUE(publishUntil(*camera, frame, *poses,
                             [&](const std::vector<msg::PoseEstimate>& all) {
                               return std::any_of(all.begin(), all.end(), [&](const msg::PoseEstimate& p) {
                                 return p.frame_number() == frame.frame_number() && p.pose_valid();
                               });
                             }))
        << "no pose for frame " << i;
  }
  // Odometry is best effort too, but written right after each pose on the same process: wait for the last.
  const double last_stamp =
      poses->samples().back().stamp().sec() + poses->samples().back().stamp().nanosec() * 1e-9;
  EXPECT_TRUE(odometry->waitFor(
      [&](const auto& all) {
        return !all.empty() &&
               all.back().stamp().sec() + all.back().stamp().nanosec() * 1e-9 >= last_stamp - 1e-9;
      },
      kPoseTimeout));
  std::size_t matched = 0;
  for (const msg::Odometry& o : odometry->samples()) {
    EXPECT_EQ(o.frame_id(), "odom");
    // The first frame starts the odometry frame: its pose is set, not estimated, and has no covariance.
    EXPECT_EQ(o.pose().covariance_known(), dds::toSeconds(o.stamp()) > 0) << dds::toSeconds(o.stamp());
    for (const msg::PoseEstimate& p : poses->samples()) {
      if (p.stamp().sec() != o.stamp().sec() || p.stamp().nanosec() != o.stamp().nanosec()) continue;
      ++matched;
      const SE3 T_map = dds::fromMessage(p.pose().pose()), T_odom = dds::fromMessage(o.pose().pose());
      EXPECT_LT((T_map.translation() - T_odom.translation()).norm(), 1e-9) << "frame " << p.frame_number();
      EXPECT_LT(T_map.rotation().angularDistance(T_odom.rotation()), 1e-9);
    }
  }
  // Best effort over shared memory on one host loses nothing in practice; allow a few for a loaded machine.
  EXPECT_GE(matched, kOdometryFrames - 3);
  daemon->stop();
  daemon.reset();
}

// An external odometry on modslam/external_odometry drives the RTAB-Map-style composition's
// external_odometry estimator: every frame's odometry (and, before any loop, its pose) is the source's pose
// at the frame's stamp, and a malformed odometry sample is counted by reason while the run goes on.
TEST(SlamDaemon, AnExternalOdometryTopicDrivesTheExternalOdometryEstimator) {
  constexpr std::size_t kOdometryFrames = 20;
  const auto dataset = openDataset(testing::cachedSyntheticSequence("loop", 600, false, 1.0, int(kFrames)));
  const auto& camera_model = std::get<RgbdCamera>(dataset->calibration());
  // A source of its own odometry frame: the camera's motion with a drift, from identity.
  const std::vector<OdometryMeasurement> source =
      synthetic::simulateDriftingOdometry(dataset->groundTruth(), synthetic::OdometryDrift{});
  auto daemon = startedDaemon("synthetic_rgbd_rtabmap_external_odometry.yaml");
  auto observer = std::make_unique<dds::Participant>(participantOptions("test_observer"));
  auto odometry = std::make_unique<OdometryCollector>(*observer, dds::topics::kOdometry);
  auto status = std::make_unique<StatusCollector>(*observer, dds::topics::kStatus);
  auto camera = std::make_unique<Camera>();
  fdds::DataWriter* wheels =
      camera->participant.createWriter<msg::OdometryPubSubType>(dds::topics::kExternalOdometry);
  ASSERT_TRUE(camera->waitForDaemon());
  ASSERT_TRUE(odometry->waitForWriter());
  ASSERT_TRUE(status->waitForWriter());
  for (auto deadline = SteadyClock::now() + 5s; SteadyClock::now() < deadline;
       std::this_thread::sleep_for(10ms)) {
    fdds::PublicationMatchedStatus matched;
    wheels->get_publication_matched_status(matched);
    if (matched.current_count > 0) break;
  }
  msg::CameraCalibration calibration = dds::encodeCalibration(dataset->calibration(), "synthetic");
  ASSERT_TRUE(camera->calibration->write(&calibration));
  msg::Odometry garbage = dds::encodeOdometryMeasurement(source[0], "wheels");
  garbage.pose().pose().translation().x(std::numeric_limits<double>::quiet_NaN());
  ASSERT_TRUE(wheels->write(&garbage));
  // The source runs ahead of the camera by a frame, as a 100 Hz wheel odometry would.
  std::size_t sent = 0;
  const auto sendOdometryUpTo = [&](std::size_t frame) {
    for (; sent <= std::min(frame + 1, source.size() - 1); ++sent) {
      msg::Odometry message = dds::encodeOdometryMeasurement(source[sent], "wheels");
      ASSERT_TRUE(wheels->write(&message));
    }
  };
  for (std::size_t i = 0; i < kOdometryFrames; ++i) {
    sendOdometryUpTo(i);
    const msg::RgbdFrame frame =
        dds::encodeRgbdFrame(std::get<RgbdFrame>(dataset->load(i)), camera_model.depth_scale, "synthetic");
    ASSERT_TRUE(publishUntil(*camera, frame, *odometry,
                             [&](const std::vector<msg::Odometry>& all) {
                               return std::any_of(all.begin(), all.end(), [&](const msg::Odometry& o) {
                                 return std::abs(dds::toSeconds(o.stamp()) - source[i].stamp) < 1e-6;
                               });
                             }))
        << "no odometry for frame " << i;
  }
  for (const msg::Odometry& o : odometry->samples()) {
    const double stamp = dds::toSeconds(o.stamp());
    const auto k = static_cast<std::size_t>(std::lround(stamp * 30.0));
    ASSERT_LT(k, source.size());
    // A lost sample is bridged by interpolating its neighbours: within a tenth of a millimetre here.
    EXPECT_LT((dds::fromMessage(o.pose().pose()).inverse() * source[k].T_odom_camera.pose).log().norm(), 1e-4)
        << "frame at " << stamp;
    // The source's first measurement sets its frame and states no covariance; every later one does.
    EXPECT_EQ(o.pose().covariance_known(), k > 0) << "frame at " << stamp;
  }
  EXPECT_TRUE(status->waitFor(
      [](const auto& all) { return !all.empty() && rejectedCount(all.back(), "bad_odometry") >= 1; },
      kStatusTimeout))
      << "the malformed odometry sample was not counted";
  // The memory group's figures are on the status topic too: one iteration per location so far.
  EXPECT_TRUE(status->waitFor(
      [](const auto& all) {
        return !all.empty() && all.back().memory_valid() && all.back().memory().iterations() >= 1 &&
               all.back().memory().working_memory() >= 1 && all.back().memory().vocabulary_words() > 0;
      },
      kStatusTimeout))
      << "no memory figures on the status topic";
  daemon->stop();
  daemon.reset();
}

// Issue 17: every service command gets a reply within 1 s (save: once the file is complete), an unknown or
// malformed one an error reply after which the daemon goes on; save, mode, reset and load do what they say
// on the live map.
TEST(SlamDaemon, EveryServiceCommandIsAnsweredAndMalformedOnesAreRefused) {
  constexpr auto kReply = 1s;
  const auto dataset = openDataset(testing::cachedSyntheticSequence("loop", 600, false, 1.0, int(kFrames)));
  const auto& camera_model = std::get<RgbdCamera>(dataset->calibration());
  const auto directory =
      std::filesystem::temp_directory_path() / ("modslam_commands_" + std::to_string(::getpid()));
  std::filesystem::remove_all(directory);
  std::filesystem::create_directories(directory);
  const auto map_file = directory / "map.db";
  auto daemon = startedDaemon("synthetic_rgbd.yaml", [&](DaemonOptions& options) {
    options.save_map_file = map_file;
    options.autosave_period = 0ms;  // only the saves this test asks for
  });
  auto observer = std::make_unique<dds::Participant>(participantOptions("test_observer"));
  auto poses = std::make_unique<PoseCollector>(*observer, dds::topics::kPose);
  auto client = std::make_unique<dds::CommandClient>(*observer, "test_client");
  ASSERT_TRUE(client->waitForService(5s));
  const auto ask = [&](const std::string& name, const std::string& argument) {
    const auto reply = client->send(name, argument, kReply);
    EXPECT_TRUE(reply) << "no reply to '" << name << " " << argument << "' within 1 s";
    return reply.value_or(msg::CommandReply{});
  };
  const auto expectResult = [&](const std::string& name, const std::string& argument,
                                msg::CommandResult result) {
    const msg::CommandReply reply = ask(name, argument);
    EXPECT_EQ(reply.result(), result) << name << " " << argument << ": " << reply.message();
    EXPECT_EQ(reply.client(), "test_client");
    return reply.message();
  };
  // Before any calibration: status answers, what needs a map says why not.
  EXPECT_NE(expectResult("status", "", msg::CommandResult::COMMAND_OK).find("no calibration yet"),
            std::string::npos);
  EXPECT_NE(expectResult("reset", "", msg::CommandResult::COMMAND_UNAVAILABLE).find("calibration"),
            std::string::npos);
  // Malformed and unknown requests: refused with the reason, the daemon goes on.
  EXPECT_NE(expectResult("frobnicate", "", msg::CommandResult::COMMAND_BAD_REQUEST).find("unknown command"),
            std::string::npos);
  expectResult("mode", "sideways", msg::CommandResult::COMMAND_BAD_REQUEST);
  expectResult("load", "", msg::CommandResult::COMMAND_BAD_REQUEST);
  expectResult("status", "extra", msg::CommandResult::COMMAND_BAD_REQUEST);
  expectResult("", "", msg::CommandResult::COMMAND_BAD_REQUEST);
  EXPECT_NE(expectResult("load", (directory / "missing.db").string(), msg::CommandResult::COMMAND_FAILED)
                .find("no such file"),
            std::string::npos);

  auto camera = std::make_unique<Camera>();
  ASSERT_TRUE(camera->waitForDaemon());
  ASSERT_TRUE(poses->waitForWriter());
  msg::CameraCalibration calibration = dds::encodeCalibration(dataset->calibration(), "synthetic");
  ASSERT_TRUE(camera->calibration->write(&calibration));
  const auto track = [&](std::size_t first, std::size_t count) {
    std::optional<msg::PoseEstimate> last;
    const std::size_t seen = poses->samples().size();
    for (std::size_t i = first; i < first + count; ++i) {
      const msg::RgbdFrame frame =
          dds::encodeRgbdFrame(std::get<RgbdFrame>(dataset->load(i)), camera_model.depth_scale, "synthetic");
      // Only poses published since this call: a frame played again has its earlier pose too.
      EXPECT_TRUE(publishUntil(*camera, frame, *poses,
                               [&](const std::vector<msg::PoseEstimate>& all) {
                                 return std::any_of(
                                     all.begin() + std::min(all.size(), seen), all.end(),
                                     [&](const msg::PoseEstimate& p) {
                                       if (p.frame_number() != frame.frame_number() || !p.pose_valid())
                                         return false;
                                       last = p;
                                       return true;
                                     });
                               }))
          << "no pose for frame " << i;
    }
    return last;
  };
  track(0, 30);
  const std::string mapping_status = expectResult("status", "", msg::CommandResult::COMMAND_OK);
  EXPECT_NE(mapping_status.find("mode mapping"), std::string::npos) << mapping_status;

  // save: the reply comes once the file is complete, so it loads at once.
  EXPECT_NE(expectResult("save", "", msg::CommandResult::COMMAND_OK).find("saved " + map_file.string()),
            std::string::npos);
  const SavedMap saved = loadMap(map_file);
  ASSERT_GE(saved.map.keyframes.size(), 2u);
  const auto other = directory / "other.db";
  expectResult("save", other.string(), msg::CommandResult::COMMAND_OK);
  EXPECT_EQ(loadMap(other).map.keyframes.size(), saved.map.keyframes.size());
  expectResult("save", (directory / "no_such_dir" / "x.db").string(), msg::CommandResult::COMMAND_FAILED);

  // mode localization: frames are tracked, the map gains nothing.
  expectResult("mode", "localization", msg::CommandResult::COMMAND_OK);
  const std::size_t keyframes_before = daemon->currentMapKeyframes();
  track(30, 15);
  EXPECT_EQ(daemon->currentMapKeyframes(), keyframes_before);
  EXPECT_NE(expectResult("status", "", msg::CommandResult::COMMAND_OK).find("mode localization"),
            std::string::npos);
  expectResult("mode", "mapping", msg::CommandResult::COMMAND_OK);

  // reset: an empty map; load: the saved one, relocalised in by the next frame.
  expectResult("reset", "", msg::CommandResult::COMMAND_OK);
  EXPECT_EQ(daemon->currentMapKeyframes(), 0u);
  const std::string loaded = expectResult("load", map_file.string(), msg::CommandResult::COMMAND_OK);
  EXPECT_NE(loaded.find(std::to_string(saved.map.keyframes.size()) + " keyframes"), std::string::npos)
      << loaded;
  EXPECT_EQ(daemon->currentMapKeyframes(), saved.map.keyframes.size());
  const auto relocalised = track(10, 1);
  ASSERT_TRUE(relocalised);
  EXPECT_EQ(relocalised->state(), msg::TrackingState::TRACKING_RELOCALISED) << relocalised->reason();

  client.reset();
  daemon->stop();
  EXPECT_GE(daemon->counters().frames_received, 46u);
  daemon.reset();
  std::filesystem::remove_all(directory);
}

}  // namespace
}  // namespace modslam
