// Per-frame extraction time of the binary extractors on one synthetic 640x480 frame (the textured image the
// extractor tests use), each with its default options (1000 features): what swapping the F component costs
// the tracking thread. Each repetition times one extraction; OpenCV runs on one thread, the per-frame
// budget figure.
//
//   build/<dir>/bin/feature_extractor_bench
#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include <benchmark/benchmark.h>

#include "components/features/akaze_extractor.hpp"
#include "components/features/brisk_extractor.hpp"
#include "components/features/orb_extractor.hpp"
#include "tests/support/textured_image.hpp"

namespace modslam {
namespace {

double percentile(const std::vector<double>& values, double p) {
  std::vector<double> sorted = values;
  std::sort(sorted.begin(), sorted.end());
  const auto rank = static_cast<std::size_t>(std::ceil(p * static_cast<double>(sorted.size())));
  return sorted[std::clamp<std::size_t>(rank, 1, sorted.size()) - 1];
}

template <class Extractor, class Options>
void BM_Extract(benchmark::State& state) {
  static const cv::Mat image = testing::texturedImage({640, 480}, 1);
  const int previous_threads = cv::getNumThreads();
  cv::setNumThreads(1);
  Extractor extractor(Options{});
  const ImageFeatureInput input{image, nullptr};
  extractor.extract(input);  // warm-up: first-call allocations are not a per-frame cost
  std::size_t features = 0;
  for (auto _ : state) {
    FeatureSet f = extractor.extract(input);
    features = f.size();
    benchmark::DoNotOptimize(f);
  }
  cv::setNumThreads(previous_threads);
  state.counters["features"] = static_cast<double>(features);
}

void perFrameStatistics(benchmark::internal::Benchmark* b) {
  b->Iterations(1)
      ->Repetitions(60)
      ->ReportAggregatesOnly(true)
      ->ComputeStatistics("p99", [](const std::vector<double>& v) { return percentile(v, 0.99); })
      ->Unit(benchmark::kMillisecond);
}
BENCHMARK_TEMPLATE(BM_Extract, OrbExtractor, OrbExtractorOptions)->Name("Orb")->Apply(perFrameStatistics);
BENCHMARK_TEMPLATE(BM_Extract, BriskExtractor, BriskExtractorOptions)
    ->Name("Brisk")
    ->Apply(perFrameStatistics);
BENCHMARK_TEMPLATE(BM_Extract, AkazeExtractor, AkazeExtractorOptions)
    ->Name("Akaze")
    ->Apply(perFrameStatistics);

}  // namespace
}  // namespace modslam

BENCHMARK_MAIN();
