#include "services/benchmarking/benchmark_plots.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "services/reporting/chart.hpp"
#include "services/reporting/latency_statistics.hpp"

namespace modslam {

namespace {

// For the plots made of two stacked charts.
void writePng(const std::filesystem::path& path, const cv::Mat& image) {
  if (!cv::imwrite(path.string(), image)) throw std::runtime_error("cannot write " + path.string());
}

struct Plane {
  int u = 0, v = 1;  // the two axes of the ground truth with the largest extent
  std::string name() const { return std::string(1, "xyz"[u]) + "-" + std::string(1, "xyz"[v]); }
};

Plane widestPlane(const std::vector<AbsoluteError>& errors) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = Eigen::Vector3d::Constant(-INFINITY);
  for (const auto& e : errors) {
    lo = lo.cwiseMin(e.gt_position);
    hi = hi.cwiseMax(e.gt_position);
  }
  const Eigen::Vector3d extent = hi - lo;
  std::array<int, 3> axes = {0, 1, 2};
  std::sort(axes.begin(), axes.end(), [&](int a, int b) { return extent[a] > extent[b]; });
  return {std::min(axes[0], axes[1]), std::max(axes[0], axes[1])};
}

std::vector<cv::Point2d> projected(const std::vector<AbsoluteError>& errors, const Plane& plane,
                                   bool estimate) {
  std::vector<cv::Point2d> points;
  for (const auto& e : errors) {
    const Eigen::Vector3d& p = estimate ? e.est_position_aligned : e.gt_position;
    points.emplace_back(p[plane.u], p[plane.v]);
  }
  return points;
}

std::vector<cv::Point2d> errorOverTime(const std::vector<AbsoluteError>& errors, double start) {
  std::vector<cv::Point2d> points;
  for (const auto& e : errors)
    points.emplace_back(e.gt_stamp - start, 100 * e.error_m);
  return points;
}

struct Loop {
  double stamp;
  std::string label;
};

// The loops a run closed: the ORB-SLAM2-style composition's loop corrections, or the RTAB-Map-style
// composition's memory iterations that closed one.
std::vector<Loop> loopsOf(const RunFigures& run) {
  std::vector<Loop> loops;
  for (const auto& loop : jsonAt(run.timings, {"loop_closing", "loops"}))
    loops.push_back({loop["stamp"].get<double>(), "loop " + std::to_string(loop["keyframe"].get<long>()) +
                                                      "-" +
                                                      std::to_string(loop["loop_keyframe"].get<long>())});
  for (const auto& iteration : jsonAt(run.timings, {"memory", "per_iteration"}))
    if (iteration.value("loop_closed", false))
      loops.push_back({iteration["stamp"].get<double>(),
                       "loop " + std::to_string(iteration["location"].get<long>()) + "-" +
                           std::to_string(iteration["loop_location"].get<long>())});
  return loops;
}

// The compared composition's median run, when there is one with a final trajectory.
const RunFigures* comparedRun(const BenchmarkInputs& inputs) {
  if (!inputs.compared) return nullptr;
  const int median = medianRun(inputs.compared->runs);
  if (median < 0 || !inputs.compared->runs[median].final_accuracy) return nullptr;
  return &inputs.compared->runs[median];
}

// Nearest-rank percentile, for the histogram's clip (p99.9, which LatencySummary does not carry).
double percentile(std::vector<double> samples, double fraction) {
  if (samples.empty()) return 0;
  std::sort(samples.begin(), samples.end());
  return samples[std::min(samples.size() - 1, std::size_t(fraction * double(samples.size() - 1) + 0.5))];
}

void trajectoryPlots(const BenchmarkInputs& inputs, const RunFigures& run,
                     const std::filesystem::path& directory, std::vector<std::string>& files) {
  if (!run.final_accuracy) return;
  const auto& errors = run.final_accuracy->ate_errors;
  const Plane plane = widestPlane(errors);
  const double start = errors.empty() ? 0.0 : errors.front().gt_stamp;
  const std::string method =
      "modslam " + inputs.composition + " (final, run " + std::to_string(run.index) + ")";
  const RunFigures* compared = comparedRun(inputs);
  const std::string compared_method = compared ? "modslam " + inputs.compared->composition + " (final, run " +
                                                     std::to_string(compared->index) + ")"
                                               : std::string();

  LineChart top({.title = "Trajectory from above (" + plane.name() + " plane), aligned to ground truth",
                 .x_label = std::string(1, "xyz"[plane.u]) + " (m)",
                 .y_label = std::string(1, "xyz"[plane.v]) + " (m)",
                 .equal_axes = true});
  top.add({"ground truth", projected(errors, plane, false)});
  top.add({method, projected(errors, plane, true)});
  // Both compositions are aligned to the same ground truth, so their trajectories share the axes.
  if (compared) top.add({compared_method, projected(compared->final_accuracy->ate_errors, plane, true)});
  for (const auto& baseline : inputs.baselines)
    if (baseline.accuracy)
      top.add(
          {odometryBaselineName(baseline.run.kind), projected(baseline.accuracy->ate_errors, plane, true)});
  for (const Loop& loop : loopsOf(run)) {
    const auto nearest = std::min_element(errors.begin(), errors.end(), [&](const auto& a, const auto& b) {
      return std::abs(a.gt_stamp - loop.stamp) < std::abs(b.gt_stamp - loop.stamp);
    });
    if (nearest != errors.end())
      top.addPoint({nearest->est_position_aligned[plane.u], nearest->est_position_aligned[plane.v]},
                   loop.label);
  }
  top.save(directory / "trajectory_top.png");
  files.push_back("trajectory_top.png");

  // Two panels: every method on one scale, then modslam alone, whose centimetres a drifting baseline's
  // metres would flatten to a line at zero. Empty series keep each method's colour the same as in the top
  // view.
  const auto errorChart = [&](bool with_baselines) {
    LineChart chart({.title = with_baselines ? "Absolute trajectory error over time (after alignment)"
                                             : "The same, modslam alone",
                     .x_label = "time (s)",
                     .y_label = "ATE (cm)",
                     .height = 500,
                     .y_from_zero = true});
    chart.add({"", {}});
    chart.add({method, errorOverTime(errors, start)});
    if (compared) chart.add({compared_method, errorOverTime(compared->final_accuracy->ate_errors, start)});
    for (const auto& baseline : inputs.baselines)
      if (baseline.accuracy)
        chart.add({with_baselines ? odometryBaselineName(baseline.run.kind) : "",
                   with_baselines ? errorOverTime(baseline.accuracy->ate_errors, start)
                                  : std::vector<cv::Point2d>{}});
    if (run.online_accuracy)
      chart.add({"modslam " + inputs.composition + " (online, as published)",
                 errorOverTime(run.online_accuracy->ate_errors, start)});
    for (const Loop& loop : loopsOf(run))
      chart.addVerticalMarker(loop.stamp - start, loop.label);
    return chart.render();
  };
  cv::Mat panels = errorChart(true);
  if (!inputs.baselines.empty()) cv::vconcat(panels, errorChart(false), panels);
  writePng(directory / "trajectory_error.png", panels);
  files.push_back("trajectory_error.png");
}

// The RTAB-Map-style composition's memory over one run: working and long-term memory sizes, the
// vocabulary's words and the iteration time, with the loops closed marked.
void memoryPlot(const RunFigures& run, const std::string& composition, const std::string& file,
                const std::filesystem::path& directory, std::vector<std::string>& files) {
  const auto& iterations = jsonAt(run.timings, {"memory", "per_iteration"});
  if (iterations.empty()) return;
  const double start = iterations.front()["stamp"].get<double>();
  ChartSeries working{"working memory", {}}, long_term{"long-term memory", {}}, words{"vocabulary", {}},
      total{"iteration", {}};
  for (const auto& i : iterations) {
    const double t = i["stamp"].get<double>() - start;
    working.points.emplace_back(t, i["working_memory"].get<double>());
    long_term.points.emplace_back(t, i["long_term_memory"].get<double>());
    words.points.emplace_back(t, i.value("vocabulary_words", 0.0));
    total.points.emplace_back(t, i["total_ms"].get<double>());
  }
  const std::string title = "Memory over time (" + composition + ", run " + std::to_string(run.index) + ")";
  LineChart sizes(
      {.title = title, .x_label = "time (s)", .y_label = "locations", .height = 400, .y_from_zero = true});
  sizes.add(std::move(working));
  sizes.add(std::move(long_term));
  LineChart vocabulary({.x_label = "time (s)", .y_label = "words", .height = 300, .y_from_zero = true});
  vocabulary.add({"", {}});
  vocabulary.add({"", {}});
  vocabulary.add(std::move(words));
  LineChart time({.x_label = "time (s)",
                  .y_label = "iteration (ms)",
                  .height = 300,
                  .y_from_zero = true,
                  .line_thickness = 1});
  time.add({"", {}});
  time.add({"", {}});
  time.add({"", {}});
  time.add(std::move(total));
  for (const Loop& loop : loopsOf(run)) {
    sizes.addVerticalMarker(loop.stamp - start, "");
    time.addVerticalMarker(loop.stamp - start, "");
  }
  cv::Mat panels;
  cv::vconcat(std::vector<cv::Mat>{sizes.render(), vocabulary.render(), time.render()}, panels);
  writePng(directory / file, panels);
  files.push_back(file);
}

void latencyHistogram(const BenchmarkInputs& inputs, const std::filesystem::path& directory,
                      std::vector<std::string>& files) {
  const bool dds = inputs.settings.mode == BenchmarkMode::dds;
  std::map<std::string, std::vector<double>> pooled;
  for (const auto& run : inputs.runs)
    for (const auto& [stage, samples] : run.stage_ms)
      pooled[stage].insert(pooled[stage].end(), samples.begin(), samples.end());
  const std::string total = dds ? "publish_to_receive" : "end_to_end";
  if (pooled[total].empty()) return;
  // Clipped at the largest series' p99.9, so one outlier does not squeeze the rest into a few bins.
  double upper = percentile(pooled[total], 0.999);
  for (const auto& baseline : inputs.baselines)
    upper = std::max(upper, percentile(baseline.run.frame_ms, 0.999));
  HistogramChart histogram({.title = std::string("Latency over every frame of every run (") +
                                     (dds ? "sensor publish -> pose received" : "frame in -> pose out") + ")",
                            .x_label = "ms",
                            .y_label = "frames",
                            .y_from_zero = true},
                           60, upper);
  histogram.add(total, pooled[total]);
  for (const char* stage : {"tracking", "features"})
    if (!pooled[stage].empty()) histogram.add(stage, pooled[stage]);
  for (const auto& baseline : inputs.baselines)
    histogram.add(odometryBaselineName(baseline.run.kind) + " (per frame)", baseline.run.frame_ms);
  // The report's own percentiles, so the markers sit where report.md says.
  const LatencySummary summary = summarizeLatency(pooled[total]);
  histogram.addVerticalMarker(summary.p50, total + " p50");
  histogram.addVerticalMarker(summary.p99, total + " p99");
  histogram.save(directory / "latency_histogram.png");
  files.push_back("latency_histogram.png");
}

void stageTimings(const RunFigures& run, const std::filesystem::path& directory,
                  std::vector<std::string>& files) {
  const auto& frames = jsonAt(run.timings, {"frames"});
  if (frames.empty()) return;
  const double start = frames.front()["stamp"].get<double>();
  LineChart chart({.title = "Stage timings over the sequence (run " + std::to_string(run.index) + ")",
                   .x_label = "time (s)",
                   .y_label = "ms",
                   .y_from_zero = true,
                   .line_thickness = 1});
  for (const char* stage :
       {"features", "matching", "pose_optimisation", "local_map", "keyframe_decision", "tracking"}) {
    ChartSeries series{stage, {}};
    const std::string key = std::string(stage) + "_ms";
    for (const auto& frame : frames)
      if (frame.contains(key))
        series.points.emplace_back(frame["stamp"].get<double>() - start, frame[key].get<double>());
    chart.add(std::move(series));
  }
  for (const Loop& loop : loopsOf(run))
    chart.addVerticalMarker(loop.stamp - start, loop.label);
  chart.save(directory / "stage_timings.png");
  files.push_back("stage_timings.png");
}

void mapSize(const RunFigures& run, const std::filesystem::path& directory, std::vector<std::string>& files) {
  const auto& keyframes = jsonAt(run.timings, {"mapping", "per_keyframe"});
  const auto& frames = jsonAt(run.timings, {"frames"});
  if (keyframes.empty() || frames.empty()) return;
  const double start = frames.front()["stamp"].get<double>();
  ChartSeries landmarks{"landmarks", {}}, count{"keyframes", {}};
  for (const auto& k : keyframes) {
    const double t = k["stamp"].get<double>() - start;
    landmarks.points.emplace_back(t, k["map_landmarks"].get<double>());
    count.points.emplace_back(t, k["map_keyframes"].get<double>());
  }
  LineChart top({.title = "Map size over time (run " + std::to_string(run.index) + ")",
                 .x_label = "time (s)",
                 .y_label = "landmarks",
                 .height = 500,
                 .y_from_zero = true});
  top.add(std::move(landmarks));
  LineChart bottom({.x_label = "time (s)", .y_label = "keyframes", .height = 500, .y_from_zero = true});
  bottom.add({"", {}});  // second palette colour, as in the legend-less pair above
  bottom.add(std::move(count));
  for (const Loop& loop : loopsOf(run)) {
    top.addVerticalMarker(loop.stamp - start, loop.label);
    bottom.addVerticalMarker(loop.stamp - start, loop.label);
  }
  cv::Mat both;
  cv::vconcat(top.render(), bottom.render(), both);
  writePng(directory / "map_size.png", both);
  files.push_back("map_size.png");
}

}  // namespace

std::vector<std::string> writeBenchmarkPlots(const BenchmarkInputs& inputs,
                                             const std::filesystem::path& directory) {
  std::vector<std::string> files;
  const int median = medianRun(inputs.runs);
  if (median >= 0) trajectoryPlots(inputs, inputs.runs[median], directory, files);
  latencyHistogram(inputs, directory, files);
  if (median >= 0) {
    stageTimings(inputs.runs[median], directory, files);
    mapSize(inputs.runs[median], directory, files);
    memoryPlot(inputs.runs[median], inputs.composition, "memory.png", directory, files);
  }
  if (const RunFigures* compared = comparedRun(inputs))
    memoryPlot(*compared, inputs.compared->composition,
               files.back() == "memory.png" ? "memory_compared.png" : "memory.png", directory, files);
  return files;
}

}  // namespace modslam
