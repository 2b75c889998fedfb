// Place recognition across thread groups: the loop-closing thread is the only one that calls the vocabulary
// and the keyframe database; after each keyframe it publishes a PlaceRecognitionVersion, and the tracking
// thread reads only those (quantising a lost frame and looking it up, as relocalisation does). Runs under
// ThreadSanitizer (label threads): a data race between learning and reading fails the test there.
#include <atomic>
#include <cstdint>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "components/place_recognition/incremental_vocabulary.hpp"
#include "components/place_recognition/inverted_index_lookup.hpp"
#include "components/place_recognition/keyframe_index_store.hpp"
#include "components/place_recognition/place_recognition_version.hpp"

namespace modslam {
namespace {

// 486-bit descriptors (61 bytes, like AKAZE's): the versions work for any binary length.
const DescriptorKind kKind{"synthetic486", 486, DescriptorMetric::kHamming};
constexpr int kFeatures = 200;
constexpr int kKeyframes = 40;

FeatureSet randomFeatures(std::mt19937& rng) {
  FeatureSet f;
  f.descriptor_kind = kKind;
  f.keypoints.resize(kFeatures);
  f.descriptors.create(kFeatures, kKind.bytes(), CV_8UC1);
  for (int r = 0; r < kFeatures; ++r) {
    for (int c = 0; c < kKind.bytes(); ++c)
      f.descriptors.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(rng() & 0xff);
    f.descriptors.at<std::uint8_t>(r, kKind.bytes() - 1) &= 0x3f;  // 2 padding bits
  }
  return f;
}

TEST(PlaceRecognitionThreads, EachPublishedVersionIsSelfConsistentWhileLoopClosingLearns) {
  std::mt19937 rng(1);
  // Random descriptors lie about half their bits apart, so each keyframe's are new words, numbered in
  // order: keyframe k holds words k * kFeatures ... and no unlearnt keyframe is within reach of any word.
  std::vector<FeatureSet> keyframes;
  for (int k = 0; k < kKeyframes; ++k)
    keyframes.push_back(randomFeatures(rng));

  IncrementalVocabulary vocabulary(IncrementalVocabulary::Options{});
  KeyframeIndexStore database;
  PlaceRecognitionVersions versions(PlaceRecognitionVersion{vocabulary.version(), database.snapshot()});

  std::atomic<bool> done{false};
  std::atomic<int> reads{0};
  std::vector<std::string> failures;  // the reader's own; read after join
  std::thread tracking([&] {
    InvertedIndexLookup lookup;  // tracking's own instance
    std::uint64_t last_version = 0;
    const auto fail = [&](std::uint64_t version, const std::string& what) {
      if (failures.size() < 20) failures.push_back("version " + std::to_string(version) + ": " + what);
    };
    while (!done.load(std::memory_order_acquire) || reads.load() == 0) {
      const auto published = versions.latest();
      const std::uint64_t v = published->version;
      const PlaceRecognitionVersion& place = published->value;
      if (v < last_version) fail(v, "older than the version read before");
      last_version = v;
      // Version v holds keyframes 0 .. v-1: their words exactly, and the index of their bags.
      if (place.vocabulary->wordCount() != v * kFeatures) fail(v, "word count");
      if (place.index->value.documents.size() != v) fail(v, "documents");
      place.index->value.postings.forEach([&](const auto& keyframes_of_word) {
        for (const SampleId keyframe : *keyframes_of_word)
          if (keyframe.value >= v) fail(v, "the index holds a keyframe the version has not learnt");
      });
      if (v > 0) {
        const FeatureSet newest = place.vocabulary->quantise(keyframes[v - 1]);
        for (int i = 0; i < kFeatures; ++i)
          if (newest.words[i] != WordId((v - 1) * kFeatures + i)) fail(v, "newest keyframe's words");
        const BowVector bow = place.vocabulary->bagOfWords(newest);
        // Every word of the bag is a word of this version, and the lookup finds the keyframe holding it.
        for (const auto& [word, weight] : bow)
          if (word.value >= place.vocabulary->wordCount()) fail(v, "bag word outside the version");
        const auto shared = lookup.match({&place.index->value, &bow});
        for (const auto& entry : shared)
          if (entry.sample != SampleId(v - 1)) fail(v, "lookup found another keyframe");
        if (v > 1 && shared.size() != bow.size()) fail(v, "lookup missed a word of the newest keyframe");
      }
      if (v < kKeyframes)
        for (const WordId w : place.vocabulary->quantise(keyframes[v]).words)
          if (w.valid()) fail(v, "a keyframe learnt after this version already has words");
      reads.fetch_add(1);
    }
  });

  // The loop-closing thread: learn, store, publish.
  for (int k = 0; k < kKeyframes; ++k) {
    const BowVector bow = vocabulary.bagOfWords(vocabulary.learn(keyframes[k]));
    database.apply({{}, {{SampleId(std::uint64_t(k)), bow}}});
    versions.publish(PlaceRecognitionVersion{vocabulary.version(), database.snapshot()});
  }
  done.store(true, std::memory_order_release);
  tracking.join();

  EXPECT_GT(reads.load(), 0);
  EXPECT_TRUE(failures.empty()) << failures.front();
  EXPECT_EQ(versions.version(), std::uint64_t(kKeyframes));
  EXPECT_EQ(vocabulary.wordCount(), std::size_t(kKeyframes * kFeatures));
}

TEST(PlaceRecognitionThreads, AVersionDoesNotChangeWhenTheVocabularyLearnsAfterIt) {
  std::mt19937 rng(2);
  IncrementalVocabulary vocabulary(IncrementalVocabulary::Options{.leaf_size = 16});
  const FeatureSet first = randomFeatures(rng);
  const FeatureSet first_words = vocabulary.learn(first);
  vocabulary.learn(randomFeatures(rng));
  const auto version = vocabulary.version();
  EXPECT_EQ(vocabulary.version(), version) << "nothing learnt since: the same version";
  const BowVector bag_before = version->bagOfWords(first_words);
  ASSERT_EQ(bag_before.size(), std::size_t(kFeatures));  // idf log 2 each
  // Learning splits the leaves the version shares (leaf_size 16): the writer must copy them first.
  const FeatureSet later = randomFeatures(rng);
  vocabulary.learn(later);
  FeatureSet half = first;  // half of the first keyframe's words seen again: their idf falls
  half.keypoints.resize(kFeatures / 2);
  half.descriptors = first.descriptors.rowRange(0, kFeatures / 2).clone();
  vocabulary.learn(half);
  EXPECT_EQ(version->wordCount(), std::size_t(2 * kFeatures));
  EXPECT_EQ(version->quantise(first).words, first_words.words);
  for (const WordId w : version->quantise(later).words)
    EXPECT_FALSE(w.valid());
  EXPECT_EQ(version->bagOfWords(first_words), bag_before) << "the version keeps its document frequencies";
  EXPECT_NE(vocabulary.bagOfWords(first_words), bag_before);
  EXPECT_NE(vocabulary.version(), version);
}

}  // namespace
}  // namespace modslam
