// Place recognition as the loop-closing thread runs it per keyframe, on ORB features of the synthetic room
// (120 views along the loop trajectory, rendered once at start-up): the incremental vocabulary learning a
// keyframe with its bag of words, and the keyframe-database lookup of a query against 120 keyframes.
// Repetitions report the median.
#include <memory>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/imgproc.hpp>

#include "components/features/orb_extractor.hpp"
#include "components/place_recognition/incremental_vocabulary.hpp"
#include "components/place_recognition/inverted_index_lookup.hpp"
#include "components/place_recognition/keyframe_index_store.hpp"
#include "services/synthetic/ray_cast_renderer.hpp"
#include "services/synthetic/synthetic_sensor.hpp"
#include "services/synthetic/synthetic_trajectory.hpp"
#include "services/synthetic/textured_room_scene.hpp"

namespace modslam {
namespace {

constexpr int kViews = 120;

const std::vector<FeatureSet>& views() {
  static const std::vector<FeatureSet> features = [] {
    const synthetic::TexturedRoomScene scene(1);
    const PinholeCamera camera = synthetic::syntheticRgbdCamera().camera;
    const Trajectory path = synthetic::makeSyntheticTrajectory(synthetic::TrajectoryKind::kLoop, 600, 30.0);
    OrbExtractor extractor{OrbExtractorOptions{}};
    std::vector<FeatureSet> out;
    for (int v = 0; v < kViews; ++v) {
      const auto rendered = synthetic::renderRgbd(scene, camera, path[std::size_t(v) * 5].T_world_camera);
      cv::Mat grey;
      cv::cvtColor(rendered.colour, grey, cv::COLOR_BGR2GRAY);
      out.push_back(extractor.extract({grey, &camera}));
    }
    return out;
  }();
  return features;
}

// learn() + bagOfWords() of the next view, with the vocabulary grown from the views before it.
void BM_IncrementalVocabularyLearnKeyframe(benchmark::State& state) {
  const auto& features = views();
  IncrementalVocabulary vocabulary{IncrementalVocabulary::Options{}};
  for (int v = 0; v < kViews / 2; ++v)
    vocabulary.learn(features[std::size_t(v)]);
  std::size_t next = kViews / 2;
  for (auto _ : state) {
    const FeatureSet words = vocabulary.learn(features[next]);
    benchmark::DoNotOptimize(vocabulary.bagOfWords(words));
    next = next + 1 < features.size() ? next + 1 : kViews / 2;
  }
  state.counters["words"] = double(vocabulary.wordCount());
}
BENCHMARK(BM_IncrementalVocabularyLearnKeyframe)->Repetitions(5)->ReportAggregatesOnly(true);

// A lost frame's words and bag of words, and its C3 lookup in a database of every view.
void BM_PlaceQuery(benchmark::State& state) {
  const auto& features = views();
  IncrementalVocabulary vocabulary{IncrementalVocabulary::Options{}};
  KeyframeIndexStore database;
  for (int v = 0; v < kViews; ++v)
    database.apply(
        {{},
         {{SampleId(std::uint64_t(v)), vocabulary.bagOfWords(vocabulary.learn(features[std::size_t(v)]))}}});
  const auto index = database.snapshot();
  InvertedIndexLookup lookup;
  std::size_t query = 0;
  std::size_t entries = 0;
  for (auto _ : state) {
    const BowVector bow = vocabulary.bagOfWords(vocabulary.extract(features[query]));
    entries = lookup.match({&index->value, &bow}).size();
    query = (query + 7) % features.size();
  }
  state.counters["c3_entries"] = double(entries);
}
BENCHMARK(BM_PlaceQuery)->Repetitions(5)->ReportAggregatesOnly(true);

}  // namespace
}  // namespace modslam

BENCHMARK_MAIN();
