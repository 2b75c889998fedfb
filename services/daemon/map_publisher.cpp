#include "services/daemon/map_publisher.hpp"

#include <stdexcept>

#include "modslam_idl/slamPubSubTypes.h"
#include "services/dds/slam_messages.hpp"

namespace modslam {

namespace {
std::uint32_t checkedChunkSize(std::uint32_t points_per_chunk) {
  if (points_per_chunk == 0) throw std::invalid_argument("points_per_chunk must be positive");
  return points_per_chunk;
}
}  // namespace

MapPublisher::MapPublisher(dds::Participant& participant, std::uint32_t points_per_chunk,
                           PublicationFailures& failures)
    : points_per_chunk_(checkedChunkSize(points_per_chunk)),
      failures_(failures),
      keyframe_writer_(participant.createWriter<msg::KeyframePubSubType>(dds::topics::kKeyframes)),
      map_writer_(participant.createWriter<msg::MapPointChunkPubSubType>(dds::topics::kMapPoints)),
      trajectory_writer_(
          participant.createWriter<msg::KeyframeTrajectoryPubSubType>(dds::topics::kTrajectory)) {}

void MapPublisher::startFrom(std::shared_ptr<const Versioned<KeyframeMap>> map) {
  published_ = std::move(map);
}

void MapPublisher::publishChanges(const SlamSystem& pipeline) {
  const auto current = pipeline.map();
  if (!replaced_ && current->version == published_->version) return;
  replaced_ = false;
  dds::MapUpdate update = dds::mapUpdate(
      published_->value, *current, points_per_chunk_,
      [&](const SE3& T_world_tracked) { return pipeline.toCalibratedCamera(T_world_tracked); });
  for (msg::Keyframe& keyframe : update.keyframes)
    failures_.write(keyframe_writer_, keyframe, "a keyframe");
  for (const std::uint64_t id : update.removed_keyframes) {
    msg::Keyframe key;
    key.id(id);
    failures_.dispose(keyframe_writer_, key, "a keyframe disposal");
  }
  for (msg::MapPointChunk& chunk : update.chunks)
    failures_.write(map_writer_, chunk, "a map-point chunk");
  for (const std::uint32_t chunk : update.emptied_chunks) {
    msg::MapPointChunk key;
    key.chunk(chunk);
    failures_.dispose(map_writer_, key, "a map-point chunk disposal");
  }
  if (update.trajectory) failures_.write(trajectory_writer_, *update.trajectory, "the keyframe trajectory");
  published_ = current;
}

std::vector<eprosima::fastdds::dds::DataWriter*> MapPublisher::writers() const {
  return {keyframe_writer_, map_writer_, trajectory_writer_};
}

}  // namespace modslam
