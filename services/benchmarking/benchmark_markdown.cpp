#include "services/benchmarking/benchmark_markdown.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <vector>

#include "services/benchmarking/run_figures.hpp"

namespace modslam {

namespace {

using nlohmann::json;

// `value` (a JSON number, or missing / null) times `scale`, with `digits` decimals; "-" when absent.
std::string show(const json& value, double scale = 1.0, int digits = 2) {
  if (!value.is_number()) return "-";
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", digits, value.get<double>() * scale);
  return text;
}

// Two significant digits, so that a ratio far below 1 (x0.0029) still reads as a number.
std::string ratioText(const json& r) {
  if (!r.is_number()) return "-";
  char text[32];
  std::snprintf(text, sizeof text, "×%.2g", r.get<double>());
  return text;
}

void accuracyTable(std::ostringstream& md, const json& report) {
  const json& final = jsonAt(report, {"aggregate", "accuracy", "final"});
  const json& online = jsonAt(report, {"aggregate", "accuracy", "online"});
  const json& latency = jsonAt(report, {"aggregate", "latency_ms"});
  const json& baselines = report["baselines"];
  const json& references = report["references"];

  // Online first: it is what a frame-to-frame baseline is compared with (the ratio); final is beside it.
  md << "| figure | **modslam** (online, as published) | modslam (final, after loop closure) |";
  for (const auto& b : baselines)
    md << ' ' << b["name"].get<std::string>() << " | ratio |";
  for (const auto& r : references)
    md << " published: " << r["system"].get<std::string>() << " |";
  md << "\n|---|---|---|";
  for (std::size_t i = 0; i < baselines.size(); ++i)
    md << "---|---|";
  for (std::size_t i = 0; i < references.size(); ++i)
    md << "---|";
  md << '\n';

  struct Row {
    const char* label;
    const char* key;
    double scale;
    int digits;
    const char* ratio_key;  // in a baseline's "ratio", or nullptr
    const char* reference_key;
  };
  const Row rows[] = {
      {"ATE RMSE (cm)", "ate_rmse_m", 100, 2, "ate_rmse", "ate_rmse_cm"},
      {"ATE median (cm)", "ate_median_m", 100, 2, nullptr, nullptr},
      {"ATE max (cm)", "ate_max_m", 100, 2, nullptr, nullptr},
      {"RPE(1 s) translation RMSE (cm)", "rpe_trans_rmse_m", 100, 2, "rpe_trans_rmse", nullptr},
      {"RPE(1 s) rotation RMSE (deg)", "rpe_rot_rmse_deg", 1, 3, nullptr, nullptr},
      {"matched poses", "matched_poses", 1, 0, nullptr, nullptr},
  };
  for (const Row& row : rows) {
    md << "| " << row.label << " | **" << show(jsonAt(online, {row.key}), row.scale, row.digits) << "** | "
       << show(jsonAt(final, {row.key}), row.scale, row.digits) << " |";
    for (const auto& b : baselines)
      md << ' ' << show(jsonAt(b, {"accuracy", row.key}), row.scale, row.digits) << " | "
         << (row.ratio_key ? ratioText(jsonAt(b, {"ratio", row.ratio_key})) : std::string()) << " |";
    for (const auto& r : references)
      md << ' ' << (row.reference_key ? show(jsonAt(r, {row.reference_key}), 1, 1) : std::string()) << " |";
    md << '\n';
  }
  for (const char* percentile : {"p50_ms", "p99_ms"}) {
    md << "| time per frame " << std::string(percentile, 3) << " (ms; modslam: tracking thread) | **"
       << show(jsonAt(latency, {"tracking", percentile})) << "** | |";
    for (const auto& b : baselines)
      md << ' ' << show(jsonAt(b, {"frame_ms", percentile})) << " | "
         << (std::string(percentile) == "p50_ms" ? ratioText(jsonAt(b, {"ratio", "time_per_frame_p50"})) : "")
         << " |";
    for (const auto& r : references)
      md << ' '
         << (std::string(percentile) == "p50_ms"
                 ? show(r.contains("tracking_median_ms") ? r["tracking_median_ms"]
                                                         : jsonAt(r, {"ms_per_frame"}),
                        1, 1)
                 : std::string())
         << " |";
    md << '\n';
  }
  md << "| CPU per frame (ms; modslam: all threads' compute) | **"
     << show(jsonAt(report, {"aggregate", "compute", "cpu_ms_per_frame"})) << "** | |";
  for (const auto& b : baselines)
    md << ' ' << show(jsonAt(b, {"cpu_ms_per_frame"})) << " | "
       << ratioText(jsonAt(b, {"ratio", "cpu_per_frame"})) << " |";
  for (std::size_t i = 0; i < references.size(); ++i)
    md << " |";
  md << '\n';
  for (const auto& b : baselines)
    md << "\nFinal (after loop closure) ATE against " << b["name"].get<std::string>() << ": "
       << ratioText(jsonAt(b, {"ratio", "final_ate_rmse"})) << ".";
  if (!baselines.empty()) md << '\n';
}

void latencyTable(std::ostringstream& md, const json& latency) {
  md << "| stage | covers | p50 | p90 | p99 | max | frames |\n|---|---|---|---|---|---|---|\n";
  for (const auto& stage : reportedStages()) {
    const json& s = jsonAt(latency, {stage.name});
    if (!s.is_object()) continue;
    md << "| " << stage.name << " | " << stage.covers << " | " << show(s["p50_ms"]) << " | "
       << show(s["p90_ms"]) << " | " << show(s["p99_ms"]) << " | " << show(s["max_ms"]) << " | "
       << show(s["count"], 1, 0) << " |\n";
  }
}

// How a comparison row's unit is shown: metres as cm, counts (medians over runs) without decimals unless a
// median falls between two runs' counts.
struct UnitDisplay {
  const char* suffix;
  double scale;
  int digits;
  bool count = false;
};

UnitDisplay unitDisplay(const std::string& unit) {
  if (unit == "m") return {" (cm)", 100, 2};
  if (unit == "deg") return {" (deg)", 1, 3};
  if (unit == "ms") return {" (ms)", 1, 2};
  if (unit == "s") return {" (s)", 1, 1};
  if (unit == "MiB") return {" (MiB)", 1, 0};
  if (unit == "fps") return {" (fps)", 1, 1};
  return {"", 1, 0, true};
}

std::string comparisonCell(const json& value, const json& not_applicable, const UnitDisplay& display,
                           std::vector<std::string>& reasons) {
  if (not_applicable.is_string()) {
    auto it = std::find(reasons.begin(), reasons.end(), not_applicable.get<std::string>());
    if (it == reasons.end()) it = reasons.insert(reasons.end(), not_applicable.get<std::string>());
    return "n/a [" + std::to_string(it - reasons.begin() + 1) + "]";
  }
  const bool fractional_count =
      display.count && value.is_number() && value.get<double>() != std::floor(value.get<double>());
  return show(value, display.scale, fractional_count ? 1 : display.digits);
}

std::string compositionName(const json& entry) {
  return entry["label"].get<std::string>() + ": " + entry["composition"].get<std::string>();
}

// The two compositions' figures side by side (report["comparison"], benchmark_comparison.hpp).
void comparisonSection(std::ostringstream& md, const json& report) {
  const json& compositions = report["comparison"]["compositions"];
  md << "## Compositions side by side\n\n";
  for (const auto& c : compositions) {
    md << "- **" << compositionName(c) << "**: config `" << c["config"].get<std::string>() << "`, runs in `"
       << c["runs_folder"].get<std::string>() << "/`, " << c["runs_succeeded"] << " of " << c["runs"].size()
       << " succeeded; final ATE RMSE per run (cm):";
    for (const auto& run : c["runs"])
      md << ' ' << show(jsonAt(run, {"accuracy", "final", "ate_rmse_m"}), 100);
    md << ".\n";
  }
  md << "\nThe runs alternated (A, B, A, B, ...) over the same frames, so both met the machine's load alike; "
        "B / A compares like with like, and holds where absolute speeds differ between sessions (below 1: B "
        "is more accurate, faster or smaller). Medians over each composition's runs; latencies pooled over "
        "their frames, per-iteration times over their keyframes or memory iterations. *n/a*: the composition "
        "has no such figure (reason below the table); *-*: not measured, or nothing to measure (no loop to "
        "correct).\n\n";
  md << "| | figure | **" << compositionName(compositions[0]) << "** | **" << compositionName(compositions[1])
     << "** | B / A |\n|---|---|---|---|---|\n";
  std::vector<std::string> reasons;
  std::string section;
  for (const auto& row : report["comparison"]["rows"]) {
    const UnitDisplay display = unitDisplay(row["unit"]);
    md << "| " << (row["section"] != section ? row["section"].get<std::string>() : "") << " | "
       << row["figure"].get<std::string>() << display.suffix << " | "
       << comparisonCell(row["values"][0], row["not_applicable"][0], display, reasons) << " | "
       << comparisonCell(row["values"][1], row["not_applicable"][1], display, reasons) << " | "
       << (row.contains("ratio_b_over_a") ? ratioText(row["ratio_b_over_a"]) : "") << " |\n";
    section = row["section"];
  }
  md << '\n';
  for (std::size_t i = 0; i < reasons.size(); ++i)
    md << "[" << i + 1 << "] " << reasons[i] << ".\n";
  for (const auto& c : compositions) {
    const json& phases = jsonAt(c, {"aggregate", "memory", "phase_ms"});
    if (!phases.is_object()) continue;
    md << "\n" << compositionName(c) << ", memory iteration phases, p50 / p99 (ms):";
    for (const auto& [phase, summary] : phases.items())
      md << ' ' << phase.substr(0, phase.size() - 3) << ' ' << show(summary["p50_ms"]) << " / "
         << show(summary["p99_ms"]) << ';';
    md << '\n';
  }
  md << "\nThe sections below are composition A's (`--config`); B's per-run figures are in report.json "
        "(`comparison.compositions[1]`).\n\n";
}

std::string distribution(const json& s) {
  if (!s.is_object() || !s["count"].is_number() || s["count"].get<double>() == 0) return "none";
  return "mean " + show(s["mean_ms"], 1, 1) + ", p50 " + show(s["p50_ms"], 1, 1) + ", p90 " +
         show(s["p90_ms"], 1, 1) + ", p99 " + show(s["p99_ms"], 1, 1) + ", max " + show(s["max_ms"], 1, 1) +
         " ms (" + show(s["count"], 1, 0) + ")";
}

// What the report's pacing means for its figures (docs/benchmarks.md, "Pacing").
std::string pacingDescription(const json& settings) {
  const std::string pacing = settings["pacing"];
  if (pacing == "realtime")
    return "frames at the recorded rate into the live input queue, as a live camera delivers them (a stage "
           "too slow drops frames)";
  if (pacing == "paced")
    return "frames at the recorded rate, the reader waiting instead of dropping (every frame tracked)";
  return "frames as fast as tracking takes them (fps is the throughput; mapping and loop closing may see "
         "fewer keyframes than a live camera gives them)";
}

}  // namespace

std::string benchmarkMarkdown(const json& report) {
  std::ostringstream md;
  const json& dataset = report["dataset"];
  const json& settings = report["settings"];
  const json& aggregate = report["aggregate"];
  const int runs = settings["runs"];
  md << "# modslam benchmark: " << dataset["name"].get<std::string>() << "\n\n";
  md << "Measured " << report["generated"].get<std::string>() << " on "
     << report["machine"]["cpu"].get<std::string>() << " (" << report["machine"]["cores"] << " cores, "
     << report["machine"]["kernel"].get<std::string>() << ").\n\n";
  md << "- Dataset `" << dataset["path"].get<std::string>() << "`: " << dataset["kind"].get<std::string>()
     << ", " << dataset["sensor"].get<std::string>() << ", " << dataset["frames"] << " frames, "
     << dataset["ground_truth_poses"] << " ground-truth poses.\n";
  md << "- Config `" << settings["config"].get<std::string>() << "`; mode **"
     << settings["mode"].get<std::string>() << "** ("
     << (settings["mode"] == "dds"
             ? "modslam_play -> modslamd -> modslam_record, three processes over Fast DDS"
             : "modslam_run: the three thread groups in one process")
     << "); pacing **" << settings["pacing"].get<std::string>() << "**: " << pacingDescription(settings)
     << ".\n";
  md << "- " << runs << " runs, " << report["runs_succeeded"] << " succeeded; the plots show run "
     << report["median_run"] << " (median final ATE). How each figure is measured: docs/benchmarks.md.\n\n";
  if (report.contains("comparison")) comparisonSection(md, report);

  md << "## Accuracy and time per frame\n\n";
  md << "modslam: median over the runs of each figure. *Final* is every frame re-expressed through the final "
        "map (after local BA and loop closing; the trajectory ORB-SLAM2 saves); *online* is each pose as it "
        "was published"
     << (settings["mode"] == "dds" ? " and received by the subscriber" : "")
     << ". ATE after rigid alignment, "
     << "RPE over 1 s, TUM definitions.\n";
  if (!report["baselines"].empty())
    md << "Baselines: OpenCV 4.6 odometry chained frame to frame over the same frames, run once "
          "(deterministic, "
          "unpaced, on OpenCV's own thread pool); ratio = modslam / baseline (below 1: modslam is better or "
          "faster), like with like: modslam's online poses against the baseline's frame-to-frame ones, "
          "tracking's time per frame against the baseline's, and the CPU of all of modslam's threads per "
          "frame against the baseline's CPU per frame. The final trajectory's ratio is given below the "
          "table.\n";
  if (report.contains("baseline_note"))
    md << "Baselines: " << report["baseline_note"].get<std::string>() << "\n";
  if (!report["references"].empty())
    md << "Columns headed *published* are reference values from elsewhere, NOT measured in this run (source "
          "below).\n";
  md << '\n';
  accuracyTable(md, report);
  const json& per_run = jsonAt(aggregate, {"accuracy", "final", "ate_rmse_m_per_run"});
  if (per_run.is_array()) {
    md << "\nFinal ATE RMSE per run (cm):";
    for (const auto& v : per_run)
      md << ' ' << show(v, 100);
    md << '\n';
  }
  for (const auto& r : report["references"])
    md << "\n*published: " << r["system"].get<std::string>() << "*: " << r["source"].get<std::string>()
       << '\n';

  md << "\n## Latency per stage (ms)\n\nPooled over every frame of every successful run; host monotonic "
        "clock.\n\n";
  latencyTable(md, aggregate["latency_ms"]);

  const json& frames = aggregate["frames"];
  md << "\n## Frames\n\n| figure | median over runs |\n|---|---|\n";
  md << "| frames fed | " << frames["expected"] << " |\n";
  md << "| dropped (no result; max over runs " << show(frames["dropped_max"], 1, 0) << ") | "
     << show(frames["dropped_median"], 1, 0) << " |\n";
  md << "| lost (a result without a pose) | " << show(frames["lost_median"], 1, 0) << " |\n";
  md << "| achieved fps | " << show(frames["fps_median"], 1, 1) << " |\n";

  const json& mapping = aggregate["mapping"];
  const json& loop_closing = aggregate["loop_closing"];
  md << "\n## Mapping and loop closing\n\n";
  if (!mapping.value("per_keyframe_reports", true))
    md << "- Over DDS: mapping's and loop closing's per-keyframe reports are not on modslamd's topics, so "
          "their times are not measured here (`--mode inprocess` measures them); the keyframe and loop "
          "counts are the daemon's last status.\n";
  md << "- Keyframes mapped per run: " << show(mapping["keyframes_median"], 1, 0) << " (median).\n";
  md << "- Mapping time per keyframe (wall): " << distribution(mapping["keyframe_ms"])
     << "; its thread's CPU: " << distribution(mapping["keyframe_cpu_ms"]) << ".\n";
  md << "- Local BA: " << distribution(mapping["bundle_adjustment_ms"]) << ".\n";
  md << "- Place recognition per keyframe: " << distribution(loop_closing["place_recognition_ms"]) << ".\n";
  md << "- Loops closed per run: " << show(loop_closing["loops_median"], 1, 0)
     << " (median). Per correction (verification + fusion + essential graph): "
     << distribution(loop_closing["correction_ms"])
     << "; essential graph: " << distribution(loop_closing["essential_graph_ms"])
     << "; global BA after it: " << distribution(loop_closing["global_adjustment_ms"]) << ".\n";
  for (const auto& run : report["runs"])
    for (const auto& loop : jsonAt(run, {"loop_closing", "loops"}))
      md << "  - run " << run["index"] << ": at " << show(loop["stamp"]) << " s, keyframe "
         << loop["keyframe"] << " <-> " << loop["loop_keyframe"] << ", " << loop["inliers"]
         << " inliers, moved " << show(loop["correction_m"], 100, 1) << " cm / "
         << show(loop["correction_deg"]) << " deg, " << show(loop["total_ms"], 1, 1) << " ms\n";

  const json& map_size = aggregate["map_size_over_time"];
  if (!map_size.empty()) {
    md << "\n## Map size over time (run " << report["median_run"]
       << ")\n\n| time (s) | keyframes | landmarks |\n|---|---|---|\n";
    const std::size_t n = map_size.size();
    for (const std::size_t i : {n / 4, n / 2, 3 * n / 4, n - 1})
      md << "| " << show(map_size[i]["stamp"]) << " | " << map_size[i]["keyframes"] << " | "
         << map_size[i]["landmarks"] << " |\n";
  }

  md << "\n## Resources\n\nPer process, from wait4(): CPU = user + system time; load = CPU / wall (cores "
        "busy); "
        "peak RSS = ru_maxrss.\n\n| process | CPU (s) | load (cores) | peak RSS (MiB), median | max |\n"
        "|---|---|---|---|---|\n";
  for (const auto& p : aggregate["resources"])
    md << "| " << p["name"].get<std::string>() << " | " << show(p["cpu_s_median"], 1, 1) << " | "
       << show(p["cpu_load_cores_median"]) << " | " << show(p["peak_rss_mib_median"], 1, 0) << " | "
       << show(p["peak_rss_mib_max"], 1, 0) << " |\n";
  for (const auto& b : report["baselines"])
    md << "| " << b["name"].get<std::string>() << " (in modslam_bench) | " << show(b["cpu_s"], 1, 1)
       << " | | | |\n";

  md << "\n## Per run\n\n| run | status | final ATE (cm) | online ATE (cm) | end-to-end p50 / p99 (ms) | fps "
        "| "
        "dropped | lost | keyframes | loops |\n|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& run : report["runs"]) {
    const std::string e2e = settings["mode"] == "dds" ? "publish_to_receive" : "end_to_end";
    md << "| " << run["index"] << " | "
       << (run["succeeded"].get<bool>() ? std::string("ok")
                                        : "failed: " + run.value("failure", std::string()))
       << " | " << show(jsonAt(run, {"accuracy", "final", "ate_rmse_m"}), 100) << " | "
       << show(jsonAt(run, {"accuracy", "online", "ate_rmse_m"}), 100) << " | "
       << show(jsonAt(run, {"latency_ms", e2e.c_str(), "p50_ms"})) << " / "
       << show(jsonAt(run, {"latency_ms", e2e.c_str(), "p99_ms"})) << " | "
       << show(jsonAt(run, {"frames", "fps"}), 1, 1) << " | "
       << show(jsonAt(run, {"frames", "dropped"}), 1, 0) << " | "
       << show(jsonAt(run, {"frames", "lost"}), 1, 0) << " | "
       << show(jsonAt(run, {"mapping", "keyframes"}), 1, 0) << " | "
       << (run.contains("loop_closing") ? std::to_string(run["loop_closing"]["loops"].size()) : "-")
       << " |\n";
  }

  if (!report["plots"].empty()) {
    md << "\n## Plots\n\n";
    for (const auto& plot : report["plots"])
      md << "![" << plot.get<std::string>() << "](" << plot.get<std::string>() << ")\n\n";
  }
  return md.str();
}

std::string benchmarkSummary(const json& report) {
  std::ostringstream out;
  const json& online = jsonAt(report, {"aggregate", "accuracy", "online"});
  const json& final = jsonAt(report, {"aggregate", "accuracy", "final"});
  const json& latency = jsonAt(report, {"aggregate", "latency_ms"});
  char line[256];
  out << "modslam " << report["settings"]["mode"].get<std::string>() << ", pacing "
      << report["settings"]["pacing"].get<std::string>() << "\n";
  std::snprintf(line, sizeof line, "%-34s %12s", "", "modslam");
  out << line;
  for (const auto& b : report["baselines"]) {
    std::snprintf(line, sizeof line, " %26s", b["name"].get<std::string>().c_str());
    out << line;
  }
  out << '\n';
  const auto row = [&](const char* label, const json& ours, const char* baseline_key, const char* ratio_key,
                       double scale, int digits) {
    std::snprintf(line, sizeof line, "%-34s %12s", label, show(ours, scale, digits).c_str());
    out << line;
    for (const auto& b : report["baselines"]) {
      const std::string key = baseline_key;
      const json& theirs = key == "frame_ms"           ? jsonAt(b, {"frame_ms", "p50_ms"})
                           : key == "cpu_ms_per_frame" ? jsonAt(b, {"cpu_ms_per_frame"})
                                                       : jsonAt(b, {"accuracy", baseline_key});
      const std::string cell =
          show(theirs, scale, digits) + " (" + ratioText(jsonAt(b, {"ratio", ratio_key})) + ")";
      std::snprintf(line, sizeof line, " %26s", cell.c_str());
      out << line;
    }
    out << '\n';
  };
  row("ATE RMSE, online (cm)", jsonAt(online, {"ate_rmse_m"}), "ate_rmse_m", "ate_rmse", 100, 2);
  row("ATE RMSE, final (cm)", jsonAt(final, {"ate_rmse_m"}), "ate_rmse_m", "final_ate_rmse", 100, 2);
  row("RPE(1 s) translation, online (cm)", jsonAt(online, {"rpe_trans_rmse_m"}), "rpe_trans_rmse_m",
      "rpe_trans_rmse", 100, 2);
  row("time per frame p50 (ms)", jsonAt(latency, {"tracking", "p50_ms"}), "frame_ms", "time_per_frame_p50", 1,
      2);
  row("CPU per frame (ms, all threads)", jsonAt(report, {"aggregate", "compute", "cpu_ms_per_frame"}),
      "cpu_ms_per_frame", "cpu_per_frame", 1, 2);
  const bool dds = report["settings"]["mode"] == "dds";
  const json& e2e = jsonAt(latency, {dds ? "publish_to_receive" : "end_to_end"});
  out << (dds ? "publish -> pose received" : "frame in -> pose out") << " (ms): p50 "
      << show(jsonAt(e2e, {"p50_ms"})) << ", p90 " << show(jsonAt(e2e, {"p90_ms"})) << ", p99 "
      << show(jsonAt(e2e, {"p99_ms"})) << ", max " << show(jsonAt(e2e, {"max_ms"})) << "; fps "
      << show(jsonAt(report, {"aggregate", "frames", "fps_median"}), 1, 1) << ", dropped "
      << show(jsonAt(report, {"aggregate", "frames", "dropped_median"}), 1, 0) << "\n";
  if (report.contains("baseline_note"))
    out << "baselines: " << report["baseline_note"].get<std::string>() << "\n";
  if (report.contains("comparison")) {
    const json& compositions = report["comparison"]["compositions"];
    std::snprintf(line, sizeof line, "\n%-58s %14s %14s %8s\n", "", compositionName(compositions[0]).c_str(),
                  compositionName(compositions[1]).c_str(), "B / A");
    out << line;
    std::vector<std::string> reasons;
    for (const auto& row : report["comparison"]["rows"]) {
      const UnitDisplay display = unitDisplay(row["unit"]);
      const std::string figure = row["figure"].get<std::string>() + display.suffix;
      std::snprintf(line, sizeof line, "%-58s %14s %14s %8s\n", figure.c_str(),
                    comparisonCell(row["values"][0], row["not_applicable"][0], display, reasons).c_str(),
                    comparisonCell(row["values"][1], row["not_applicable"][1], display, reasons).c_str(),
                    row.contains("ratio_b_over_a") ? ratioText(row["ratio_b_over_a"]).c_str() : "");
      out << line;
    }
    for (std::size_t i = 0; i < reasons.size(); ++i)
      out << "[" << i + 1 << "] " << reasons[i] << "\n";
  }
  return out.str();
}

}  // namespace modslam
