#include "services/memory/memory_group.hpp"

#include <algorithm>
#include <fmt/format.h>

#include "core/composition/descriptor_contract.hpp"
#include "core/logging/log.hpp"
#include "core/timing/stopwatch.hpp"

namespace modslam {

namespace {

using Clock = std::chrono::steady_clock;

double millisecondsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

bool touches(const MemoryLink& link, SampleId id) {
  return link.from == id || link.to == id;
}

}  // namespace

MemorySlots MemorySlots::fromComposition(Composition& c, const ComponentRegistry& r,
                                         const DescriptorKind& descriptors,
                                         const std::string& long_term_memory_file) {
  MemorySlots s;
  s.vocabulary = r.create<VisualVocabulary>(c.slot("memory", "vocabulary"));
  s.rehearsal = r.create<DMComponent<RehearsalInput>>(c.slot("memory", "rehearsal"));
  s.working_memory = r.create<WorkingMemoryStorage>(c.slot("memory", "working_memory"));
  // A new slot rather than an assignment: assigning a YAML::Node writes into the node it refers to.
  const SlotConfig configured = c.slot("memory", "long_term_memory");
  const SlotConfig long_term =
      long_term_memory_file.empty()
          ? configured
          : SlotConfig{configured.path, configured.component,
                       configured.parameters.withDefault("file", long_term_memory_file)};
  s.long_term_memory = r.create<LongTermMemory>(long_term);
  s.database = r.create<KeyframeIndexStorage>(c.slot("memory", "database"));
  s.database_query = r.create<KeyframeIndexLookup>(c.slot("memory", "database_query"));
  s.loop_detector =
      r.create<CComponent<MemoryLoopDetectionInput, C6SampleSample>>(c.slot("memory", "loop_detector"));
  s.memory_manager = r.create<DMComponent<MemoryManagementInput>>(c.slot("memory", "memory_manager"));
  s.verifier = r.create<CComponent<LoopVerificationInput, C6SampleSample>>(c.slot("memory", "verifier"));
  s.graph_optimizer = r.create<OEComponent<PoseGraphInput>>(c.slot("memory", "graph_optimizer"));
  const auto consumer = [&](const char* slot, const Component* instance) {
    return DescriptorConsumer{"memory." + std::string(slot), c.slot("memory", slot).component, instance};
  };
  checkDescriptorContract(
      descriptors,
      {consumer("vocabulary", s.vocabulary.get()), consumer("rehearsal", s.rehearsal.get()),
       consumer("long_term_memory", s.long_term_memory.get()),
       consumer("loop_detector", s.loop_detector.get()), consumer("verifier", s.verifier.get())});
  return s;
}

MemoryGroup::MemoryGroup(MemorySlots slots, PinholeCamera camera, double bf)
    : slots_(std::move(slots)), camera_(std::move(camera)), bf_(bf) {}

void MemoryGroup::process(const LocationCandidate& candidate) {
  const auto start = Clock::now();
  const double cpu_start = threadCpuMs();
  MemoryIterationReport report;
  auto location = std::make_shared<MemoryLocation>(*candidate.location);
  report.location = location->sample.id;
  report.stamp = location->sample.stamp;

  // F: the location's visual words (an incremental vocabulary grows from it) and its bag of words.
  auto step = Clock::now();
  auto with_words = std::make_shared<const FeatureSet>(slots_.vocabulary->learn(*location->sample.features));
  location->sample.bow = slots_.vocabulary->bagOfWords(*with_words);
  location->sample.features = std::move(with_words);
  report.words_ms = millisecondsSince(step);

  // DM: rehearsal against the previous location.
  step = Clock::now();
  auto memory = slots_.working_memory->snapshot();
  const MemoryLocation* previous = memory->value.location(memory->value.newest);
  const DataSetChange rehearsal = slots_.rehearsal->decide({location.get(), previous});
  report.rehearsal_ms = millisecondsSince(step);
  WorkingMemoryChange change;
  if (rehearsal.merge_current_into && previous && *rehearsal.merge_current_into == previous->sample.id) {
    report.merged = true;
    report.location = previous->sample.id;
    change.weight_increments.push_back(previous->sample.id);
    change.merges.push_back({location->sample.id, previous->sample.id,
                             previous->sample.T_world_camera.inverse() * location->sample.T_world_camera});
    applyToWorkingMemory(change, report);
    // The merged location is no document of working memory: its words count only where they also are in
    // the location it joined (RTAB-Map deletes the merged signature and its unshared words).
    step = Clock::now();
    slots_.vocabulary->forget(*location->sample.features);
    report.words_ms += millisecondsSince(step);
  } else {
    if (previous && previous->sample.odometry && location->sample.odometry) {
      MemoryLink link;
      link.from = previous->sample.id;
      link.to = location->sample.id;
      link.kind = C6SampleSample::Kind::kOdometry;
      link.T_from_to = previous->sample.odometry->inverse() * *location->sample.odometry;
      link.covariance = candidate.odometry_covariance;
      change.added_links.push_back(std::move(link));
    }
    change.insertions.push_back(location);
    // Every location's bag with the vocabulary's weights as of now, so that scores compare like with like.
    step = Clock::now();
    for (const auto& [id, stored] : memory->value.locations)
      change.bags.push_back({id, slots_.vocabulary->bagOfWords(*stored->sample.features)});
    report.words_ms += millisecondsSince(step);
    applyToWorkingMemory(change, report);

    // DS: the place index mirrors working memory's bags (locations gone since are erased, every bag is the
    // one just computed), then C6: the Bayes filter's hypothesis over working memory.
    step = Clock::now();
    memory = slots_.working_memory->snapshot();
    KeyframeIndexChange indexed;
    for (const SampleId id : indexed_)
      if (!memory->value.location(id)) indexed.erased.push_back(id);
    indexed_.clear();
    for (const auto& [id, stored] : memory->value.locations) {
      indexed.added.push_back({id, stored->sample.bow});
      indexed_.insert(id);
    }
    slots_.database->apply(indexed);
    const auto index = slots_.database->snapshot();
    const auto hypotheses = slots_.loop_detector->match(
        {&memory->value, location->sample.id, &index->value, slots_.database_query.get()});
    report.detection_ms = millisecondsSince(step);
    std::string figures;
    for (const auto& [name, value] : slots_.loop_detector->lastFigures()) {
      figures += fmt::format(" {} {:.3g}", name, value);
      if (name == "highest") report.highest_hypothesis = SampleId(static_cast<std::uint64_t>(value));
      if (name == "probability") report.hypothesis_probability = value;
    }
    log::get("memory")->debug("location {}: loop detection{}", location->sample.id.value, figures);
    std::optional<SampleId> hypothesis;
    if (!hypotheses.empty()) {
      hypothesis = hypotheses.items.front().to;
      report.highest_hypothesis = *hypothesis;
      report.hypothesis_probability = hypotheses.items.front().weight;
      report.hypothesis_accepted = true;
    }

    // DM: what to retrieve for the hypothesis and what to transfer.
    step = Clock::now();
    const auto long_term = slots_.long_term_memory->snapshot();
    const DataSetChange management = slots_.memory_manager->decide(
        {&memory->value, &long_term->value, location->sample.id,
         report.highest_hypothesis.valid() ? std::optional<SampleId>(report.highest_hypothesis)
                                           : std::nullopt,
         millisecondsSince(start)});
    report.management_ms = millisecondsSince(step);
    retrieve(management.retrieve_from_long_term, report);

    if (hypothesis) {
      const bool retrieved = std::find(retrieved_.begin(), retrieved_.end(), *hypothesis) != retrieved_.end();
      if (closeLoop(location->sample.id, *hypothesis, retrieved, report)) ++loops_closed_;
    }
    transfer(management.move_to_long_term, report);
  }

  // map <- odom, from the location's pose in the map (optimised or not) and its odometry pose.
  memory = slots_.working_memory->snapshot();
  const SampleId anchor = report.location;
  if (const MemoryLocation* stored = memory->value.location(anchor); stored && stored->sample.odometry)
    map_correction_.publish(stored->sample.T_world_camera * stored->sample.odometry->inverse());
  report.working_memory = memory->value.locations.size();
  report.vocabulary_words = slots_.vocabulary->wordCount();
  report.long_term_memory = slots_.long_term_memory->snapshot()->value.size();
  report.total_ms = millisecondsSince(start);
  report.cpu_ms = threadCpuMs() - cpu_start;
  std::lock_guard lock(reports_mutex_);
  ++totals_.iterations;
  totals_.working_memory = report.working_memory;
  totals_.long_term_memory = report.long_term_memory;
  totals_.vocabulary_words = report.vocabulary_words;
  totals_.transferred += report.transferred;
  totals_.retrieved += report.retrieved;
  totals_.merged += report.merged;
  totals_.loops_closed += report.loop_closed;
  totals_.loops_closed_with_retrieved += report.loop_closed && report.loop_location_was_retrieved;
  totals_.last_iteration_ms = report.total_ms;
  reports_.push_back(std::move(report));
}

void MemoryGroup::retrieve(const std::vector<SampleId>& ids, MemoryIterationReport& report) {
  if (ids.empty()) return;
  const auto step = Clock::now();
  const std::vector<RetrievedLocation> loaded = slots_.long_term_memory->load(ids);
  WorkingMemoryChange change;
  LongTermMemoryChange removed;
  for (const RetrievedLocation& r : loaded) {
    // Its words count again (and come back if they left with it), before any bag is computed with them.
    slots_.vocabulary->relearn(*r.location->sample.features);
    change.insertions.push_back(r.location);
    change.added_links.insert(change.added_links.end(), r.links.begin(), r.links.end());
    removed.retrieved.push_back(r.location->sample.id);
    retrieved_.push_back(r.location->sample.id);
  }
  applyToWorkingMemory(change, report);
  slots_.long_term_memory->apply(removed);
  report.retrieved = loaded.size();
  report.retrieval_ms = millisecondsSince(step);
}

void MemoryGroup::transfer(const std::vector<SampleId>& ids, MemoryIterationReport& report) {
  if (ids.empty()) return;
  const auto step = Clock::now();
  const auto memory = slots_.working_memory->snapshot();
  LongTermMemoryChange stored;
  WorkingMemoryChange change;
  for (const SampleId id : ids) {
    const auto it = memory->value.locations.find(id);
    if (it == memory->value.locations.end()) continue;
    stored.transferred.push_back(it->second);
    change.removals.push_back(id);
    // Its words leave the vocabulary with it unless a location still in working memory holds them.
    slots_.vocabulary->forget(*it->second->sample.features);
  }
  // Every link of a transferred location goes with it (the long-term index keeps its neighbours).
  for (const MemoryLink& link : memory->value.links)
    if (std::any_of(change.removals.begin(), change.removals.end(),
                    [&](SampleId id) { return touches(link, id); }))
      stored.links.push_back(link);
  slots_.long_term_memory->apply(stored);
  applyToWorkingMemory(change, report);
  report.transferred = change.removals.size();
  report.transfer_ms = millisecondsSince(step);
}

bool MemoryGroup::closeLoop(SampleId current, SampleId candidate, bool retrieved,
                            MemoryIterationReport& report) {
  auto step = Clock::now();
  auto memory = slots_.working_memory->snapshot();
  if (!memory->value.location(candidate)) {
    report.loop_refusal = "the hypothesis is not in working memory";
    return false;
  }
  const LoopVerificationInput verification{&memory->value.map->value, current, {candidate}, camera_, bf_};
  const auto constraints = slots_.verifier->match(verification);
  report.verification_ms = millisecondsSince(step);
  if (constraints.empty()) {
    report.loop_refusal = "verification refused the hypothesis";
    return false;
  }
  MemoryLink loop = constraints.items.front();
  loop.kind = C6SampleSample::Kind::kLoopConstraint;
  report.loop_inliers = static_cast<int>(loop.weight);
  WorkingMemoryChange link;
  link.added_links.push_back(loop);
  applyToWorkingMemory(link, report);

  // OE: the pose graph with the new link; the oldest location in working memory holds the gauge.
  step = Clock::now();
  memory = slots_.working_memory->snapshot();
  const MapEstimate estimate =
      slots_.graph_optimizer->optimise({&memory->value, memory->value.locations.begin()->first});
  report.optimisation_ms = millisecondsSince(step);
  WorkingMemoryChange optimised;
  for (const MemoryLink& rejected : estimate.rejected_links)
    optimised.removed_links.push_back({rejected.from, rejected.to});
  const bool kept = std::none_of(estimate.rejected_links.begin(), estimate.rejected_links.end(),
                                 [&](const MemoryLink& l) { return l.from == loop.from && l.to == loop.to; });
  for (const auto& [id, pose] : estimate.sample_poses)
    optimised.optimised_poses.push_back({id, pose});
  applyToWorkingMemory(optimised, report);
  if (!kept) {
    report.loop_refusal = "the pose graph rejected the loop link (error after optimisation too large)";
    return false;
  }
  report.loop_closed = true;
  report.loop_location = candidate;
  report.loop_location_was_retrieved = retrieved;
  log::get("memory")->info("loop closed: location {} <-> {} ({} inliers{})", current.value, candidate.value,
                           report.loop_inliers, retrieved ? ", retrieved from long-term memory" : "");
  return true;
}

void MemoryGroup::applyToWorkingMemory(const WorkingMemoryChange& change, MemoryIterationReport& report) {
  const auto start = Clock::now();
  slots_.working_memory->apply(change);
  report.working_memory_ms += millisecondsSince(start);
}

MemoryTotals MemoryGroup::totals() const {
  std::lock_guard lock(reports_mutex_);
  return totals_;
}

std::vector<MemoryIterationReport> MemoryGroup::reports() const {
  std::lock_guard lock(reports_mutex_);
  return reports_;
}

}  // namespace modslam
