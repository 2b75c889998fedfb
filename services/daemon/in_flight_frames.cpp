#include "services/daemon/in_flight_frames.hpp"

namespace modslam {

void InFlightFrames::record(std::uint64_t sequence, double stamp, const dds::InputStamps& stamps) {
  entries_.push({sequence, stamp, stamps});
}

dds::InputStamps InFlightFrames::take(std::uint64_t sequence, double stamp) {
  while (const auto entry = entries_.tryPop())
    if (entry->sequence == sequence && entry->stamp == stamp) return entry->stamps;
  return {};
}

}  // namespace modslam
