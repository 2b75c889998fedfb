#include "services/reporting/pipeline_reports.hpp"

#include <algorithm>
#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "services/reporting/latency_statistics.hpp"

namespace modslam {

namespace {
constexpr Stage kReportedStages[] = {Stage::kDequeued,        Stage::kFeaturesDone,    Stage::kMotionTracked,
                                     Stage::kLocalMapTracked, Stage::kKeyframeDecided, Stage::kPosePublished};
}  // namespace

nlohmann::json frameTimingsJson(const std::vector<TrackingResult>& results) {
  nlohmann::json frames = nlohmann::json::array();
  std::map<std::string, std::vector<double>> per_stage;
  std::vector<double> end_to_end;
  for (const auto& r : results) {
    nlohmann::json f = {
        {"sequence", r.sequence}, {"stamp", r.stamp},       {"state", trackingStateName(r.state)},
        {"keyframe", r.keyframe}, {"features", r.features}, {"inliers", r.inliers}};
    f["depth_features"] = r.depth_features;
    for (const Stage stage : kReportedStages)
      if (const auto ms = r.trace.stageMilliseconds(stage)) {
        f[std::string(stageName(stage)) + "_ms"] = *ms;
        per_stage[std::string(stageName(stage))].push_back(*ms);
      }
    if (const auto tracking = r.trace.millisecondsBetween(Stage::kDequeued, Stage::kPosePublished)) {
      f["tracking_ms"] = *tracking;
      per_stage["tracking"].push_back(*tracking);
    }
    // The C2 and X slots' share of motion_tracking + local_map.
    if (r.trace.stageMilliseconds(Stage::kLocalMapTracked)) {
      f["matching_ms"] = r.matching_ms;
      f["pose_optimisation_ms"] = r.pose_optimisation_ms;
      per_stage["matching"].push_back(r.matching_ms);
      per_stage["pose_optimisation"].push_back(r.pose_optimisation_ms);
    }
    if (const auto total = r.trace.millisecondsBetween(Stage::kReceived, Stage::kPosePublished)) {
      f["end_to_end_ms"] = *total;
      end_to_end.push_back(*total);
    }
    frames.push_back(std::move(f));
  }
  nlohmann::json summary;
  for (const auto& [stage, samples] : per_stage)
    summary[stage] = toJson(summarizeLatency(samples));
  summary["end_to_end"] = toJson(summarizeLatency(end_to_end));
  return {{"frames", std::move(frames)}, {"summary_ms", std::move(summary)}};
}

nlohmann::json mappingJson(const std::vector<KeyframeMappingReport>& mapping) {
  nlohmann::json mapping_frames = nlohmann::json::array();
  std::vector<double> mapping_total, mapping_cpu, bundle_adjustment;
  nlohmann::json mapping_counts = {{"keyframes", mapping.size()}};
  const auto count = [&](const char* key, int value) {
    mapping_counts[key] = mapping_counts.value(key, 0) + value;
  };
  for (const KeyframeMappingReport& m : mapping) {
    mapping_frames.push_back({{"keyframe", m.keyframe.value},
                              {"stamp", m.stamp},
                              {"map_keyframes", m.map_keyframes},
                              {"map_landmarks", m.map_landmarks},
                              {"total_ms", m.total_ms},
                              {"cpu_ms", m.cpu_ms},
                              {"insertion_ms", m.insertion_ms},
                              {"landmark_culling_ms", m.landmark_culling_ms},
                              {"triangulation_ms", m.triangulation_ms},
                              {"fusion_ms", m.fusion_ms},
                              {"bundle_adjustment_ms", m.bundle_adjustment_ms},
                              {"keyframe_culling_ms", m.keyframe_culling_ms},
                              {"bundle_adjusted", m.bundle_adjusted},
                              {"bundle_adjustment_interrupted", m.bundle_adjustment_interrupted},
                              {"bundle_adjustment_keyframes", m.bundle_adjustment_keyframes},
                              {"bundle_adjustment_landmarks", m.bundle_adjustment_landmarks},
                              {"bundle_adjustment_fixed_keyframes", m.bundle_adjustment_fixed_keyframes},
                              {"bundle_adjustment_observations", m.bundle_adjustment_observations}});
    mapping_total.push_back(m.total_ms);
    mapping_cpu.push_back(m.cpu_ms);
    if (m.bundle_adjusted) bundle_adjustment.push_back(m.bundle_adjustment_ms);
    count("bundle_adjustments", m.bundle_adjusted);
    count("bundle_adjustments_interrupted", m.bundle_adjustment_interrupted);
    count("landmarks_culled", m.landmarks_culled);
    count("landmarks_triangulated", m.landmarks_triangulated);
    count("observations_added", m.observations_added);
    count("landmarks_fused", m.landmarks_fused);
    count("keyframes_culled", m.keyframes_culled);
    count("observations_rejected", m.rejected_observations);
  }
  return {{"per_keyframe", mapping_frames},
          {"counts", mapping_counts},
          {"keyframe_ms", toJson(summarizeLatency(mapping_total))},
          {"keyframe_cpu_ms", toJson(summarizeLatency(mapping_cpu))},
          {"bundle_adjustment_ms", toJson(summarizeLatency(bundle_adjustment))}};
}

nlohmann::json loopClosingJson(const std::vector<PlaceRecognitionReport>& place_recognition,
                               const std::vector<LoopClosureReport>& loop_closures) {
  std::vector<double> total_ms, cpu_ms;
  nlohmann::json looked_up = nlohmann::json::array();
  for (const auto& p : place_recognition) {
    total_ms.push_back(p.total_ms);
    cpu_ms.push_back(p.cpu_ms);
    looked_up.push_back({{"keyframe", p.keyframe.value},
                         {"words_ms", p.words_ms},
                         {"detection_ms", p.detection_ms},
                         {"total_ms", p.total_ms},
                         {"cpu_ms", p.cpu_ms},
                         {"hypotheses", p.hypotheses}});
  }
  nlohmann::json closures = nlohmann::json::array();
  for (const auto& l : loop_closures)
    closures.push_back({{"keyframe", l.current.value},
                        {"loop_keyframe", l.loop.value},
                        {"stamp", l.stamp},
                        {"inliers", l.inliers},
                        {"verification_ms", l.verification_ms},
                        {"fusion_ms", l.fusion_ms},
                        {"essential_graph_ms", l.optimisation_ms},
                        {"total_ms", l.total_ms},
                        {"map_keyframes", l.keyframes},
                        {"landmarks_fused", l.landmarks_fused},
                        {"observations_added", l.observations_added},
                        {"loop_edges", l.loop_edges},
                        {"correction_m", l.correction_m},
                        {"correction_deg", l.correction_deg},
                        {"merged_maps", l.merged_maps},
                        {"global_adjustment_ms", l.global_adjustment_ms},
                        {"global_adjustment_keyframes", l.global_adjustment_keyframes},
                        {"global_adjustment_landmarks", l.global_adjustment_landmarks},
                        {"global_adjustment_interrupted", l.global_adjustment_interrupted}});
  return {{"keyframes_looked_up", place_recognition.size()},
          {"per_keyframe", looked_up},
          {"place_recognition_ms", toJson(summarizeLatency(total_ms))},
          {"place_recognition_cpu_ms", toJson(summarizeLatency(cpu_ms))},
          {"loops", closures}};
}

nlohmann::json memoryJson(const std::vector<MemoryIterationReport>& memory) {
  nlohmann::json iterations = nlohmann::json::array();
  std::vector<double> total, cpu;
  std::size_t working_memory_max = 0, transferred = 0, retrieved = 0, merged = 0, loops = 0,
              loops_retrieved = 0, vocabulary_max = 0;
  for (const MemoryIterationReport& m : memory) {
    iterations.push_back(
        {{"location", m.location.value},
         {"stamp", m.stamp},
         {"total_ms", m.total_ms},
         {"cpu_ms", m.cpu_ms},
         {"words_ms", m.words_ms},
         {"rehearsal_ms", m.rehearsal_ms},
         {"detection_ms", m.detection_ms},
         {"retrieval_ms", m.retrieval_ms},
         {"verification_ms", m.verification_ms},
         {"optimisation_ms", m.optimisation_ms},
         {"transfer_ms", m.transfer_ms},
         {"management_ms", m.management_ms},
         {"working_memory_ms", m.working_memory_ms},
         {"merged", m.merged},
         {"working_memory", m.working_memory},
         {"long_term_memory", m.long_term_memory},
         {"transferred", m.transferred},
         {"retrieved", m.retrieved},
         {"vocabulary_words", m.vocabulary_words},
         {"highest_hypothesis",
          m.highest_hypothesis.valid() ? nlohmann::json(m.highest_hypothesis.value) : nlohmann::json()},
         {"hypothesis_probability", m.hypothesis_probability},
         {"hypothesis_accepted", m.hypothesis_accepted},
         {"loop_closed", m.loop_closed},
         {"loop_location", m.loop_closed ? nlohmann::json(m.loop_location.value) : nlohmann::json()},
         {"loop_inliers", m.loop_inliers},
         {"loop_location_was_retrieved", m.loop_location_was_retrieved},
         {"loop_refusal", m.loop_refusal}});
    total.push_back(m.total_ms);
    cpu.push_back(m.cpu_ms);
    working_memory_max = std::max(working_memory_max, m.working_memory);
    vocabulary_max = std::max(vocabulary_max, m.vocabulary_words);
    transferred += m.transferred;
    retrieved += m.retrieved;
    merged += m.merged;
    loops += m.loop_closed;
    loops_retrieved += m.loop_closed && m.loop_location_was_retrieved;
  }
  return {{"per_iteration", std::move(iterations)},
          {"iteration_ms", toJson(summarizeLatency(total))},
          {"iteration_cpu_ms", toJson(summarizeLatency(cpu))},
          {"working_memory_max", working_memory_max},
          {"long_term_memory", memory.empty() ? 0 : memory.back().long_term_memory},
          {"transferred", transferred},
          {"retrieved", retrieved},
          {"merged", merged},
          {"loops_closed", loops},
          {"loops_closed_with_retrieved", loops_retrieved},
          {"vocabulary_words_max", vocabulary_max},
          {"vocabulary_words", memory.empty() ? 0 : memory.back().vocabulary_words}};
}

nlohmann::json countersJson(const PipelineCounters& c) {
  const auto queue = [](const QueueCounters& q) {
    return nlohmann::json{{"pushed", q.pushed},
                          {"popped", q.popped},
                          {"dropped", q.dropped},
                          {"high_water", q.high_water},
                          {"capacity", q.capacity}};
  };
  std::uint64_t rejected = 0;
  for (const auto& [reason, n] : c.rejected)
    rejected += n;
  return {{"input_queue", queue(c.input)},
          {"results_queue", queue(c.results)},
          {"keyframe_queue", queue(c.keyframes)},
          {"loop_keyframe_queue", queue(c.loop_keyframes)},
          {"rejected", c.rejected},
          {"frames_rejected", rejected},
          {"frames_dropped", c.input.dropped},
          {"tracked", c.tracked},
          {"lost", c.lost},
          {"keyframes_inserted", c.keyframes_inserted},
          {"mapping_failures", c.mapping_failures},
          {"loops_closed", c.loops_closed},
          {"loops_refused", c.loops_refused},
          {"maps_started", c.maps_started},
          {"maps_merged", c.maps_merged},
          {"loop_closing_failures", c.loop_closing_failures},
          {"cpu_s",
           {{"tracking", c.tracking_cpu_s},
            {"mapping", c.mapping_cpu_s},
            {"loop_closing", c.loop_closing_cpu_s},
            {"total", c.tracking_cpu_s + c.mapping_cpu_s + c.loop_closing_cpu_s}}}};
}

}  // namespace modslam
