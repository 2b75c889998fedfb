// ORB extraction latency on one 640x480 frame, 1000 features, 8 levels, the tracking-thread budget item.
// Each repetition times one extraction, so the median and p99 below are per-frame figures. The frame is
// frame-000000 of the shared 7-Scenes clip in grey when present, else a deterministic synthetic texture; the
// benchmark label says which. The argument is OpenCV's thread count (1 = the single-threaded budget figure).
//
//   build/<dir>/bin/orb_extractor_bench --benchmark_filter=OrbExtract
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "components/features/orb_descriptor.hpp"
#include "components/features/orb_extractor.hpp"

namespace modslam {
namespace {

struct Frame {
  cv::Mat grey;
  std::string source;
};

// The shared data folder: $MODSLAM_SHARED_DATA_DIR, else ../shared/data beside the source checkout (the
// default the tests use too).
std::filesystem::path sharedDataDir() {
  if (const char* dir = std::getenv("MODSLAM_SHARED_DATA_DIR")) return dir;
  return std::filesystem::path(__FILE__).parent_path().parent_path().parent_path() / "shared" / "data";
}

Frame benchFrame() {
  const std::filesystem::path path = sharedDataDir() / "7scenes_tsdf1000" / "frame-000000.color.jpg";
  if (cv::Mat grey = cv::imread(path.string(), cv::IMREAD_GRAYSCALE); !grey.empty())
    return {grey, "7scenes frame-000000 (grey)"};
  // Random shapes over smooth shading: corners at every scale, like a cluttered indoor scene.
  cv::RNG rng(1);
  cv::Mat coarse(32, 42, CV_8UC1);
  rng.fill(coarse, cv::RNG::UNIFORM, 40, 216);
  cv::Mat grey;
  cv::resize(coarse, grey, cv::Size(640, 480), 0, 0, cv::INTER_CUBIC);
  for (int i = 0; i < 340; ++i) {
    const cv::Point c(rng.uniform(0, 640), rng.uniform(0, 480));
    cv::circle(grey, c, rng.uniform(3, 25), cv::Scalar(rng.uniform(0, 256)), cv::FILLED, cv::LINE_AA);
    cv::rectangle(grey, cv::Rect(c.x, c.y, rng.uniform(4, 30), rng.uniform(4, 30)),
                  cv::Scalar(rng.uniform(0, 256)), cv::FILLED);
  }
  return {grey, "synthetic texture (shared 7-Scenes frame absent)"};
}

double percentile(const std::vector<double>& values, double p) {
  std::vector<double> sorted = values;
  std::sort(sorted.begin(), sorted.end());
  const auto rank = static_cast<std::size_t>(std::ceil(p * static_cast<double>(sorted.size())));
  return sorted[std::clamp<std::size_t>(rank, 1, sorted.size()) - 1];
}

void BM_OrbExtract(benchmark::State& state) {
  static const Frame frame = benchFrame();
  const int previous_threads = cv::getNumThreads();
  cv::setNumThreads(static_cast<int>(state.range(0)));
  OrbExtractor extractor(OrbExtractorOptions{});
  const ImageFeatureInput input{frame.grey, nullptr};
  extractor.extract(input);  // warm-up: first-call allocations are not a per-frame cost
  std::size_t features = 0;
  for (auto _ : state) {
    FeatureSet f = extractor.extract(input);
    features = f.size();
    benchmark::DoNotOptimize(f);
  }
  cv::setNumThreads(previous_threads);
  state.counters["features"] = static_cast<double>(features);
  state.SetLabel(frame.source);
}

void perFrameStatistics(benchmark::internal::Benchmark* b) {
  b->ArgName("cv_threads")
      ->Iterations(1)
      ->Repetitions(400)
      ->ReportAggregatesOnly(true)
      ->ComputeStatistics("p99", [](const std::vector<double>& v) { return percentile(v, 0.99); })
      ->ComputeStatistics("max", [](const std::vector<double>& v) { return percentile(v, 1.0); })
      ->Unit(benchmark::kMillisecond);
}
BENCHMARK(BM_OrbExtract)->Apply(perFrameStatistics)->Arg(1)->Arg(2);

// Brute-force matching cost of the descriptor distance: 1000 x 1000 pairs per iteration.
void BM_OrbDistance(benchmark::State& state) {
  cv::Mat a(1000, kOrbDescriptorBytes, CV_8UC1), b(1000, kOrbDescriptorBytes, CV_8UC1);
  cv::randu(a, 0, 256);
  cv::randu(b, 0, 256);
  for (auto _ : state) {
    long total = 0;
    for (int i = 0; i < a.rows; ++i)
      for (int j = 0; j < b.rows; ++j)
        total += hammingDistance(a.ptr<std::uint8_t>(i), b.ptr<std::uint8_t>(j), kOrbDescriptorBytes);
    benchmark::DoNotOptimize(total);
  }
  state.SetItemsProcessed(state.iterations() * a.rows * b.rows);
}
BENCHMARK(BM_OrbDistance)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace modslam

BENCHMARK_MAIN();
