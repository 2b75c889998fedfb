#include "services/pipeline/slam_pipeline.hpp"

#include "core/composition/descriptor_contract.hpp"
#include "core/logging/log.hpp"
#include "core/timing/stopwatch.hpp"

namespace modslam {

namespace {
using namespace std::chrono_literals;

constexpr std::size_t kLoopQueueCapacity = 256;

// The descriptors of the tracking group's extractor, for the mapping and loop-closing groups' descriptor
// contract (from a throwaway instance: the tracking group builds its own later).
DescriptorKind extractorDescriptors(Composition& composition, const ComponentRegistry& registry) {
  const SlotConfig slot = composition.slot(kFeaturesSection, "extractor");
  return producedDescriptors(slot.path, slot.component,
                             *registry.create<FComponent<ImageFeatureInput>>(slot));
}

// Read (and so checked) even when the overrides leave loop closing out.
std::optional<LoopClosingSlots> loopClosingSlots(Composition& composition, const ComponentRegistry& registry,
                                                 const DescriptorKind& descriptors,
                                                 const PipelineOverrides& overrides) {
  auto slots = LoopClosingSlots::fromComposition(composition, registry, descriptors);
  if (overrides.without_loop_closing) slots.reset();
  return slots;
}

// Relocalisation reads what loop closing publishes, with a C3 lookup of its own: the two groups share no
// component.
PlaceRecognition placeRecognition(Composition& composition, const ComponentRegistry& registry,
                                  const std::optional<LoopClosingSlots>& loop_slots) {
  if (!loop_slots) return {};
  return {loop_slots->published,
          registry.create<KeyframeIndexLookup>(composition.slot("loop_closing", "database_query"))};
}
}  // namespace

SlamPipeline::Configuration SlamPipeline::configure(Composition& composition,
                                                    const PipelineOverrides& overrides,
                                                    const DescriptorKind& descriptors) {
  Parameters p = composition.settings("tracking");
  Configuration c;
  const auto positive = [](const int& v) { return v > 0; };
  const auto policy = [&](const std::string& key, OverflowPolicy fallback) {
    const auto name = p.get<std::string>(key, overflowPolicyName(fallback));
    try {
      return parseOverflowPolicy(name);
    } catch (const std::invalid_argument& e) {
      throw ConfigError(p.keyPath(key) + ": " + e.what());
    }
  };
  PipelineOptions& o = c.options;
  o.input_capacity = p.get<int>("input_queue", int(o.input_capacity), positive, "positive");
  o.input_policy = policy("input_overflow", o.input_policy);
  o.result_capacity = p.get<int>("result_queue", int(o.result_capacity), positive, "positive");
  o.keyframe_capacity = p.get<int>("keyframe_queue", int(o.keyframe_capacity), positive, "positive");
  c.tracking = TrackingSettings::fromParameters(p);
  p.finish();
  Parameters mapping = composition.settings("mapping");
  c.mapping = MappingSettings::fromParameters(mapping);
  mapping.finish();
  Parameters loop_closing = composition.settings("loop_closing");
  c.loop_closing = LoopClosingSettings::fromParameters(loop_closing);
  loop_closing.finish();
  if (overrides.input_policy) o.input_policy = *overrides.input_policy;
  if (overrides.result_policy) o.result_policy = *overrides.result_policy;
  c.sequential = overrides.sequential;
  c.descriptors = descriptors;
  if (composition.hasSlot("loop_closing", "vocabulary"))
    c.vocabulary_component = composition.slot("loop_closing", "vocabulary").component;
  c.map = overrides.map;
  c.localization = overrides.localization;
  return c;
}

SlamPipeline::SlamPipeline(Composition& composition, const ComponentRegistry& registry,
                           const CameraCalibration& calibration, const PipelineOverrides& overrides)
    : SlamPipeline(composition, registry, calibration, overrides,
                   extractorDescriptors(composition, registry)) {}

SlamPipeline::SlamPipeline(Composition& composition, const ComponentRegistry& registry,
                           const CameraCalibration& calibration, const PipelineOverrides& overrides,
                           const DescriptorKind& descriptors)
    : SlamPipeline(
          composition, registry, calibration, configure(composition, overrides, descriptors),
          MappingSlots::fromComposition(composition, registry, descriptors, overrides.insertion_only_mapping),
          loopClosingSlots(composition, registry, descriptors, overrides)) {}

SlamPipeline::SlamPipeline(Composition& composition, const ComponentRegistry& registry,
                           const CameraCalibration& calibration, const Configuration& c,
                           MappingSlots mapping_slots, std::optional<LoopClosingSlots> loop_slots)
    : sequential_(c.sequential),
      descriptors_(c.descriptors),
      vocabulary_component_(c.vocabulary_component),
      mapping_priority_(c.mapping.thread_priority),
      loop_closing_priority_(c.loop_closing.thread_priority),
      store_(mapping_slots.store),
      input_(c.options.input_capacity, c.options.input_policy),
      results_(c.options.result_capacity, c.options.result_policy),
      keyframes_(c.options.keyframe_capacity, OverflowPolicy::kBlock),
      loop_keyframes_(kLoopQueueCapacity, OverflowPolicy::kDropNewest),
      tracker_(std::make_unique<Tracker>(TrackingSlots::fromComposition(composition, registry, calibration),
                                         c.tracking, calibration, *store_, keyframes_, sample_ids_,
                                         landmark_ids_, mapping_busy_,
                                         placeRecognition(composition, registry, loop_slots))),
      mapper_(std::make_unique<LocalMapper>(
          std::move(mapping_slots), c.mapping,
          MappingCamera{tracker_->camera(), tracker_->bf(), tracker_->baseline()}, landmark_ids_)) {
  if (loop_slots)
    closer_ = std::make_unique<LoopCloser>(
        std::move(*loop_slots), c.loop_closing,
        MappingCamera{tracker_->camera(), tracker_->bf(), tracker_->baseline()}, store_,
        [this](MapChange correction) { keyframes_.push(std::move(correction)); });
  if (c.map) restore(*c.map, c);
  tracker_->setLocalization(c.localization);
}

void SlamPipeline::restore(const SavedMap& saved, const Configuration& c) {
  if (const std::string why = incompatibility(saved, "orbslam2", mapCamera(), c.descriptors); !why.empty())
    throw ConfigError("the map cannot be loaded: " + why);
  if (!saved.vocabulary_component.empty() && saved.vocabulary_component != c.vocabulary_component)
    throw ConfigError("the map cannot be loaded: its vocabulary is " + saved.vocabulary_component +
                      ", this composition's loop_closing.vocabulary is " +
                      (c.vocabulary_component.empty() ? std::string("none") : c.vocabulary_component));
  try {
    if (closer_) closer_->restore(saved);
  } catch (const std::runtime_error& e) {
    throw ConfigError(std::string("the map cannot be loaded: ") + e.what());
  }
  sample_ids_.continueFrom(saved.next_sample_id);
  landmark_ids_.continueFrom(saved.next_landmark_id);
  KeyframeMap map = saved.map;
  map.corrections.clear();
  store_->restore(std::move(map));
  if (!saved.map.keyframes.empty()) tracker_->startInLoadedMap();
  log::get("pipeline")
      ->info("map loaded: {} keyframes, {} landmarks, {} loop edges", saved.map.keyframes.size(),
             saved.map.points.size(), saved.loop_edges.size());
}

MapCamera SlamPipeline::mapCamera() const {
  const PinholeCamera& camera = tracker_->camera();
  return {camera.width(), camera.height(), camera.fx(),   camera.fy(),
          camera.cx(),    camera.cy(),     tracker_->bf()};
}

std::shared_ptr<const SavedMap> SlamPipeline::saveableMap() const {
  auto saved = std::make_shared<SavedMap>();
  saved->composition = "orbslam2";
  saved->camera = mapCamera();
  saved->descriptors = descriptors_;
  // Place recognition first: a keyframe mapped after it has no bag in it, and the loader computes one; the
  // bags of keyframes culled by then are left out.
  std::shared_ptr<const Versioned<PlaceRecognitionVersion>> place;
  if (closer_) {
    place = closer_->placeRecognitionVersions()->latest();
    saved->loop_edges = closer_->loopEdges();
  }
  saved->next_sample_id = sample_ids_.allocated();
  saved->next_landmark_id = landmark_ids_.allocated();
  saved->map = store_->snapshot()->value;
  saved->map.corrections.clear();
  if (place) {
    saved->vocabulary_component = vocabulary_component_;
    saved->vocabulary = place->value.vocabulary->contents();
    const KeyframeIndex& index = place->value.index->value;
    saved->map.keyframes.forEach([&](const std::shared_ptr<const Keyframe>& keyframe) {
      if (const auto bow = index.documents.get(keyframe->sample.id))
        saved->keyframe_bags.emplace_back(keyframe->sample.id, *bow);
    });
  }
  return saved;
}

SlamPipeline::~SlamPipeline() {
  stop();
}

void SlamPipeline::start() {
  if (started_) return;
  started_ = true;
  if (sequential_) return;
  // The mapping thread becomes the store's only writer.
  mapping_thread_ = std::thread([this] {
    lowerThisThreadsPriority(mapping_priority_, "mapping");
    mappingLoop();
  });
  if (closer_)
    loop_closing_thread_ = std::thread([this] {
      lowerThisThreadsPriority(loop_closing_priority_, "loop-closing");
      loopClosingLoop();
    });
  tracking_thread_ = std::thread([this] { trackingLoop(); });
}

bool SlamPipeline::submit(TracedFrame frame) {
  if (!admission_.admit(stampOf(frame.frame))) return false;
  if (sequential_) {
    process(std::move(frame));
    return true;
  }
  return input_.push(std::move(frame));
}

void SlamPipeline::process(TracedFrame frame) {
  frame.trace.stamp(Stage::kDequeued);
  const double cpu_start = threadCpuMs();
  TrackingResult result = tracker_->track(std::move(frame));
  tracking_cpu_ms_.fetch_add(threadCpuMs() - cpu_start, std::memory_order_relaxed);
  if (result.pose_valid)
    ++tracked_;
  else if (result.state == TrackingState::kLost)
    ++lost_;
  if (result.input_rejected) admission_.reject(RejectReason::kBadFrame, result.reason);
  if (result.keyframe) {
    ++keyframes_inserted_;
    mapper_->interrupt();  // a local BA in progress gives way to the keyframe just queued
  }
  if (sequential_) drainSequentially();
  result.trace.stamp(Stage::kPosePublished);
  results_.push(std::move(result));
}

void SlamPipeline::trackingLoop() {
  while (true) {
    auto frame = input_.pop(50ms);
    if (!frame) {
      if (stopping_.load(std::memory_order_acquire) && input_.depth() == 0) break;
      continue;
    }
    process(std::move(*frame));
  }
}

void SlamPipeline::mappingLoop() {
  while (true) {
    auto change = keyframes_.pop(50ms);
    if (!change) {
      if (keyframes_.closed() && keyframes_.depth() == 0) break;
      continue;
    }
    map(*change);
  }
}

void SlamPipeline::loopClosingLoop() {
  while (true) {
    if (closer_->globalAdjustmentPending()) {
      // The correction's batch waits in the keyframe queue; the adjustment starts once it is in the map.
      const bool mapping_done =
          batches_mapped_.load(std::memory_order_acquire) >= keyframes_.counters().pushed;
      if (closer_->globalAdjustmentDue())
        adjustGlobally();
      else if (mapping_done && !closer_->globalAdjustmentDue())
        closer_->cancelGlobalAdjustment();  // mapping failed on the correction: there is nothing to refine
      else
        std::this_thread::sleep_for(1ms);
      continue;
    }
    auto keyframe = loop_keyframes_.pop(50ms);
    if (!keyframe) {
      if (loop_keyframes_.closed() && loop_keyframes_.depth() == 0) break;
      continue;
    }
    closeLoops(*keyframe);
  }
}

void SlamPipeline::drainSequentially() {
  while (true) {
    if (auto change = keyframes_.tryPop())
      map(*change);
    else if (closer_ && closer_->globalAdjustmentDue())
      adjustGlobally();
    else if (closer_ && closer_->globalAdjustmentPending())
      closer_->cancelGlobalAdjustment();  // mapping failed on the correction: there is nothing to refine
    else if (auto keyframe = loop_keyframes_.tryPop())
      closeLoops(*keyframe);
    else
      break;
  }
}

void SlamPipeline::map(const MapChange& change) {
  mapping_busy_.store(true, std::memory_order_relaxed);
  const double cpu_start = threadCpuMs();
  try {
    mapper_->process(change, [this] { return keyframes_.depth() > 0; });
  } catch (const std::exception& e) {
    // A component failing on one keyframe must not end the service; the map keeps what was applied.
    ++mapping_failures_;
    log::get("mapping")->error("mapping failed on a keyframe batch: {}", e.what());
  }
  if (closer_)
    for (const KeyframeInsertion& insertion : change.insertions)
      if (!loop_keyframes_.push(insertion.sample.id))
        log::get("loop_closing")
            ->warn("loop closing lags {} keyframes behind: keyframe {} is not looked up", kLoopQueueCapacity,
                   insertion.sample.id.value);
  mapping_cpu_ms_.fetch_add(threadCpuMs() - cpu_start, std::memory_order_relaxed);
  mapping_busy_.store(false, std::memory_order_relaxed);
  batches_mapped_.fetch_add(1, std::memory_order_release);
}

void SlamPipeline::adjustGlobally() {
  const double cpu_start = threadCpuMs();
  try {
    closer_->adjustGlobally();
  } catch (const std::exception& e) {
    ++loop_closing_failures_;
    log::get("loop_closing")->error("global bundle adjustment failed: {}", e.what());
  }
  loop_closing_cpu_ms_.fetch_add(threadCpuMs() - cpu_start, std::memory_order_relaxed);
}

void SlamPipeline::closeLoops(SampleId keyframe) {
  const double cpu_start = threadCpuMs();
  try {
    if (closer_->process(keyframe)) ++loops_closed_;
  } catch (const std::exception& e) {
    ++loop_closing_failures_;
    log::get("loop_closing")->error("loop closing failed on keyframe {}: {}", keyframe.value, e.what());
  }
  loop_closing_cpu_ms_.fetch_add(threadCpuMs() - cpu_start, std::memory_order_relaxed);
}

void SlamPipeline::stop() {
  if (!started_ || stopping_.exchange(true)) return;
  input_.close();
  if (tracking_thread_.joinable()) tracking_thread_.join();
  if (sequential_) {
    drainSequentially();
    return;
  }
  // Every keyframe is mapped and handed to loop closing before its queue closes; a correction loop closing
  // queues meanwhile is still mapped, since the keyframe queue closes only after loop closing has finished.
  if (loop_closing_thread_.joinable()) {
    while (batches_mapped_.load(std::memory_order_acquire) < keyframes_.counters().pushed)
      std::this_thread::sleep_for(1ms);
    closer_->interrupt();  // a global BA running now stops at its last accepted iterate and is still applied
    loop_keyframes_.close();
    loop_closing_thread_.join();
  }
  keyframes_.close();
  if (mapping_thread_.joinable()) mapping_thread_.join();
}

PipelineCounters SlamPipeline::counters() const {
  PipelineCounters c;
  c.input = input_.counters();
  c.results = results_.counters();
  c.keyframes = keyframes_.counters();
  c.rejected = admission_.rejected();
  c.tracked = tracked_.load();
  c.lost = lost_.load();
  c.keyframes_inserted = keyframes_inserted_.load();
  c.mapping_failures = mapping_failures_.load();
  c.loop_keyframes = loop_keyframes_.counters();
  c.loops_closed = loops_closed_.load();
  c.loops_refused = closer_ ? closer_->implausibleLoops() : 0;
  c.maps_started = tracker_->mapsStarted();
  c.maps_merged = closer_ ? closer_->mapsMerged() : 0;
  c.loop_closing_failures = loop_closing_failures_.load();
  c.tracking_cpu_s = tracking_cpu_ms_.load() / 1000;
  c.mapping_cpu_s = mapping_cpu_ms_.load() / 1000;
  c.loop_closing_cpu_s = loop_closing_cpu_ms_.load() / 1000;
  return c;
}

}  // namespace modslam
