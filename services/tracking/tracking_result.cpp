#include "services/tracking/tracking_result.hpp"

namespace modslam {

const char* trackingStateName(TrackingState state) {
  switch (state) {
    case TrackingState::kNotInitialised:
      return "NOT_INITIALISED";
    case TrackingState::kOk:
      return "OK";
    case TrackingState::kLost:
      return "LOST";
    case TrackingState::kRelocalised:
      return "RELOCALISED";
  }
  return "UNKNOWN";
}

}  // namespace modslam
