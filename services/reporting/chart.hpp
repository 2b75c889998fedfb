// Charts for modslam_bench's report: PNG plots (trajectory top view, error over time, latency histograms,
// stage timings over a sequence) from which a person sees at a glance what happened in a run.
//
// Design: a chart collects data (series of 2-D points, dashed vertical event markers, circled labelled
// points) and render() draws it in one pass with OpenCV (imgproc, anti-aliased); save() writes the PNG.
// The caller decides only the data and the words: layout (margins, 1-2-5 ticks, a legend above the plot
// so it never hides data), colours (Okabe-Ito, colour-blind safe, assigned by series index so a method keeps
// its colour across charts) and degenerate input (empty, single point, zero range, NaN/inf points skipped)
// are handled here. HistogramChart bins samples with computeHistogram() and draws the bins as outlined,
// translucent step areas on a LineChart, so both kinds share one renderer. niceTicks() and computeHistogram()
// are pure functions so they can be checked exactly.
#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace modslam {

// Every member of these structs has a default initializer, so designated initializers that omit some,
// e.g. LineChart({.title = "ATE", .y_from_zero = true}), compile cleanly under -Wextra (GCC warns otherwise).
struct ChartSeries {
  enum class Style {
    line,    // polyline; a NaN/inf point breaks it (a gap, not a jump to a neighbour)
    points,  // one dot per point
    area,    // outline plus a translucent fill down to y = 0, so overlaid histograms stay readable
  };
  std::string label{};  // empty: not listed in the legend
  std::vector<cv::Point2d> points{};
  Style style = Style::line;
};

struct ChartMarker {  // dashed vertical line across the plot: an event at time x, a percentile
  double x = 0;
  std::string label{};
};

struct ChartPoint {  // circled point with a label beside it: a loop closure on the trajectory
  cv::Point2d at{};
  std::string label{};
};

struct ChartOptions {
  std::string title{}, x_label{}, y_label{};
  int width = 1000, height = 700;
  // One data unit is as many pixels in x as in y, so trajectory shapes are not distorted.
  bool equal_axes = false;
  // y starts at 0 when the data is non-negative, so counts and durations compare honestly.
  bool y_from_zero = false;
  int line_thickness = 2;  // pixels at 1000x700; 1 for dense per-frame series
};

// Colour (BGR) of series `series_index`; cycles through the palette.
cv::Scalar chartColour(std::size_t series_index);

// Tick values k * step within [lo, hi], step 1, 2 or 5 x 10^n chosen for about target_count ticks.
// Degenerate ranges: {lo} when lo == hi, empty when a bound is not finite or lo > hi.
std::vector<double> niceTicks(double lo, double hi, int target_count = 5);

class LineChart {
 public:
  explicit LineChart(ChartOptions options = {});  // throws std::invalid_argument unless width, height >= 1

  LineChart& add(ChartSeries series);
  LineChart& addVerticalMarker(double x, std::string label);
  LineChart& addPoint(cv::Point2d at, std::string label);

  cv::Mat render() const;                              // CV_8UC3, options.width x options.height
  void save(const std::filesystem::path& path) const;  // PNG; throws std::runtime_error naming the path

 private:
  ChartOptions options_;
  std::vector<ChartSeries> series_;
  std::vector<ChartMarker> markers_;
  std::vector<ChartPoint> points_;
};

struct Histogram {
  double lo = 0, hi = 1;                         // bins split [lo, hi] evenly; hi itself is in the last bin
  std::vector<std::vector<std::size_t>> counts;  // [series][bin]
  std::vector<std::size_t> off_scale;            // [series]: finite samples outside [lo, hi]
};

// Common bins for all series, so overlaid histograms compare: lo is the smallest finite sample, hi is
// `upper` (e.g. a p99.9 clip, so one outlier does not squeeze the distribution into a bin) or else the
// largest. A zero-width range becomes [v - 0.5, v + 0.5]. NaN/inf samples are ignored. Throws
// std::invalid_argument if bins < 1.
Histogram computeHistogram(const std::vector<std::vector<double>>& series, int bins,
                           std::optional<double> upper = std::nullopt);

class HistogramChart {
 public:
  explicit HistogramChart(ChartOptions options, int bins = 40, std::optional<double> upper = std::nullopt);

  HistogramChart& add(std::string label, std::vector<double> samples);
  HistogramChart& addVerticalMarker(double x, std::string label);

  cv::Mat render() const;  // the legend says how many samples of a series lie off scale
  void save(const std::filesystem::path& path) const;

 private:
  ChartOptions options_;
  int bins_;
  std::optional<double> upper_;
  std::vector<std::string> labels_;
  std::vector<std::vector<double>> samples_;
  std::vector<ChartMarker> markers_;
};

}  // namespace modslam
