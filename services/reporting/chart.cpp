#include "services/reporting/chart.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <utility>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace modslam {

namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr int kSubpixelBits = 4;  // drawing coordinates in 1/16 px: smooth lines, no 1-px staircase
const cv::Scalar kWhite(255, 255, 255), kText(20, 20, 20), kAxis(90, 90, 90), kGrid(228, 228, 228);
constexpr double kMargin = 0.04;  // of the data range, so extreme points do not sit on the frame
constexpr double kFillAlpha = 0.25;

bool isFinite(cv::Point2d p) {
  return std::isfinite(p.x) && std::isfinite(p.y);
}

struct Range {
  double lo = std::numeric_limits<double>::infinity(), hi = -std::numeric_limits<double>::infinity();
  void add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool empty() const { return lo > hi; }
  double span() const { return hi - lo; }
};

// A zero range is widened so the data-to-pixel mapping never divides by zero.
Range padded(Range r, bool from_zero) {
  const bool non_negative = r.lo >= 0;
  const double margin = r.span() > 0 ? kMargin * r.span() : std::max(0.05 * std::abs(r.lo), 0.5);
  r.lo -= margin;
  r.hi += margin;
  if (from_zero && non_negative) r.lo = 0;
  return r;
}

double niceStep(double span, int target_count) {
  const double raw = span / std::max(target_count, 1);
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  const double residual = raw / magnitude;
  return magnitude * (residual < 1.5 ? 1 : residual < 3 ? 2 : residual < 7 ? 5 : 10);
}

// Decimals follow the tick step (0.1 -> one, 2 -> none): every label has the digits that differ, no more.
std::string tickLabel(double value, double step) {
  const int decimals = step > 0 ? std::max(0, -static_cast<int>(std::floor(std::log10(step) + 1e-9))) : 3;
  std::array<char, 32> text{};
  std::snprintf(text.data(), text.size(), "%.*f", decimals, value == 0 ? 0.0 : value);  // no "-0"
  return text.data();
}

// Text drawn with its anchor at (anchor.x - align * width, vertical centre anchor.y); a white halo keeps
// labels readable where they cross lines.
void drawText(cv::Mat& image, const std::string& text, cv::Point anchor, double align, double scale,
              int thickness = 1, bool halo = false) {
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, kFont, scale, thickness, &baseline);
  const cv::Point origin(anchor.x - static_cast<int>(align * size.width), anchor.y + size.height / 2);
  if (halo) cv::putText(image, text, origin, kFont, scale, kWhite, thickness + 3, cv::LINE_AA);
  cv::putText(image, text, origin, kFont, scale, kText, thickness, cv::LINE_AA);
}

int textWidth(const std::string& text, double scale) {
  int baseline = 0;
  return cv::getTextSize(text, kFont, scale, 1, &baseline).width;
}

// A label beside x (a marker line, a circled point): to the right if it fits inside the plot, else to the
// left.
void drawLabelBeside(cv::Mat& image, const std::string& text, double x, int y, double gap, int right_edge,
                     double scale) {
  const bool right = x + gap + textWidth(text, scale) < right_edge;
  drawText(image, text, {cvRound(right ? x + gap : x - gap), y}, right ? 0 : 1, scale, 1, true);
}

// Maps data to pixels inside `area` (y grows upwards in data, downwards in the image).
struct Frame {
  cv::Rect area;
  Range x, y;
  cv::Point2d pixel(cv::Point2d p) const {
    return {area.x + (p.x - x.lo) / x.span() * area.width,
            area.y + area.height - (p.y - y.lo) / y.span() * area.height};
  }
};

cv::Point fixed(cv::Point2d p) {
  constexpr double kScale = 1 << kSubpixelBits;
  return {cvRound(p.x * kScale), cvRound(p.y * kScale)};
}

// Where a series of data points goes on the image, one polyline per run of finite points.
std::vector<std::vector<cv::Point>> runs(const Frame& frame, const std::vector<cv::Point2d>& points) {
  std::vector<std::vector<cv::Point>> result(1);
  for (const cv::Point2d& p : points) {
    if (isFinite(p))
      result.back().push_back(fixed(frame.pixel(p)));
    else if (!result.back().empty())
      result.emplace_back();
  }
  if (result.back().empty()) result.pop_back();
  return result;
}

// A single finite point between gaps is drawn as a dot, so it does not vanish.
void drawSeries(cv::Mat& image, const Frame& frame, const ChartSeries& series, cv::Scalar colour,
                int thickness) {
  for (const std::vector<cv::Point>& run : runs(frame, series.points)) {
    if (series.style == ChartSeries::Style::points || run.size() == 1) {
      for (const cv::Point& p : run)
        cv::circle(image, p, cvRound((1.5 * thickness + 1) * (1 << kSubpixelBits)), colour, cv::FILLED,
                   cv::LINE_AA, kSubpixelBits);
      continue;
    }
    if (series.style == ChartSeries::Style::area) {
      // Closed down to y = 0 (or the nearest edge of the plot), blended so overlapping areas show through.
      const int base =
          fixed({0, std::clamp(frame.pixel({0, 0}).y, double(frame.area.y), double(frame.area.br().y))}).y;
      std::vector<cv::Point> polygon = run;
      polygon.emplace_back(run.back().x, base);
      polygon.emplace_back(run.front().x, base);
      cv::Mat overlay = image.clone();
      cv::fillPoly(overlay, std::vector<std::vector<cv::Point>>{polygon}, colour, cv::LINE_AA, kSubpixelBits);
      cv::addWeighted(overlay, kFillAlpha, image, 1 - kFillAlpha, 0, image);
    }
    cv::polylines(image, run, false, colour, thickness, cv::LINE_AA, kSubpixelBits);
  }
}

void drawDashedVertical(cv::Mat& image, int x, int top, int bottom, double scale) {
  const int dash = std::max(2, cvRound(7 * scale)), gap = std::max(2, cvRound(5 * scale));
  for (int y = top; y < bottom; y += dash + gap)
    cv::line(image, {x, y}, {x, std::min(y + dash, bottom)}, kAxis, std::max(1, cvRound(1.5 * scale)),
             cv::LINE_AA);
}

// The legend is a box between the title and the plot, in as many centred rows as its entries need, so it
// never hides data: inside the plot it covered latency tails or event labels, wherever it was put.
struct Legend {
  struct Entry {
    std::size_t series;
    int width;
  };
  std::vector<std::vector<Entry>> rows;
  int pad, row_height, swatch;
  double text_scale;
  int height() const { return rows.empty() ? 0 : int(rows.size()) * row_height + pad; }
};

Legend layoutLegend(const std::vector<ChartSeries>& series, int max_width, double scale) {
  Legend legend{{}, cvRound(8 * scale), cvRound(22 * scale), cvRound(28 * scale), 0.55 * scale};
  int row_width = 0;
  for (std::size_t i = 0; i < series.size(); ++i) {
    if (series[i].label.empty()) continue;
    const int width = legend.swatch + 3 * legend.pad + textWidth(series[i].label, legend.text_scale);
    if (legend.rows.empty() || row_width + width > max_width) {
      legend.rows.emplace_back();
      row_width = 0;
    }
    legend.rows.back().push_back({i, width});
    row_width += width;
  }
  return legend;
}

void drawLegend(cv::Mat& image, const Legend& legend, const std::vector<ChartSeries>& series, int top) {
  if (legend.rows.empty()) return;
  const auto rowWidth = [](const std::vector<Legend::Entry>& row) {
    int width = 0;
    for (const Legend::Entry& e : row)
      width += e.width;
    return width;
  };
  int widest = 0;
  for (const auto& row : legend.rows)
    widest = std::max(widest, rowWidth(row));
  cv::rectangle(image, cv::Rect(image.cols / 2 - widest / 2, top, widest, legend.height()), kAxis, 1);
  for (std::size_t r = 0; r < legend.rows.size(); ++r) {
    int x = image.cols / 2 - rowWidth(legend.rows[r]) / 2 + legend.pad;
    const int y = top + legend.pad / 2 + int(r) * legend.row_height + legend.row_height / 2;
    for (const Legend::Entry& e : legend.rows[r]) {
      const cv::Scalar colour = chartColour(e.series);
      const cv::Point left(x, y), right(x + legend.swatch, y);
      if (series[e.series].style == ChartSeries::Style::points)
        cv::circle(image, (left + right) / 2, legend.pad / 2, colour, cv::FILLED, cv::LINE_AA);
      else
        cv::line(image, left, right, colour, std::max(2, legend.pad / 3), cv::LINE_AA);
      drawText(image, series[e.series].label, {right.x + legend.pad, y}, 0, legend.text_scale);
      x += e.width;
    }
  }
}

void writePng(const cv::Mat& image, const std::filesystem::path& path) {
  bool written = false;
  try {
    written = cv::imwrite(path.string(), image);
  } catch (const cv::Exception& e) {  // e.g. no encoder for the extension
    throw std::runtime_error(path.string() + ": cannot write chart: " + e.what());
  }
  if (!written) throw std::runtime_error(path.string() + ": cannot write chart");
}

void checkSize(const ChartOptions& options) {
  if (options.width < 1 || options.height < 1)
    throw std::invalid_argument("chart size must be at least 1x1 pixels");
}

}  // namespace

cv::Scalar chartColour(std::size_t series_index) {
  // Okabe-Ito: black first (ground truth, the reference), yellow last (weakest on white).
  static const std::array<cv::Scalar, 8> kPalette = {
      cv::Scalar(0, 0, 0),       cv::Scalar(0, 94, 213),  cv::Scalar(178, 114, 0),  cv::Scalar(115, 158, 0),
      cv::Scalar(167, 121, 204), cv::Scalar(0, 159, 230), cv::Scalar(233, 180, 86), cv::Scalar(66, 228, 240)};
  return kPalette[series_index % kPalette.size()];
}

std::vector<double> niceTicks(double lo, double hi, int target_count) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || lo > hi) return {};
  if (lo == hi) return {lo};
  const double step = niceStep(hi - lo, target_count);
  // Integer multiples of the step, so 0 is exactly 0 and rounding does not accumulate along the axis.
  const double first = std::ceil(lo / step), last = std::floor(hi / step);
  std::vector<double> ticks;
  for (double k = first; k <= last && ticks.size() < 100; ++k)
    ticks.push_back(k * step);
  return ticks;
}

LineChart::LineChart(ChartOptions options) : options_(std::move(options)) {
  checkSize(options_);
}

LineChart& LineChart::add(ChartSeries series) {
  series_.push_back(std::move(series));
  return *this;
}

LineChart& LineChart::addVerticalMarker(double x, std::string label) {
  markers_.push_back({x, std::move(label)});
  return *this;
}

LineChart& LineChart::addPoint(cv::Point2d at, std::string label) {
  points_.push_back({at, std::move(label)});
  return *this;
}

cv::Mat LineChart::render() const {
  const ChartOptions& o = options_;
  cv::Mat image(o.height, o.width, CV_8UC3, kWhite);
  const double scale = std::clamp(std::min(o.width / 1000.0, o.height / 700.0), 0.35, 3.0);
  const double tick_scale = 0.5 * scale, label_scale = 0.6 * scale;

  Range x, y;
  for (const ChartSeries& s : series_)
    for (const cv::Point2d& p : s.points) {
      if (!isFinite(p)) continue;  // a point with one finite coordinate is not drawn, so it sets no range
      x.add(p.x);
      y.add(p.y);
    }
  for (const ChartPoint& p : points_) {
    if (!isFinite(p.at)) continue;
    x.add(p.at.x);
    y.add(p.at.y);
  }
  const bool no_data = y.empty();
  if (!no_data) {
    for (const ChartMarker& m : markers_)
      x.add(m.x);  // an event or percentile must not fall off the chart
    x = padded(x, false);
    y = padded(y, o.y_from_zero);
  }

  const Legend legend = layoutLegend(series_, o.width - cvRound(16 * scale), scale);
  const int legend_top = cvRound(46 * scale);
  const int top = cvRound(70 * scale) + (legend.height() > 0 ? legend.height() + cvRound(6 * scale) : 0);
  const int bottom = cvRound(62 * scale), right = cvRound(30 * scale);
  // The left margin fits the widest y tick label, which depends on the y range and so (equal axes) on the
  // plot area: lay out once with a guess, then again with the measured width.
  const auto layout = [&](int left) {
    Frame f{{left, top, std::max(1, o.width - left - right), std::max(1, o.height - top - bottom)}, x, y};
    if (o.equal_axes && !no_data) {
      const double units_per_pixel = std::max(x.span() / f.area.width, y.span() / f.area.height);
      const auto widen = [](Range& r, double span) {
        const double centre = (r.lo + r.hi) / 2;
        r = {centre - span / 2, centre + span / 2};
      };
      widen(f.x, units_per_pixel * f.area.width);
      widen(f.y, units_per_pixel * f.area.height);
    }
    return f;
  };
  const auto yTicksWidth = [&](const Frame& f) {
    const std::vector<double> ticks = niceTicks(f.y.lo, f.y.hi, 6);
    int width = 0;
    for (double t : ticks)
      width =
          std::max(width, textWidth(tickLabel(t, ticks.size() > 1 ? ticks[1] - ticks[0] : 0), tick_scale));
    return width;
  };
  Frame frame = layout(cvRound(60 * scale));
  if (!no_data) frame = layout(yTicksWidth(frame) + cvRound(18 * scale));
  const cv::Rect& a = frame.area;

  if (no_data) {
    drawText(image, "no data", (a.tl() + a.br()) / 2, 0.5, label_scale);
  } else {
    const std::vector<double> x_ticks = niceTicks(frame.x.lo, frame.x.hi, 8);
    const std::vector<double> y_ticks = niceTicks(frame.y.lo, frame.y.hi, 6);
    const auto step = [](const std::vector<double>& t) { return t.size() > 1 ? t[1] - t[0] : 0.0; };
    for (double t : x_ticks) {
      const int px = cvRound(frame.pixel({t, frame.y.lo}).x);
      cv::line(image, {px, a.y}, {px, a.br().y}, kGrid, 1);
      drawText(image, tickLabel(t, step(x_ticks)), {px, a.br().y + cvRound(16 * scale)}, 0.5, tick_scale);
    }
    for (double t : y_ticks) {
      const int py = cvRound(frame.pixel({frame.x.lo, t}).y);
      cv::line(image, {a.x, py}, {a.br().x, py}, kGrid, 1);
      drawText(image, tickLabel(t, step(y_ticks)), {a.x - cvRound(8 * scale), py}, 1, tick_scale);
    }
    const int thickness = std::max(1, cvRound(o.line_thickness * scale));
    for (std::size_t i = 0; i < series_.size(); ++i)
      drawSeries(image, frame, series_[i], chartColour(i), thickness);
    // Labels of nearby markers (p50, p90, p99) are staggered in rows so they do not overwrite each other.
    for (std::size_t i = 0; i < markers_.size(); ++i) {
      if (!std::isfinite(markers_[i].x)) continue;
      const int px = cvRound(frame.pixel({markers_[i].x, 0}).x);
      drawDashedVertical(image, px, a.y, a.br().y, scale);
      drawLabelBeside(image, markers_[i].label, px, a.y + cvRound((14 + 20 * double(i % 3)) * scale),
                      5 * scale, a.br().x, tick_scale);
    }
    for (const ChartPoint& p : points_) {
      if (!isFinite(p.at)) continue;
      const cv::Point2d px = frame.pixel(p.at);
      cv::circle(image, fixed(px), cvRound(9 * scale * (1 << kSubpixelBits)), kText, 2, cv::LINE_AA,
                 kSubpixelBits);
      drawLabelBeside(image, p.label, px.x, cvRound(px.y - 13 * scale), 13 * scale, a.br().x, tick_scale);
    }
  }
  cv::rectangle(image, a, kAxis, 1);
  drawLegend(image, legend, series_, legend_top);
  drawText(image, o.title, {o.width / 2, cvRound(28 * scale)}, 0.5, 0.75 * scale, 2);
  drawText(image, o.y_label, {a.x, a.y - cvRound(16 * scale)}, 0, label_scale);
  drawText(image, o.x_label, {a.x + a.width / 2, o.height - cvRound(18 * scale)}, 0.5, label_scale);
  return image;
}

void LineChart::save(const std::filesystem::path& path) const {
  writePng(render(), path);
}

Histogram computeHistogram(const std::vector<std::vector<double>>& series, int bins,
                           std::optional<double> upper) {
  if (bins < 1) throw std::invalid_argument("computeHistogram: bins must be at least 1");
  Range range;
  for (const std::vector<double>& samples : series)
    for (double v : samples)
      range.add(v);
  Histogram h;
  if (!range.empty()) {
    h.lo = range.lo;
    h.hi = upper && std::isfinite(*upper) ? *upper : range.hi;
  }
  if (!(h.hi > h.lo)) {
    const double centre = h.hi;
    h.lo = centre - 0.5;
    h.hi = centre + 0.5;
  }
  for (const std::vector<double>& samples : series) {
    std::vector<std::size_t>& counts = h.counts.emplace_back(static_cast<std::size_t>(bins), 0);
    std::size_t& off_scale = h.off_scale.emplace_back(0);
    for (double v : samples) {
      if (!std::isfinite(v)) continue;
      if (v < h.lo || v > h.hi) {
        ++off_scale;
        continue;
      }
      // Multiply before dividing: integer data on integer bin edges lands exactly on its edge.
      const auto bin = static_cast<std::size_t>((v - h.lo) * bins / (h.hi - h.lo));
      ++counts[std::min(bin, counts.size() - 1)];
    }
  }
  return h;
}

HistogramChart::HistogramChart(ChartOptions options, int bins, std::optional<double> upper)
    : options_(std::move(options)), bins_(bins), upper_(upper) {
  checkSize(options_);
  if (bins_ < 1) throw std::invalid_argument("HistogramChart: bins must be at least 1");
}

HistogramChart& HistogramChart::add(std::string label, std::vector<double> samples) {
  labels_.push_back(std::move(label));
  samples_.push_back(std::move(samples));
  return *this;
}

HistogramChart& HistogramChart::addVerticalMarker(double x, std::string label) {
  markers_.push_back({x, std::move(label)});
  return *this;
}

cv::Mat HistogramChart::render() const {
  const Histogram h = computeHistogram(samples_, bins_, upper_);
  ChartOptions options = options_;
  options.y_from_zero = true;
  LineChart chart(options);
  const double width = (h.hi - h.lo) / bins_;
  for (std::size_t s = 0; s < samples_.size(); ++s) {
    ChartSeries series{labels_[s], {}, ChartSeries::Style::area};
    if (h.off_scale[s] > 0) series.label += " (" + std::to_string(h.off_scale[s]) + " off scale)";
    const std::vector<std::size_t>& counts = h.counts[s];
    // A series without finite samples stays empty (rendered as nothing), not as a histogram of zeros.
    if (h.off_scale[s] > 0 ||
        std::any_of(counts.begin(), counts.end(), [](std::size_t c) { return c > 0; })) {
      series.points.push_back({h.lo, 0});
      for (std::size_t b = 0; b < counts.size(); ++b) {
        series.points.push_back({h.lo + double(b) * width, double(counts[b])});
        series.points.push_back({h.lo + double(b + 1) * width, double(counts[b])});
      }
      series.points.push_back({h.hi, 0});
    }
    chart.add(std::move(series));
  }
  for (const ChartMarker& m : markers_)
    chart.addVerticalMarker(m.x, m.label);
  return chart.render();
}

void HistogramChart::save(const std::filesystem::path& path) const {
  writePng(render(), path);
}

}  // namespace modslam
