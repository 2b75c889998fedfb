#include "services/pipeline/rtabmap_pipeline.hpp"

#include "core/composition/descriptor_contract.hpp"
#include "core/logging/log.hpp"
#include "core/timing/stopwatch.hpp"

namespace modslam {

RtabmapPipeline::Settings RtabmapPipeline::configure(Composition& composition,
                                                     const PipelineOverrides& overrides) {
  Settings s;
  Parameters p = composition.settings("odometry");
  const auto positive = [](const int& v) { return v > 0; };
  const auto policy = [&](const std::string& key, OverflowPolicy fallback) {
    try {
      return parseOverflowPolicy(p.get<std::string>(key, overflowPolicyName(fallback)));
    } catch (const std::invalid_argument& e) {
      throw ConfigError(p.keyPath(key) + ": " + e.what());
    }
  };
  s.input_capacity = p.get<int>("input_queue", int(s.input_capacity), positive, "positive");
  s.input_policy = policy("input_overflow", s.input_policy);
  s.result_capacity = p.get<int>("result_queue", int(s.result_capacity), positive, "positive");
  s.location_capacity = p.get<int>("location_queue", int(s.location_capacity), positive, "positive");
  s.odometry = OdometrySettings::fromParameters(p);
  p.finish();
  Parameters memory = composition.settings("memory");
  s.memory_priority = memory.get<std::string>(
      "thread_priority", s.memory_priority,
      [](const std::string& v) { return v == "idle" || v == "low" || v == "normal"; }, "idle, low or normal");
  memory.finish();
  if (overrides.input_policy) s.input_policy = *overrides.input_policy;
  if (overrides.result_policy) s.result_policy = *overrides.result_policy;
  return s;
}

RtabmapPipeline::RtabmapPipeline(Composition& composition, const ComponentRegistry& registry,
                                 const CameraCalibration& calibration, const PipelineOverrides& overrides)
    : RtabmapPipeline(composition, registry, calibration, overrides, configure(composition, overrides)) {}

RtabmapPipeline::RtabmapPipeline(Composition& composition, const ComponentRegistry& registry,
                                 const CameraCalibration& calibration, const PipelineOverrides& overrides,
                                 const Settings& settings)
    : sequential_(overrides.sequential),
      memory_priority_(settings.memory_priority),
      input_(settings.input_capacity, settings.input_policy),
      results_(settings.result_capacity, settings.result_policy),
      locations_(settings.location_capacity, OverflowPolicy::kBlock) {
  OdometrySlots odometry_slots = OdometrySlots::fromComposition(composition, registry, calibration);
  const SlotConfig extractor = composition.slot(kFeaturesSection, "extractor");
  const DescriptorKind descriptors =
      producedDescriptors(extractor.path, extractor.component, *odometry_slots.features.extractor);
  FrameFeatures geometry(odometry_slots.features, calibration);
  memory_ = std::make_unique<MemoryGroup>(
      MemorySlots::fromComposition(composition, registry, descriptors, overrides.long_term_memory_file),
      geometry.camera(), geometry.bf());
  odometry_ = std::make_unique<OdometryGroup>(std::move(odometry_slots), settings.odometry, calibration,
                                              memory_->mapCorrection(), locations_, location_ids_,
                                              overrides.external_odometry);
}

RtabmapPipeline::~RtabmapPipeline() {
  stop();
}

void RtabmapPipeline::start() {
  if (started_) return;
  started_ = true;
  if (sequential_) return;
  // The memory thread becomes the only writer of working and long-term memory and of the map correction.
  memory_thread_ = std::thread([this] {
    lowerThisThreadsPriority(memory_priority_, "memory");
    memoryLoop();
  });
  odometry_thread_ = std::thread([this] { odometryLoop(); });
}

bool RtabmapPipeline::submit(TracedFrame frame) {
  if (!admission_.admit(stampOf(frame.frame))) return false;
  if (sequential_) {
    process(std::move(frame));
    return true;
  }
  return input_.push(std::move(frame));
}

void RtabmapPipeline::process(TracedFrame frame) {
  const double cpu_start = threadCpuMs();
  TrackingResult result = odometry_->process(std::move(frame));
  odometry_cpu_ms_.fetch_add(threadCpuMs() - cpu_start, std::memory_order_relaxed);
  if (result.pose_valid)
    ++tracked_;
  else if (result.state == TrackingState::kLost)
    ++lost_;
  if (result.input_rejected) admission_.reject(RejectReason::kBadFrame, result.reason);
  if (result.keyframe) ++locations_made_;
  if (sequential_)
    while (auto candidate = locations_.tryPop())
      iterate(*candidate);
  result.trace.stamp(Stage::kPosePublished);
  results_.push(std::move(result));
}

void RtabmapPipeline::iterate(const LocationCandidate& candidate) {
  const double cpu_start = threadCpuMs();
  try {
    memory_->process(candidate);
  } catch (const std::exception& e) {
    // A component's failure costs this location's iteration, not the service.
    const auto failures = ++memory_failures_;
    log::get("memory")->error("memory iteration for location {} failed ({} so far): {}",
                              candidate.location->sample.id.value, failures, e.what());
  }
  memory_cpu_ms_.fetch_add(threadCpuMs() - cpu_start, std::memory_order_relaxed);
}

void RtabmapPipeline::odometryLoop() {
  input_.consumeUntilClosed([this](TracedFrame frame) { process(std::move(frame)); });
}

void RtabmapPipeline::memoryLoop() {
  locations_.consumeUntilClosed([this](const LocationCandidate& candidate) { iterate(candidate); });
}

void RtabmapPipeline::stop() {
  if (!started_ || stopping_.exchange(true)) return;
  input_.close();
  if (odometry_thread_.joinable()) odometry_thread_.join();
  // Every location odometry made is processed before the memory thread ends.
  locations_.close();
  if (memory_thread_.joinable()) memory_thread_.join();
  if (sequential_)
    while (auto candidate = locations_.tryPop())
      iterate(*candidate);
}

PipelineCounters RtabmapPipeline::counters() const {
  PipelineCounters c;
  c.input = input_.counters();
  c.results = results_.counters();
  c.keyframes = locations_.counters();
  c.rejected = admission_.rejected();
  c.tracked = tracked_.load();
  c.lost = lost_.load();
  c.keyframes_inserted = locations_made_.load();
  c.mapping_failures = memory_failures_.load();
  c.loops_closed = memory_->loopsClosed();
  c.tracking_cpu_s = odometry_cpu_ms_.load() / 1000;
  c.mapping_cpu_s = memory_cpu_ms_.load() / 1000;
  c.memory = memory_->totals();
  return c;
}

}  // namespace modslam
