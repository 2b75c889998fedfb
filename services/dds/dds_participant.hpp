// One Fast DDS participant per process and the topics modslam uses, each with the QoS a deployment wants.
// Every modslam process (modslamd, modslam_play, modslam_record, modslam_echo) goes through this, so
// writers and readers of one topic always agree on its name, type and QoS. docs/topics.md documents them.
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

namespace modslam::dds {

namespace fdds = eprosima::fastdds::dds;

// How a topic's samples behave; the QoS follows from it (see topicQos in the .cpp for the exact policies).
enum class TopicKind {
  kSensorStream,  // camera frames: best effort, keep last 2, volatile; a late frame is worth nothing
  kLatched,       // calibration, status, trajectory: reliable, transient-local, keep last 1 per instance
  kEventStream,   // poses: reliable, volatile, keep last 100 (a slow reader loses nothing short of that)
  kKeyedState,    // keyframes, map-point chunks: reliable, transient-local, keep last 1 per key, so a
                  // subscriber that joins late receives the current state of every instance
};

struct TopicSpec {
  const char* name;
  TopicKind kind;
};

namespace topics {
inline constexpr TopicSpec kRgbdFrames{"modslam/rgbd_frames", TopicKind::kSensorStream};
inline constexpr TopicSpec kStereoFrames{"modslam/stereo_frames", TopicKind::kSensorStream};
inline constexpr TopicSpec kCalibration{"modslam/camera_calibration", TopicKind::kLatched};
inline constexpr TopicSpec kOdometry{"modslam/odometry", TopicKind::kSensorStream};
// The input beside the camera: an external odometry source's poses (the same Odometry message).
inline constexpr TopicSpec kExternalOdometry{"modslam/external_odometry", TopicKind::kSensorStream};
inline constexpr TopicSpec kPose{"modslam/pose", TopicKind::kEventStream};
inline constexpr TopicSpec kKeyframes{"modslam/keyframes", TopicKind::kKeyedState};
inline constexpr TopicSpec kMapPoints{"modslam/map_points", TopicKind::kKeyedState};
inline constexpr TopicSpec kTrajectory{"modslam/keyframe_trajectory", TopicKind::kLatched};
inline constexpr TopicSpec kStatus{"modslam/status", TopicKind::kLatched};
inline constexpr TopicSpec kStageTimings{"modslam/stage_timings", TopicKind::kLatched};
// Service commands: request and reply (reliable, volatile: a command is acted on once, by whoever is there).
inline constexpr TopicSpec kCommands{"modslam/commands", TopicKind::kEventStream};
inline constexpr TopicSpec kCommandReplies{"modslam/command_replies", TopicKind::kEventStream};
}  // namespace topics

fdds::DataWriterQos writerQos(TopicKind kind);
fdds::DataReaderQos readerQos(TopicKind kind);

struct ParticipantOptions {
  int domain = 0;
  std::string name = "modslam";
  // A Fast DDS XML file (bringup/dds/profiles.xml is the shipped one) and the participant profile in it.
  // Without a file the participant uses shared memory sized for camera frames plus UDPv4, which is
  // what profiles.xml's default profile says too.
  std::optional<std::filesystem::path> profile_file;
  std::string profile = "modslam_shm";
};

class DdsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Owns the participant, one publisher, one subscriber and the topics; deletes them all on destruction
// (which also removes this process's shared-memory segments).
class Participant {
 public:
  explicit Participant(const ParticipantOptions& options);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  // PubSubType is a fastddsgen `...PubSubType`. Writers and readers stay owned by the participant.
  template <class PubSubType>
  fdds::DataWriter* createWriter(const TopicSpec& spec, fdds::DataWriterListener* listener = nullptr) {
    fdds::DataWriter* writer =
        publisher_->create_datawriter(topic<PubSubType>(spec), writerQos(spec.kind), listener);
    if (!writer) throw DdsError(std::string("cannot create a writer for ") + spec.name);
    return writer;
  }
  template <class PubSubType>
  fdds::DataReader* createReader(const TopicSpec& spec, fdds::DataReaderListener* listener = nullptr) {
    fdds::DataReader* reader = subscriber_->create_datareader(
        topic<PubSubType>(spec), readerQos(spec.kind), listener,
        listener ? fdds::StatusMask::data_available() << fdds::StatusMask::subscription_matched()
                 : fdds::StatusMask::none());
    if (!reader) throw DdsError(std::string("cannot create a reader for ") + spec.name);
    return reader;
  }

  int domain() const { return domain_; }

 private:
  template <class PubSubType>
  fdds::Topic* topic(const TopicSpec& spec) {
    if (auto it = topics_.find(spec.name); it != topics_.end()) return it->second;
    fdds::TypeSupport type(new PubSubType());
    if (type.register_type(participant_) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
      throw DdsError(std::string("cannot register type ") + type.get_type_name());
    fdds::Topic* t = participant_->create_topic(spec.name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    if (!t) throw DdsError(std::string("cannot create topic ") + spec.name);
    topics_.emplace(spec.name, t);
    return t;
  }

  int domain_;
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Publisher* publisher_ = nullptr;
  fdds::Subscriber* subscriber_ = nullptr;
  std::map<std::string, fdds::Topic*> topics_;
};

// Host monotonic clock in nanoseconds (CLOCK_MONOTONIC): the clock of every latency field on the wire.
std::int64_t monotonicNanoseconds();

}  // namespace modslam::dds
