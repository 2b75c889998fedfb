#include "services/benchmarking/benchmark_report.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <fstream>
#include <sstream>
#include <sys/utsname.h>
#include <thread>

#include <yaml-cpp/yaml.h>

#include "services/benchmarking/benchmark_comparison.hpp"
#include "services/reporting/latency_statistics.hpp"

namespace modslam {

namespace {

// The interpolated p50 of latency_statistics (the mean of the middle two for an even count); NaN for none.
double medianOf(std::vector<double> values) {
  return values.empty() ? std::nan("") : summarizeLatency(std::move(values)).p50;
}

nlohmann::json number(double value) {
  return std::isfinite(value) ? nlohmann::json(value) : nlohmann::json();
}

nlohmann::json summaryOf(std::vector<double> samples) {
  return toJson(summarizeLatency(std::move(samples)));
}

std::string cpuModel() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown CPU";
}

nlohmann::json machine() {
  utsname name{};
  ::uname(&name);
  return {{"cpu", cpuModel()},
          {"cores", std::thread::hardware_concurrency()},
          {"kernel", std::string(name.sysname) + " " + name.release}};
}

std::string utcNow() {
  const std::time_t now = std::time(nullptr);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%d %H:%M:%S UTC", std::gmtime(&now));
  return text;
}

nlohmann::json processJson(const ProcessRecord& p) {
  return {{"name", p.name},
          {"exit_code", p.usage.exit_code},
          {"wall_s", p.usage.wall_seconds},
          {"cpu_s", p.usage.cpuSeconds()},
          {"user_cpu_s", p.usage.user_cpu_seconds},
          {"system_cpu_s", p.usage.system_cpu_seconds},
          {"cpu_load_cores", p.usage.cpuLoad()},
          {"peak_rss_mib", p.usage.peak_rss_mib}};
}

std::vector<double> collect(const nlohmann::json& items, const char* key) {
  std::vector<double> out;
  for (const auto& item : items)
    if (item.contains(key) && item[key].is_number()) out.push_back(item[key].get<double>());
  return out;
}

// The RTAB-Map-style memory group's totals over a run (timings.json's "memory" section).
constexpr const char* kMemoryTotals[] = {"working_memory_max", "long_term_memory", "transferred",
                                         "retrieved",          "merged",           "loops_closed"};
// The phases of a memory iteration, each timed on its own in timings.json's memory.per_iteration entries.
constexpr const char* kMemoryPhases[] = {"words_ms",     "rehearsal_ms",      "detection_ms",
                                         "retrieval_ms", "verification_ms",   "optimisation_ms",
                                         "transfer_ms",  "working_memory_ms", "management_ms"};

nlohmann::json runJson(const RunFigures& run) {
  nlohmann::json j = {{"index", run.index}, {"succeeded", run.succeeded}};
  // As the run's timings.json recorded it (modslamd's report says "live": frames as the stream delivered
  // them).
  if (run.timings.contains("mode")) j["pacing"] = run.timings["mode"];
  if (run.timings.contains("reader"))
    j["reader"] = run.timings["reader"];  // how late frames were handed over
  if (!run.failure.empty()) j["failure"] = run.failure;
  nlohmann::json processes = nlohmann::json::array();
  for (const auto& p : run.processes)
    processes.push_back(processJson(p));
  j["processes"] = processes;
  if (!run.succeeded) return j;
  if (run.final_accuracy) j["accuracy"]["final"] = toJson(*run.final_accuracy);
  if (run.online_accuracy) j["accuracy"]["online"] = toJson(*run.online_accuracy);
  if (!run.accuracy_note.empty()) j["accuracy_note"] = run.accuracy_note;
  j["frames"] = {{"expected", run.frames_expected},
                 {"processed", run.frames_processed},
                 {"dropped", run.framesDropped()},
                 {"with_pose", run.frames_with_pose},
                 {"lost", run.frames_lost},
                 {"rejected", run.frames_rejected},
                 {"fps", run.fps}};
  for (const auto& [stage, samples] : run.stage_ms)
    j["latency_ms"][stage] = summaryOf(samples);
  const auto& mapping = jsonAt(run.timings, {"mapping"});
  j["mapping"] = {{"keyframes", jsonAt(mapping, {"counts", "keyframes"})},
                  {"keyframe_ms", jsonAt(mapping, {"keyframe_ms"})},
                  {"bundle_adjustment_ms", jsonAt(mapping, {"bundle_adjustment_ms"})}};
  const auto& loop_closing = jsonAt(run.timings, {"loop_closing"});
  j["loop_closing"] = {{"keyframes_looked_up", jsonAt(loop_closing, {"keyframes_looked_up"})},
                       {"place_recognition_ms", jsonAt(loop_closing, {"place_recognition_ms"})},
                       {"loops", jsonAt(loop_closing, {"loops"})}};
  j["map"] = {{"keyframes", jsonAt(run.timings, {"keyframes"})},
              {"landmarks", jsonAt(run.timings, {"map_points"})}};
  const auto& memory = jsonAt(run.timings, {"memory"});
  if (memory.is_object()) {
    j["memory"] = {{"iterations", jsonAt(memory, {"per_iteration"}).size()},
                   {"iteration_ms", jsonAt(memory, {"iteration_ms"})},
                   {"iteration_cpu_ms", jsonAt(memory, {"iteration_cpu_ms"})}};
    for (const char* total : kMemoryTotals)
      j["memory"][total] = jsonAt(memory, {total});
  }
  return j;
}

// The thread CPU of modslam's groups (timings.json counters.cpu_s) per frame the run tracked, median over
// runs: the whole per-frame compute, tracking's and the background groups' together.
nlohmann::json computeJson(const std::vector<const RunFigures*>& runs) {
  std::map<std::string, std::vector<double>> per_frame;
  for (const RunFigures* run : runs) {
    const nlohmann::json& cpu = jsonAt(run->timings, {"counters", "cpu_s"});
    if (!cpu.is_object() || run->frames_processed == 0) continue;
    for (const char* group : {"tracking", "mapping", "loop_closing", "total"})
      per_frame[group].push_back(1000 * cpu[group].get<double>() / double(run->frames_processed));
    // What runs beside tracking: ORB-SLAM2-style mapping and loop closing, RTAB-Map-style memory (counted
    // as mapping's).
    per_frame["background"].push_back(1000 *
                                      (cpu["mapping"].get<double>() + cpu["loop_closing"].get<double>()) /
                                      double(run->frames_processed));
  }
  nlohmann::json out = {{"runs", per_frame["total"].size()}};
  out["cpu_ms_per_frame"] = number(medianOf(per_frame["total"]));
  for (const char* group : {"tracking", "mapping", "loop_closing", "background"})
    out[std::string(group) + "_cpu_ms_per_frame"] = number(medianOf(per_frame[group]));
  return out;
}

// The RTAB-Map-style memory group's figures: each iteration's time, CPU and phases pooled over every
// iteration of every run, the totals as the median over runs. Null when no run has a memory section (the
// ORB-SLAM2-style composition; over DDS, where the memory's iteration reports are not on modslamd's topics).
nlohmann::json memoryJson(const std::vector<const RunFigures*>& runs) {
  std::vector<double> total_ms, cpu_ms, iterations;
  std::map<std::string, std::vector<double>> phases, totals;
  for (const RunFigures* run : runs) {
    const nlohmann::json& memory = jsonAt(run->timings, {"memory"});
    if (!memory.is_object()) continue;
    const nlohmann::json& per_iteration = jsonAt(memory, {"per_iteration"});
    iterations.push_back(double(per_iteration.size()));
    for (const double ms : collect(per_iteration, "total_ms"))
      total_ms.push_back(ms);
    for (const double ms : collect(per_iteration, "cpu_ms"))
      cpu_ms.push_back(ms);
    for (const char* phase : kMemoryPhases)
      for (const double ms : collect(per_iteration, phase))
        phases[phase].push_back(ms);
    for (const char* total : kMemoryTotals)
      if (memory.contains(total)) totals[total].push_back(memory[total].get<double>());
  }
  if (iterations.empty()) return nullptr;
  nlohmann::json out = {{"runs", iterations.size()},
                        {"iterations_median", number(medianOf(iterations))},
                        {"iteration_ms", summaryOf(total_ms)},
                        {"iteration_cpu_ms", summaryOf(cpu_ms)}};
  for (const auto& [phase, samples] : phases)
    out["phase_ms"][phase] = summaryOf(samples);
  for (const char* total : kMemoryTotals)
    out[std::string(total) + "_median"] = number(medianOf(totals[total]));
  return out;
}

// Median over runs of each figure of an accuracy block ("final" or "online").
nlohmann::json medianAccuracy(const std::vector<const RunFigures*>& runs, bool final_trajectory) {
  std::vector<nlohmann::json> blocks;
  for (const RunFigures* run : runs) {
    const auto& accuracy = final_trajectory ? run->final_accuracy : run->online_accuracy;
    if (accuracy) blocks.push_back(toJson(*accuracy));
  }
  if (blocks.empty()) return nullptr;
  nlohmann::json out = {{"runs", blocks.size()}};
  for (const char* key : {"ate_rmse_m", "ate_mean_m", "ate_median_m", "ate_max_m", "rpe_trans_rmse_m",
                          "rpe_rot_rmse_deg", "matched_poses", "est_poses", "rpe_pairs"})
    out[key] = number(medianOf(collect(blocks, key)));
  out["ate_rmse_m_per_run"] = collect(blocks, "ate_rmse_m");
  return out;
}

double ratio(const nlohmann::json& numerator, const nlohmann::json& denominator) {
  if (!numerator.is_number() || !denominator.is_number()) return std::nan("");
  const double d = denominator.get<double>();
  return d > 0 ? numerator.get<double>() / d : std::nan("");
}

// Every figure of one config's runs: accuracy as the median over the successful runs, latency pooled over
// their frames, mapping, loop closing and memory figures, resources.
nlohmann::json aggregateRuns(const std::vector<RunFigures>& runs) {
  std::vector<const RunFigures*> succeeded;
  for (const auto& run : runs)
    if (run.succeeded) succeeded.push_back(&run);
  nlohmann::json aggregate;
  aggregate["accuracy"] = {{"final", medianAccuracy(succeeded, true)},
                           {"online", medianAccuracy(succeeded, false)}};
  std::map<std::string, std::vector<double>> pooled;
  std::vector<double> mapping_ms, mapping_cpu_ms, bundle_adjustment_ms, place_recognition_ms, correction_ms,
      essential_graph_ms, global_adjustment_ms, loops, dropped, lost, with_pose, fps, keyframes,
      map_keyframes, map_landmarks;
  std::map<std::string, std::vector<nlohmann::json>> processes;
  // modslam_record's outputs (dds mode) have no per-keyframe reports: they are not on modslamd's topics.
  // Their keyframe and loop counts then come from the daemon's last status.
  bool per_keyframe_reports = true;
  for (const RunFigures* run : succeeded) {
    const bool has_reports = run->timings.contains("mapping");
    per_keyframe_reports = per_keyframe_reports && has_reports;
    const auto& counters = jsonAt(run->timings, {"counters"});
    for (const auto& [stage, samples] : run->stage_ms)
      pooled[stage].insert(pooled[stage].end(), samples.begin(), samples.end());
    const auto& mapping = jsonAt(run->timings, {"mapping", "per_keyframe"});
    for (const auto& m : mapping) {
      mapping_ms.push_back(m["total_ms"]);
      mapping_cpu_ms.push_back(m["cpu_ms"]);
      if (m["bundle_adjusted"].get<bool>()) bundle_adjustment_ms.push_back(m["bundle_adjustment_ms"]);
    }
    keyframes.push_back(has_reports ? double(mapping.size()) : counters.value("keyframes_inserted", 0.0));
    const auto& loop_closing = jsonAt(run->timings, {"loop_closing"});
    for (const double ms : collect(jsonAt(loop_closing, {"per_keyframe"}), "total_ms"))
      place_recognition_ms.push_back(ms);
    const auto& run_loops = jsonAt(loop_closing, {"loops"});
    for (const auto& loop : run_loops) {
      correction_ms.push_back(loop["total_ms"]);
      essential_graph_ms.push_back(loop["essential_graph_ms"]);
      global_adjustment_ms.push_back(loop["global_adjustment_ms"]);
    }
    loops.push_back(has_reports ? double(run_loops.size()) : counters.value("loops_closed", 0.0));
    dropped.push_back(double(run->framesDropped()));
    lost.push_back(double(run->frames_lost));
    with_pose.push_back(double(run->frames_with_pose));
    fps.push_back(run->fps);
    if (run->timings.contains("keyframes")) map_keyframes.push_back(run->timings["keyframes"]);
    if (run->timings.contains("map_points")) map_landmarks.push_back(run->timings["map_points"]);
    for (const auto& p : run->processes)
      processes[p.name].push_back(processJson(p));
  }
  for (const auto& [stage, samples] : pooled)
    aggregate["latency_ms"][stage] = summaryOf(samples);
  aggregate["frames"] = {
      {"expected", runs.empty() ? 0 : runs.front().frames_expected},
      {"dropped_median", number(medianOf(dropped))},
      {"dropped_max", dropped.empty() ? nlohmann::json()
                                      : nlohmann::json(*std::max_element(dropped.begin(), dropped.end()))},
      {"lost_median", number(medianOf(lost))},
      {"with_pose_median", number(medianOf(with_pose))},
      {"fps_median", number(medianOf(fps))}};
  aggregate["mapping"] = {{"per_keyframe_reports", per_keyframe_reports},
                          {"keyframes_median", number(medianOf(keyframes))},
                          {"keyframe_ms", summaryOf(mapping_ms)},
                          {"keyframe_cpu_ms", summaryOf(mapping_cpu_ms)},
                          {"bundle_adjustment_ms", summaryOf(bundle_adjustment_ms)}};
  aggregate["loop_closing"] = {{"place_recognition_ms", summaryOf(place_recognition_ms)},
                               {"loops_median", number(medianOf(loops))},
                               {"correction_ms", summaryOf(correction_ms)},
                               {"essential_graph_ms", summaryOf(essential_graph_ms)},
                               {"global_adjustment_ms", summaryOf(global_adjustment_ms)}};
  nlohmann::json resources = nlohmann::json::array();
  for (const auto& [name, records] : processes) {
    const std::vector<double> peak = collect(records, "peak_rss_mib");
    resources.push_back({{"name", name},
                         {"cpu_s_median", number(medianOf(collect(records, "cpu_s")))},
                         {"cpu_load_cores_median", number(medianOf(collect(records, "cpu_load_cores")))},
                         {"peak_rss_mib_median", number(medianOf(collect(records, "peak_rss_mib")))},
                         {"peak_rss_mib_max", number(*std::max_element(peak.begin(), peak.end()))}});
  }
  aggregate["resources"] = resources;
  aggregate["compute"] = computeJson(succeeded);
  // The map at the end of the run, as timings.json counts it.
  aggregate["map"] = {{"keyframes_median", number(medianOf(map_keyframes))},
                      {"landmarks_median", number(medianOf(map_landmarks))}};
  const nlohmann::json memory = memoryJson(succeeded);
  if (!memory.is_null()) aggregate["memory"] = memory;
  const int median = medianRun(runs);
  nlohmann::json map_size = nlohmann::json::array();
  if (median >= 0)
    for (const auto& m : jsonAt(runs[median].timings, {"mapping", "per_keyframe"}))
      map_size.push_back(
          {{"stamp", m["stamp"]}, {"keyframes", m["map_keyframes"]}, {"landmarks", m["map_landmarks"]}});
  aggregate["map_size_over_time"] = map_size;
  return aggregate;
}

std::size_t succeededRuns(const std::vector<RunFigures>& runs) {
  return std::count_if(runs.begin(), runs.end(), [](const RunFigures& run) { return run.succeeded; });
}

// One composition's entry in report["comparison"]: its config, the folder of its runs, their figures, and
// the process that ran its pipeline (modslam_run in process, modslamd over DDS), whose memory is compared.
nlohmann::json compositionJson(const char* label, const std::filesystem::path& config,
                               const std::string& composition, const std::string& runs_folder,
                               const std::vector<RunFigures>& runs) {
  nlohmann::json runs_json = nlohmann::json::array();
  for (const auto& run : runs)
    runs_json.push_back(runJson(run));
  nlohmann::json aggregate = aggregateRuns(runs);
  nlohmann::json pipeline_process;
  for (const auto& process : aggregate["resources"])
    if (process["name"] == "modslam_run" || process["name"] == "modslamd") pipeline_process = process;
  return {{"label", label},
          {"config", config.string()},
          {"composition", composition},
          {"runs_folder", runs_folder},
          {"runs_succeeded", succeededRuns(runs)},
          {"median_run", medianRun(runs)},
          {"pipeline_process", pipeline_process},
          {"runs", runs_json},
          {"aggregate", std::move(aggregate)}};
}

}  // namespace

int medianRun(const std::vector<RunFigures>& runs) {
  std::vector<std::pair<double, int>> ranked;
  int first_success = -1;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    if (!runs[i].succeeded) continue;
    if (first_success < 0) first_success = int(i);
    if (runs[i].final_accuracy) ranked.emplace_back(runs[i].final_accuracy->ate_m.rmse, int(i));
  }
  if (ranked.empty()) return first_success;
  std::sort(ranked.begin(), ranked.end());
  return ranked[(ranked.size() - 1) / 2].second;
}

nlohmann::json referenceValuesFor(const std::filesystem::path& file, const std::filesystem::path& dataset) {
  nlohmann::json out = nlohmann::json::array();
  if (file.empty() || !std::filesystem::exists(file)) return out;
  const std::string name = std::filesystem::weakly_canonical(dataset).filename().string();
  try {
    const YAML::Node root = YAML::LoadFile(file.string());
    if (!root["references"].IsSequence())
      throw std::runtime_error(file.string() + ": `references` must be a list");
    for (const auto& entry : root["references"]) {
      if (entry["dataset"].as<std::string>() != name) continue;
      nlohmann::json j = {{"system", entry["system"].as<std::string>()},
                          {"source", entry["source"].as<std::string>()}};
      for (const char* key : {"ate_rmse_cm", "tracking_median_ms", "ms_per_frame", "mapping_mean_ms"})
        if (entry[key]) j[key] = entry[key].as<double>();
      out.push_back(j);
    }
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(file.string() + ": " + e.what());
  }
  return out;
}

nlohmann::json benchmarkReport(const BenchmarkInputs& inputs) {
  const Dataset& dataset = *inputs.dataset;
  const BenchmarkSettings& settings = inputs.settings;
  nlohmann::json report;
  report["generated"] = utcNow();
  report["machine"] = machine();
  report["dataset"] = {
      {"path", std::filesystem::weakly_canonical(settings.dataset).string()},
      {"name", std::filesystem::weakly_canonical(settings.dataset).filename().string()},
      {"kind", dataset.kind()},
      {"sensor", std::holds_alternative<StereoCalibration>(dataset.calibration()) ? "stereo" : "rgbd"},
      {"frames", dataset.size()},
      {"ground_truth_poses", dataset.groundTruth().size()}};
  report["settings"] = {{"config", settings.config.string()},       {"composition", inputs.composition},
                        {"mode", benchmarkModeName(settings.mode)}, {"runs", settings.runs},
                        {"pacing", pacingName(settings.pacing)},    {"max_frames", settings.max_frames}};

  nlohmann::json runs = nlohmann::json::array();
  for (const auto& run : inputs.runs)
    runs.push_back(runJson(run));
  report["runs"] = runs;
  report["runs_succeeded"] = succeededRuns(inputs.runs);
  report["median_run"] = medianRun(inputs.runs);
  report["aggregate"] = aggregateRuns(inputs.runs);
  const nlohmann::json& aggregate = report["aggregate"];

  // Like with like: a frame-to-frame odometry is compared with the poses modslam published at frame rate
  // (online), not with the trajectory re-expressed after loop closure (final, shown beside); its time per
  // frame with tracking's latency, and its CPU per frame with the CPU of all of modslam's threads.
  const nlohmann::json& modslam_online = aggregate["accuracy"]["online"];
  const nlohmann::json& modslam_final = aggregate["accuracy"]["final"];
  const nlohmann::json modslam_cpu_per_frame = aggregate["compute"]["cpu_ms_per_frame"];
  const nlohmann::json tracking_p50 = aggregate["latency_ms"].contains("tracking")
                                          ? aggregate["latency_ms"]["tracking"]["p50_ms"]
                                          : nlohmann::json();
  nlohmann::json baselines = nlohmann::json::array();
  for (const auto& b : inputs.baselines) {
    nlohmann::json j = {{"name", odometryBaselineName(b.run.kind)},
                        {"frames", b.run.frames},
                        {"failures", b.run.failures},
                        {"cpu_s", b.run.cpu_seconds},
                        {"frame_ms", summaryOf(b.run.frame_ms)}};
    if (b.accuracy) j["accuracy"] = toJson(*b.accuracy);
    if (!b.note.empty()) j["accuracy_note"] = b.note;
    if (modslam_online.is_object() && b.accuracy) {
      j["ratio"]["ate_rmse"] = number(ratio(modslam_online["ate_rmse_m"], j["accuracy"]["ate_rmse_m"]));
      j["ratio"]["rpe_trans_rmse"] =
          number(ratio(modslam_online["rpe_trans_rmse_m"], j["accuracy"]["rpe_trans_rmse_m"]));
    }
    if (modslam_final.is_object() && b.accuracy)
      j["ratio"]["final_ate_rmse"] = number(ratio(modslam_final["ate_rmse_m"], j["accuracy"]["ate_rmse_m"]));
    j["cpu_ms_per_frame"] =
        b.run.frames > 0 ? nlohmann::json(1000 * b.run.cpu_seconds / b.run.frames) : nullptr;
    j["ratio"]["time_per_frame_p50"] = number(ratio(tracking_p50, j["frame_ms"]["p50_ms"]));
    j["ratio"]["cpu_per_frame"] = number(ratio(modslam_cpu_per_frame, j["cpu_ms_per_frame"]));
    baselines.push_back(j);
  }
  report["baselines"] = baselines;
  if (!inputs.baseline_note.empty()) report["baseline_note"] = inputs.baseline_note;
  report["references"] = inputs.references;
  report["plots"] = inputs.plots;
  if (inputs.compared) {
    const ComparedComposition& b = *inputs.compared;
    report["settings"]["compare_config"] = b.config.string();
    const nlohmann::json compositions = {
        compositionJson("A", settings.config, inputs.composition, settings.runs_folder, inputs.runs),
        compositionJson("B", b.config, b.composition, b.runs_folder, b.runs)};
    report["comparison"] = {{"compositions", compositions},
                            {"rows", compositionRows(compositions[0], compositions[1])}};
  }
  return report;
}

}  // namespace modslam
