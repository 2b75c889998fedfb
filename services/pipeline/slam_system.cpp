#include "services/pipeline/slam_system.hpp"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <sched.h>
#include <sys/resource.h>
#include <unistd.h>

#include "core/logging/log.hpp"
#include "services/pipeline/rtabmap_pipeline.hpp"
#include "services/pipeline/slam_pipeline.hpp"

namespace modslam {

// Linux schedules each thread on its own (sched_setscheduler and setpriority on the thread id); neither
// lowering needs privileges, and failing is harmless, so it is only logged.
void lowerThisThreadsPriority(const std::string& priority, const char* thread) {
  int failed = 0;
  if (priority == "idle") {
    const sched_param param{};
    failed = ::sched_setscheduler(0, SCHED_IDLE, &param);
  } else if (priority == "low") {
    failed = ::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), 10);
  }
  if (failed != 0)
    log::get("pipeline")
        ->warn("could not give the {} thread priority '{}': {}", thread, priority, std::strerror(errno));
}

const char* rejectReasonName(RejectReason reason) {
  switch (reason) {
    case RejectReason::kInvalidStamp:
      return "invalid_stamp";
    case RejectReason::kDuplicateStamp:
      return "duplicate_stamp";
    case RejectReason::kOutOfOrderStamp:
      return "out_of_order_stamp";
    case RejectReason::kBadFrame:
      return "bad_frame";
    case RejectReason::kCount:
      break;
  }
  return "unknown";
}

bool InputAdmission::admit(double stamp) {
  if (!std::isfinite(stamp)) {
    reject(RejectReason::kInvalidStamp, "stamp is not finite");
    return false;
  }
  if (last_stamp_ && stamp <= *last_stamp_) {
    reject(stamp == *last_stamp_ ? RejectReason::kDuplicateStamp : RejectReason::kOutOfOrderStamp,
           "stamp " + std::to_string(stamp) + " after " + std::to_string(*last_stamp_));
    return false;
  }
  last_stamp_ = stamp;
  return true;
}

void InputAdmission::reject(RejectReason reason, const std::string& detail) {
  const std::uint64_t count = ++rejected_[static_cast<std::size_t>(reason)];
  // The first few of each reason, then every 100th, so a flood of bad input cannot flood the log.
  if (count <= 3 || count % 100 == 0)
    log::get("pipeline")->warn("rejected input ({}, {} so far): {}", rejectReasonName(reason), count, detail);
}

std::map<std::string, std::uint64_t> InputAdmission::rejected() const {
  std::map<std::string, std::uint64_t> counts;
  for (std::size_t r = 0; r < rejected_.size(); ++r)
    counts[rejectReasonName(static_cast<RejectReason>(r))] = rejected_[r].load();
  return counts;
}

bool SlamSystem::submit(SensorFrame frame) {
  TracedFrame traced{std::move(frame), {}};
  traced.trace.stamp(Stage::kReceived);
  return submit(std::move(traced));
}

std::unique_ptr<SlamSystem> makeSlamSystem(Composition& composition, const ComponentRegistry& registry,
                                           const CameraCalibration& calibration,
                                           const PipelineOverrides& overrides) {
  // A composition file that names none is the first one this project had.
  if (composition.name() == "orbslam2" || composition.name().empty())
    return std::make_unique<SlamPipeline>(composition, registry, calibration, overrides);
  if (composition.name() == "rtabmap") {
    // Its long-term memory is a database of its own; the map file does not hold it yet.
    if (overrides.map || overrides.localization)
      throw ConfigError(
          "the rtabmap composition does not load map files or localise only yet (its long-term memory "
          "database keeps the locations it transferred); use the orbslam2 composition");
    return std::make_unique<RtabmapPipeline>(composition, registry, calibration, overrides);
  }
  throw ConfigError("unknown composition '" + composition.name() + "' (orbslam2 or rtabmap)");
}

}  // namespace modslam
