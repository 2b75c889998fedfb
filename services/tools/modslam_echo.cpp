// modslam_echo: prints the samples of one modslam topic readably, one line per sample (status and stage
// timings as a block), for watching a running modslamd or checking what a camera publishes.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <spdlog/fmt/fmt.h>

#include "modslam_idl/sensorsPubSubTypes.h"
#include "modslam_idl/slamPubSubTypes.h"
#include "services/dds/common_messages.hpp"
#include "services/dds/dds_participant.hpp"
#include "services/dds/pose_recorder.hpp"
#include "services/dds/termination_signals.hpp"
#include "services/tools/participant_options.hpp"

// Inside namespace modslam: Fast DDS declares a global namespace `dds` too, which would make `dds::`
// ambiguous under a using-directive.
namespace modslam {
namespace fdds = eprosima::fastdds::dds;

namespace {

struct EchoLimits {
  std::size_t count = 0;                 // 0 = no limit
  std::chrono::milliseconds timeout{0};  // 0 = none
};

std::string stampText(const msg::Time& stamp) {
  return fmt::format("{:.6f}", dds::toSeconds(stamp));
}

std::string transformText(const msg::Transform& t) {
  return fmt::format("t [{:.4f} {:.4f} {:.4f}] q [{:.4f} {:.4f} {:.4f} {:.4f}]", t.translation().x(),
                     t.translation().y(), t.translation().z(), t.rotation().x(), t.rotation().y(),
                     t.rotation().z(), t.rotation().w());
}

// Milliseconds since a publisher's monotonic stamp; empty when it left the stamp 0.
std::string ageText(std::int64_t published_ns, std::int64_t received_ns) {
  if (published_ns <= 0) return "";
  return fmt::format("  latency {:.2f} ms", double(received_ns - published_ns) / 1e6);
}

std::string formatPose(const msg::PoseEstimate& m, std::int64_t received_ns) {
  std::string line = fmt::format("pose frame {} stamp {} {}", m.frame_number(), stampText(m.stamp()),
                                 dds::trackingStateName(m.state()));
  line += m.pose_valid() ? "  " + transformText(m.pose().pose()) : "  (no pose)";
  line += fmt::format("  features {} inliers {}", m.features(), m.inliers());
  if (m.is_keyframe()) line += fmt::format("  keyframe {}", m.keyframe_id());
  line += fmt::format("  map v{}", m.map_version());
  line += ageText(m.trace().published_by_sensor_ns(), received_ns);
  if (!m.reason().empty()) line += "  reason: " + m.reason();
  return line;
}

std::string formatStatus(const msg::Status& m, std::int64_t) {
  std::string block = fmt::format(
      "status at {} (up {:.1f} s): {}, {}calibrated\n"
      "  frames received {} tracked {} lost {}, keyframes inserted {}, input {:.1f} fps, tracking {:.1f} "
      "fps\n"
      "  map v{}: {} keyframes, {} points; {} loops closed, {} refused; maps started {}, merged {}; "
      "failures: "
      "mapping {}, loop closing {}\n"
      "  mode {}, map file {} ({} saves, {} failed); commands {} ok, {} refused\n",
      stampText(m.stamp()), m.uptime_s(), dds::trackingStateName(m.state()), m.calibrated() ? "" : "not ",
      m.frames_received(), m.frames_tracked(), m.frames_lost(), m.keyframes_inserted(), m.input_fps(),
      m.tracking_fps(), m.map_version(), m.map_keyframes(), m.map_points(), m.loops_closed(),
      m.loops_refused(), m.maps_started(), m.maps_merged(), m.mapping_failures(), m.loop_closing_failures(),
      m.localization() ? "localization" : "mapping", m.map_file().empty() ? "none" : m.map_file(),
      m.map_saves(), m.map_save_failures(), m.commands_handled(), m.commands_refused());
  for (const auto& q : m.queues())
    block += fmt::format("  queue {}: depth {}/{} high water {} pushed {} dropped {}\n", q.name(), q.depth(),
                         q.capacity(), q.high_water(), q.pushed(), q.dropped());
  block += "  rejected:";
  if (m.rejected().empty()) block += " none";
  for (const auto& r : m.rejected())
    block += fmt::format(" {} {}", r.name(), r.count());
  if (m.memory_valid()) {
    const msg::MemoryStatus& memory = m.memory();
    block += fmt::format(
        "\n  memory: {} iterations (last {:.1f} ms), working memory {}, long-term memory {}, vocabulary {} "
        "words; {} transferred, {} retrieved, {} merged, {} loops with a retrieved location",
        memory.iterations(), memory.last_iteration_ms(), memory.working_memory(), memory.long_term_memory(),
        memory.vocabulary_words(), memory.transferred(), memory.retrieved(), memory.merged(),
        memory.loops_closed_with_retrieved());
  }
  if (!m.last_reason().empty()) block += "\n  last reason: " + m.last_reason();
  return block;
}

std::string formatKeyframe(const msg::Keyframe& m, std::int64_t) {
  return fmt::format("keyframe {} stamp {} {}  landmarks {} parent {} map v{}", m.id(), stampText(m.stamp()),
                     transformText(m.pose()), m.landmarks(), m.parent(), m.map_version());
}

std::string formatMapChunk(const msg::MapPointChunk& m, std::int64_t) {
  return fmt::format("map_points chunk {} map v{}: {} points (ids {}..{})", m.chunk(), m.map_version(),
                     m.points().size(), std::uint64_t(m.chunk()) * m.points_per_chunk(),
                     (std::uint64_t(m.chunk()) + 1) * m.points_per_chunk() - 1);
}

std::string formatStageTimings(const msg::StageTimings& m, std::int64_t) {
  std::string block =
      fmt::format("stage timings at {} over {} frames (ms)      p50      p90      p99      max",
                  stampText(m.stamp()), m.window_frames());
  for (const auto& s : m.stages())
    block += fmt::format("\n  {:<20} n {:<6} {:8.2f} {:8.2f} {:8.2f} {:8.2f}", s.stage(), s.count(),
                         s.p50_ms(), s.p90_ms(), s.p99_ms(), s.max_ms());
  return block;
}

std::string formatTrajectory(const msg::KeyframeTrajectory& m, std::int64_t) {
  std::string line =
      fmt::format("keyframe trajectory map v{}: {} keyframes", m.map_version(), m.keyframes().size());
  if (!m.keyframes().empty())
    line += fmt::format(", stamps {} .. {}", stampText(m.keyframes().front().stamp()),
                        stampText(m.keyframes().back().stamp()));
  return line;
}

std::string intrinsicsText(const msg::Intrinsics& in) {
  return fmt::format("{}x{} fx {:.2f} fy {:.2f} cx {:.2f} cy {:.2f} k1 {:.4f}", in.width(), in.height(),
                     in.fx(), in.fy(), in.cx(), in.cy(), in.distortion()[0]);
}

std::string formatCalibration(const msg::CameraCalibration& m, std::int64_t) {
  if (m.kind() == msg::CAMERA_RGBD)
    return fmt::format("calibration \"{}\" rgbd {} depth_scale {} baseline {:.4f} m", m.camera_id(),
                       intrinsicsText(m.left()), m.depth_scale(), m.baseline());
  return fmt::format("calibration \"{}\" stereo{} left {} right {} T_left_right {}", m.camera_id(),
                     m.rectified() ? " (rectified)" : "", intrinsicsText(m.left()), intrinsicsText(m.right()),
                     transformText(m.T_left_right()));
}

const char* colorEncodingName(msg::ColorEncoding encoding) {
  switch (encoding) {
    case msg::COLOR_BGR8:
      return "bgr8";
    case msg::COLOR_RGB8:
      return "rgb8";
    case msg::COLOR_MONO8:
      return "mono8";
  }
  return "unknown";
}

std::string formatRgbdFrame(const msg::RgbdFrame& m, std::int64_t received_ns) {
  return fmt::format("rgbd frame {} stamp {} \"{}\" {}x{} {} + {} (scale {}), {} + {} bytes{}",
                     m.frame_number(), stampText(m.stamp()), m.camera_id(), m.width(), m.height(),
                     colorEncodingName(m.color_encoding()),
                     m.depth_encoding() == msg::DEPTH_16UC1 ? "16uc1" : "32fc1", m.depth_scale(),
                     m.color().size(), m.depth().size(), ageText(m.publish_time_ns(), received_ns));
}

std::string formatStereoFrame(const msg::StereoFrame& m, std::int64_t received_ns) {
  return fmt::format("stereo frame {} stamp {} \"{}\" {}x{}, {} + {} bytes{}", m.frame_number(),
                     stampText(m.stamp()), m.camera_id(), m.width(), m.height(), m.left().size(),
                     m.right().size(), ageText(m.publish_time_ns(), received_ns));
}

// Prints samples until the limits say stop or a signal arrives; false when --count was asked for and
// fewer samples came before the timeout.
template <class PubSubType, class Message>
bool echo(dds::Participant& participant, const dds::TopicSpec& spec,
          std::string (*format)(const Message&, std::int64_t), const EchoLimits& limits) {
  fdds::DataReader* reader = participant.createReader<PubSubType>(spec);
  const auto deadline = std::chrono::steady_clock::now() + limits.timeout;
  std::size_t printed = 0;
  Message message;
  fdds::SampleInfo info;
  while (limits.count == 0 || printed < limits.count) {
    if (limits.timeout.count() > 0 && std::chrono::steady_clock::now() >= deadline) break;
    if (dds::waitForTerminationSignal(std::chrono::milliseconds(0))) return true;
    if (!reader->wait_for_unread_message(eprosima::fastrtps::Duration_t(0, 50'000'000))) continue;
    while ((limits.count == 0 || printed < limits.count) &&
           reader->take_next_sample(&message, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (info.instance_state == fdds::NOT_ALIVE_DISPOSED_INSTANCE_STATE) {
        std::printf("%s: an instance was disposed\n", spec.name);
      } else if (info.valid_data) {
        std::printf("%s\n", format(message, dds::monotonicNanoseconds()).c_str());
        ++printed;
      }
      std::fflush(stdout);
    }
  }
  return limits.count == 0 || printed >= limits.count;
}

struct EchoTopic {
  const char* short_name;
  const dds::TopicSpec& spec;
  std::function<bool(dds::Participant&, const EchoLimits&)> run;
};

template <class PubSubType, class Message>
EchoTopic echoTopic(const char* short_name, const dds::TopicSpec& spec,
                    std::string (*format)(const Message&, std::int64_t)) {
  return {short_name, spec, [&spec, format](dds::Participant& participant, const EchoLimits& limits) {
            return echo<PubSubType, Message>(participant, spec, format, limits);
          }};
}

}  // namespace

int echoMain(int argc, char** argv) {
  namespace topics = dds::topics;
  const std::vector<EchoTopic> echoes = {
      echoTopic<msg::StatusPubSubType>("status", topics::kStatus, formatStatus),
      echoTopic<msg::PoseEstimatePubSubType>("pose", topics::kPose, formatPose),
      echoTopic<msg::KeyframePubSubType>("keyframes", topics::kKeyframes, formatKeyframe),
      echoTopic<msg::MapPointChunkPubSubType>("map_points", topics::kMapPoints, formatMapChunk),
      echoTopic<msg::StageTimingsPubSubType>("stage_timings", topics::kStageTimings, formatStageTimings),
      echoTopic<msg::KeyframeTrajectoryPubSubType>("trajectory", topics::kTrajectory, formatTrajectory),
      echoTopic<msg::CameraCalibrationPubSubType>("calibration", topics::kCalibration, formatCalibration),
      echoTopic<msg::RgbdFramePubSubType>("rgbd_frames", topics::kRgbdFrames, formatRgbdFrame),
      echoTopic<msg::StereoFramePubSubType>("stereo_frames", topics::kStereoFrames, formatStereoFrame),
  };
  std::vector<std::string> names;
  for (const auto& echo : echoes) {
    names.push_back(echo.short_name);
    names.push_back(echo.spec.name);
  }

  CLI::App app{"Print the samples of a modslam topic"};
  std::string topic_name;
  double timeout_s = 0;
  EchoLimits limits;
  dds::ParticipantOptions participant;
  participant.name = "modslam_echo";
  app.add_option("topic", topic_name, "topic: a short name or the full topic name")
      ->required()
      ->check(CLI::IsMember(names));
  app.add_option("--count", limits.count, "stop after this many samples (0 = no limit)");
  app.add_option("--timeout", timeout_s, "stop after this many seconds (0 = never)")
      ->check(CLI::Range(0.0, 1e6));
  dds::addParticipantOptions(app, participant);
  CLI11_PARSE(app, argc, argv);

  // Before any thread exists, so the signals reach only the polling in echo().
  dds::blockTerminationSignals();
  try {
    limits.timeout = std::chrono::milliseconds(std::llround(timeout_s * 1000));
    const auto chosen = std::find_if(echoes.begin(), echoes.end(), [&](const EchoTopic& echo) {
      return topic_name == echo.short_name || topic_name == echo.spec.name;
    });
    dds::Participant dds_participant(participant);
    if (!chosen->run(dds_participant, limits)) {
      std::fprintf(stderr, "modslam_echo: fewer than %zu samples of %s before the timeout\n", limits.count,
                   chosen->spec.name);
      return 1;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "modslam_echo: %s\n", e.what());
    return 1;
  }
  return 0;
}

}  // namespace modslam

int main(int argc, char** argv) {
  return modslam::echoMain(argc, argv);
}
