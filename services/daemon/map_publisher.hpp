// Publishes the pipeline's map as it changes: the keyframes and map-point chunks that differ from the last
// published map version (and disposals of removed ones), and the keyframe trajectory after an optimisation.
// Owns the keyframe, map-point and trajectory writers. Publisher thread only.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "components/storage/keyframe_map.hpp"
#include "services/daemon/publication_failures.hpp"
#include "services/dds/dds_participant.hpp"
#include "services/pipeline/slam_system.hpp"

namespace modslam {

class MapPublisher {
 public:
  // Throws dds::DdsError if a writer cannot be created; throws std::invalid_argument unless
  // points_per_chunk > 0.
  MapPublisher(dds::Participant& participant, std::uint32_t points_per_chunk, PublicationFailures& failures);

  // The map a pipeline starts with, taken as published (subscribers learn of a map by its changes).
  void startFrom(std::shared_ptr<const Versioned<KeyframeMap>> map);
  // The next publishChanges() compares whatever map it finds with the published one, whatever their
  // versions: the pipeline was replaced (a map loaded, a reset), and version numbers start again.
  void pipelineReplaced() { replaced_ = true; }
  // Writes what changed in the pipeline's map since the last published version; needs startFrom() first.
  void publishChanges(const SlamSystem& pipeline);

  // Null before startFrom().
  const Versioned<KeyframeMap>* published() const { return published_.get(); }
  std::vector<eprosima::fastdds::dds::DataWriter*> writers() const;

 private:
  const std::uint32_t points_per_chunk_;
  PublicationFailures& failures_;
  eprosima::fastdds::dds::DataWriter* keyframe_writer_;
  eprosima::fastdds::dds::DataWriter* map_writer_;
  eprosima::fastdds::dds::DataWriter* trajectory_writer_;
  std::shared_ptr<const Versioned<KeyframeMap>> published_;
  bool replaced_ = false;
};

}  // namespace modslam
