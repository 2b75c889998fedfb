#include "services/dds/dds_participant.hpp"

#include <time.h>

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>

namespace modslam::dds {

namespace {

// 640x480 RGB-D is 1.5 MB per frame; the default 512 KiB segment drops them (toolchain.md). 16 MiB holds
// several frames in flight per reader; 4 MiB messages avoid fragmenting a frame.
constexpr std::uint32_t kShmSegmentBytes = 16u << 20;
constexpr std::uint32_t kShmMaxMessageBytes = 4u << 20;
constexpr std::uint32_t kUdpBufferBytes = 4u << 20;  // the kernel's rmem_max on the target machines

fdds::DomainParticipantQos defaultParticipantQos(const std::string& name) {
  fdds::DomainParticipantQos qos = fdds::PARTICIPANT_QOS_DEFAULT;
  qos.name(name);
  auto shm = std::make_shared<eprosima::fastdds::rtps::SharedMemTransportDescriptor>();
  shm->segment_size(kShmSegmentBytes);
  shm->max_message_size(kShmMaxMessageBytes);
  auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
  udp->sendBufferSize = kUdpBufferBytes;
  udp->receiveBufferSize = kUdpBufferBytes;
  qos.transport().use_builtin_transports = false;
  qos.transport().user_transports = {shm, udp};
  return qos;
}

// One sample per instance and no cap on instances: Fast DDS's default resource limits allow 10 instances per
// writer and reader, which would cap the map at 10 keyframes and 10 point chunks.
void unlimitedInstances(fdds::ResourceLimitsQosPolicy& limits) {
  // 0, not LENGTH_UNLIMITED: Fast DDS 2.9 creates a writer with -1 but then refuses every write to it.
  limits.max_instances = 0;
  limits.max_samples = 0;
  limits.max_samples_per_instance = 1;
}

// Reliability, durability, history and limits of a topic kind; writers and readers of a kind must agree.
template <class Qos>
Qos withKind(Qos qos, TopicKind kind) {
  switch (kind) {
    case TopicKind::kSensorStream:
      qos.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
      qos.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
      qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
      qos.history().depth = 2;
      break;
    case TopicKind::kLatched:
    case TopicKind::kKeyedState:
      qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
      qos.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
      qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
      qos.history().depth = 1;
      unlimitedInstances(qos.resource_limits());
      break;
    case TopicKind::kEventStream:
      qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
      qos.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
      qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
      qos.history().depth = 100;
      break;
  }
  return qos;
}

}  // namespace

fdds::DataWriterQos writerQos(TopicKind kind) {
  fdds::DataWriterQos qos = fdds::DATAWRITER_QOS_DEFAULT;
  // Camera frames go out on the writer's own thread: a hand-over to Fast DDS's sender thread costs a
  // millisecond of latency per 1.5 MB frame. Everything else is sent from Fast DDS's thread, so the SLAM
  // threads that publish never wait on the network.
  qos.publish_mode().kind =
      kind == TopicKind::kSensorStream ? fdds::SYNCHRONOUS_PUBLISH_MODE : fdds::ASYNCHRONOUS_PUBLISH_MODE;
  return withKind(qos, kind);
}

fdds::DataReaderQos readerQos(TopicKind kind) {
  return withKind(fdds::DATAREADER_QOS_DEFAULT, kind);
}

Participant::Participant(const ParticipantOptions& options) : domain_(options.domain) {
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  if (options.profile_file) {
    if (factory->load_XML_profiles_file(options.profile_file->string()) !=
        eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
      throw DdsError("cannot load DDS profiles from " + options.profile_file->string());
    participant_ = factory->create_participant_with_profile(options.domain, options.profile);
    if (!participant_)
      throw DdsError("cannot create a participant from profile '" + options.profile + "' of " +
                     options.profile_file->string());
  } else {
    participant_ = factory->create_participant(options.domain, defaultParticipantQos(options.name));
    if (!participant_)
      throw DdsError("cannot create a DDS participant on domain " + std::to_string(options.domain));
  }
  publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (!publisher_ || !subscriber_) {
    participant_->delete_contained_entities();
    factory->delete_participant(participant_);
    throw DdsError("cannot create a DDS publisher/subscriber");
  }
}

Participant::~Participant() {
  participant_->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
}

std::int64_t monotonicNanoseconds() {
  timespec now{};
  clock_gettime(CLOCK_MONOTONIC, &now);
  return std::int64_t(now.tv_sec) * 1'000'000'000 + now.tv_nsec;
}

}  // namespace modslam::dds
