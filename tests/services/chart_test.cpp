// The chart renderer: tick and bin arithmetic exactly, and where the pixels of a series land (a diagonal on
// the diagonal, a square as a square with equal axes, a gap at NaN), degenerate input and save() errors.
#include "services/reporting/chart.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace modslam {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Pixels within `tolerance` of `colour` in every channel: the cores of a series' lines, not their
// anti-aliased fringe, and nothing of the black text, grey axes or light grid.
std::vector<cv::Point> pixelsOf(const cv::Mat& image, cv::Scalar colour, double tolerance = 40) {
  cv::Mat mask;
  cv::inRange(image, colour - cv::Scalar::all(tolerance), colour + cv::Scalar::all(tolerance), mask);
  std::vector<cv::Point> pixels;
  cv::findNonZero(mask, pixels);
  return pixels;
}

// The series under test is added second: series 0 is drawn black, like the text and frame around it.
LineChart chartWithSecondSeries(ChartSeries series, ChartOptions options = {}) {
  LineChart chart(std::move(options));
  chart.add({}).add(std::move(series));
  return chart;
}

TEST(ChartTicks, StepsOfOneTwoFiveTimesAPowerOfTen) {
  EXPECT_EQ(niceTicks(0, 10.3, 5), (std::vector<double>{0, 2, 4, 6, 8, 10}));
  EXPECT_EQ(niceTicks(0, 1000, 4), (std::vector<double>{0, 200, 400, 600, 800, 1000}));
  EXPECT_EQ(niceTicks(-3.2, 3.7, 7), (std::vector<double>{-3, -2, -1, 0, 1, 2, 3}));
  const std::vector<double> small = niceTicks(-0.013, 0.042, 5);
  const std::vector<double> expected = {-0.01, 0, 0.01, 0.02, 0.03, 0.04};
  ASSERT_EQ(small.size(), expected.size());
  for (std::size_t i = 0; i < small.size(); ++i)
    EXPECT_NEAR(small[i], expected[i], 1e-12);
  EXPECT_EQ(small[1], 0.0);  // exactly zero, so its label is "0.00", never "-0.00"
}

TEST(ChartTicks, DegenerateRanges) {
  EXPECT_EQ(niceTicks(3, 3), std::vector<double>{3});
  EXPECT_TRUE(niceTicks(kNaN, 1).empty());
  EXPECT_TRUE(niceTicks(0, kInf).empty());
  EXPECT_TRUE(niceTicks(2, 1).empty());
}

TEST(ChartHistogram, BinsSpanSmallestToLargestAndTheLargestIsInTheLastBin) {
  const Histogram h = computeHistogram({{0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10}}, 5);
  EXPECT_EQ(h.lo, 0);
  EXPECT_EQ(h.hi, 10);
  ASSERT_EQ(h.counts.size(), 1u);
  EXPECT_EQ(h.counts[0], (std::vector<std::size_t>{2, 2, 2, 2, 3}));
  EXPECT_EQ(h.off_scale, std::vector<std::size_t>{0});
}

TEST(ChartHistogram, UpperLimitClipsAndCountsWhatLiesBeyond) {
  const Histogram h = computeHistogram({{0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10}}, 5, 5.0);
  EXPECT_EQ(h.hi, 5);
  EXPECT_EQ(h.counts[0], (std::vector<std::size_t>{1, 1, 1, 1, 2}));
  EXPECT_EQ(h.off_scale, std::vector<std::size_t>{5});
}

TEST(ChartHistogram, SeriesShareTheBinsAndNonFiniteSamplesAreIgnored) {
  const Histogram h = computeHistogram({{0, 1, kNaN, kInf}, {3, 4, -kInf}, {}}, 4);
  EXPECT_EQ(h.lo, 0);
  EXPECT_EQ(h.hi, 4);
  ASSERT_EQ(h.counts.size(), 3u);
  EXPECT_EQ(h.counts[0], (std::vector<std::size_t>{1, 1, 0, 0}));
  EXPECT_EQ(h.counts[1], (std::vector<std::size_t>{0, 0, 0, 2}));
  EXPECT_EQ(h.counts[2], (std::vector<std::size_t>{0, 0, 0, 0}));
  EXPECT_EQ(h.off_scale, (std::vector<std::size_t>{0, 0, 0}));
}

TEST(ChartHistogram, DegenerateInput) {
  const Histogram equal = computeHistogram({{5, 5, 5}}, 4);  // zero range: one unit around the value
  EXPECT_EQ(equal.lo, 4.5);
  EXPECT_EQ(equal.hi, 5.5);
  EXPECT_EQ(equal.counts[0], (std::vector<std::size_t>{0, 0, 3, 0}));
  const Histogram none = computeHistogram({{kNaN}}, 3);
  EXPECT_LT(none.lo, none.hi);
  EXPECT_EQ(none.counts[0], (std::vector<std::size_t>{0, 0, 0}));
  EXPECT_TRUE(computeHistogram({}, 3).counts.empty());
  EXPECT_THROW(computeHistogram({{1}}, 0), std::invalid_argument);
}

TEST(ChartColours, DistinctWithinThePaletteAndCycling) {
  for (std::size_t i = 0; i < 8; ++i)
    for (std::size_t j = i + 1; j < 8; ++j)
      EXPECT_NE(chartColour(i), chartColour(j)) << i << " " << j;
  EXPECT_EQ(chartColour(8), chartColour(0));
}

// The line from (0,0) to (10,10) spans the data range, so its pixels must fill the diagonal of their own
// bounding box from bottom-left to top-right, with no pixel of its colour anywhere off that diagonal.
TEST(ChartRender, LineFromCornerToCornerLiesOnTheDiagonal) {
  const cv::Mat image = chartWithSecondSeries({"", {{0, 0}, {10, 10}}}).render();
  const std::vector<cv::Point> pixels = pixelsOf(image, chartColour(1));
  ASSERT_FALSE(pixels.empty());
  const cv::Rect box = cv::boundingRect(pixels);
  EXPECT_GT(box.width, 0.8 * image.cols);  // the data range fills the plot, less margins
  EXPECT_GT(box.height, 0.7 * image.rows);
  const cv::Point2d from(box.x, box.br().y), to(box.br().x, box.y),
      direction = (to - from) / cv::norm(to - from);
  double farthest = 0;
  for (const cv::Point& p : pixels) {
    const cv::Point2d offset = cv::Point2d(p) - from;
    farthest = std::max(farthest, std::abs(offset.x * direction.y - offset.y * direction.x));
  }
  EXPECT_LT(farthest, 3.5);  // pixels: a 2-px line, whose round caps put the box corners 1 px off its axis
  std::vector<bool> column_hit(box.width, false);
  for (const cv::Point& p : pixels)
    column_hit[p.x - box.x] = true;
  EXPECT_EQ(std::count(column_hit.begin(), column_hit.end(), false), 0);  // continuous, no gaps
}

TEST(ChartRender, EqualAxesDrawAUnitSquareAsASquare) {
  const ChartSeries square{"", {{0, 0}, {1, 0}, {1, 1}, {0, 1}, {0, 0}}};
  const cv::Rect equal = cv::boundingRect(
      pixelsOf(chartWithSecondSeries(square, {.equal_axes = true}).render(), chartColour(1)));
  EXPECT_GT(equal.width, 300);
  EXPECT_NEAR(equal.width, equal.height, 3);
  // Without equal axes the square follows the 10:7 plot, which the check above would catch.
  const cv::Rect free = cv::boundingRect(pixelsOf(chartWithSecondSeries(square).render(), chartColour(1)));
  EXPECT_GT(free.width - free.height, 100);
}

TEST(ChartRender, NonFinitePointBreaksTheLine) {
  const cv::Mat image = chartWithSecondSeries({"", {{0, 0}, {1, 1}, {1.5, kNaN}, {2, 0}, {3, 1}}}).render();
  const std::vector<cv::Point> pixels = pixelsOf(image, chartColour(1));
  const cv::Rect box = cv::boundingRect(pixels);
  const int middle = box.x + box.width / 2;  // x = 1.5 in data, where the line has its gap
  EXPECT_EQ(
      std::count_if(pixels.begin(), pixels.end(), [&](cv::Point p) { return std::abs(p.x - middle) < 20; }),
      0);
  EXPECT_GT(box.width, 0.8 * image.cols);  // both halves drawn
}

TEST(ChartRender, DegenerateInputRendersAtTheRequestedSize) {
  std::vector<LineChart> charts;
  charts.emplace_back();                                                     // nothing at all
  charts.emplace_back().add({"empty", {}});                                  // an empty series
  charts.emplace_back().add({"one", {{3, 3}}});                              // a single point
  charts.emplace_back().add({"flat", {{0, 5}, {1, 5}, {2, 5}}});             // zero y range
  charts.emplace_back().add({"vertical", {{2, 0}, {2, 1}}});                 // zero x range
  charts.emplace_back().add({"nan", {{kNaN, 1}, {2, kInf}, {kNaN, kNaN}}});  // nothing finite
  charts.emplace_back().addVerticalMarker(3, "only a marker").addPoint({kNaN, 0}, "nan point");
  charts.emplace_back()
      .add({"a", {{0, 0}, {1, 1}}})
      .addVerticalMarker(kNaN, "nan")
      .addPoint({kInf, 1}, "inf");
  charts.emplace_back(ChartOptions{.equal_axes = true}).add({"", {{0, 0}, {0, 0}}});
  for (std::size_t i = 0; i < charts.size(); ++i) {
    cv::Mat image;
    ASSERT_NO_THROW(image = charts[i].render()) << "chart " << i;
    EXPECT_EQ(image.type(), CV_8UC3);
    EXPECT_EQ(image.size(), cv::Size(1000, 700)) << "chart " << i;
  }
  // Too small for the margins: the plot shrinks to a pixel, the image keeps its size.
  for (const cv::Size size : {cv::Size(1, 1), cv::Size(60, 40)}) {
    LineChart chart({.title = "small", .width = size.width, .height = size.height});
    EXPECT_EQ(chart.add({"s", {{0, 0}, {1, 1}}}).render().size(), size);
  }
  // The single point is visible, as a dot.
  EXPECT_FALSE(pixelsOf(chartWithSecondSeries({"", {{3, 3}}}).render(), chartColour(1)).empty());
  EXPECT_THROW(LineChart(ChartOptions{.width = 0}), std::invalid_argument);
}

TEST(ChartRender, HistogramsRenderIncludingDegenerateOnes) {
  HistogramChart latency({.title = "latency", .x_label = "ms", .y_label = "frames"}, 20, 30.0);
  latency.add("end-to-end", {10, 12, 12, 13, 15, 40})
      .add("tracking", {5, 6, 6, 7})
      .addVerticalMarker(12, "p50");
  const cv::Mat image = latency.render();
  EXPECT_EQ(image.size(), cv::Size(1000, 700));
  EXPECT_FALSE(pixelsOf(image, chartColour(1)).empty());  // the tracking outline
  for (const std::vector<double>& samples :
       {std::vector<double>{}, std::vector<double>{7, 7, 7}, std::vector<double>{kNaN, kInf}}) {
    HistogramChart chart({}, 10);
    chart.add("series", samples);
    EXPECT_EQ(chart.render().size(), cv::Size(1000, 700));
  }
  EXPECT_THROW(HistogramChart({}, 0), std::invalid_argument);
}

TEST(ChartSave, WritesAPngOfTheChart) {
  const std::filesystem::path path = std::filesystem::temp_directory_path() / "modslam_chart_test.png";
  LineChart({.width = 320, .height = 240}).add({"a", {{0, 0}, {1, 2}}}).save(path);
  const cv::Mat read = cv::imread(path.string());
  std::filesystem::remove(path);
  EXPECT_EQ(read.size(), cv::Size(320, 240));
}

TEST(ChartSave, UnwritablePathThrowsNamingThePath) {
  const std::string path = "/nonexistent-directory/chart.png";
  try {
    LineChart().add({"a", {{0, 0}, {1, 1}}}).save(path);
    FAIL() << "save() to " << path << " did not throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  EXPECT_THROW(HistogramChart({}).add("a", {1, 2}).save("/nonexistent-directory/histogram.png"),
               std::runtime_error);
}

}  // namespace
}  // namespace modslam
