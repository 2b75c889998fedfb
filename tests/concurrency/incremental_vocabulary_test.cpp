// IncrementalVocabulary under the threads that use it: the loop-closing thread learns keyframes while the
// tracking thread quantises frames (extract, bagOfWords). Runs under ThreadSanitizer (label threads).
#include "components/place_recognition/incremental_vocabulary.hpp"

#include <atomic>
#include <cstdint>
#include <random>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "components/features/orb_descriptor.hpp"

namespace modslam {
namespace {

FeatureSet randomFeatures(int rows, std::mt19937& rng) {
  FeatureSet f;
  f.descriptor_kind = kOrbDescriptorKind;
  f.keypoints.resize(rows);
  f.descriptors.create(rows, kOrbDescriptorBytes, CV_8UC1);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < kOrbDescriptorBytes; ++c)
      f.descriptors.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(rng() & 0xff);
  return f;
}

TEST(IncrementalVocabularyThreads, ExtractAndBagOfWordsDuringLearnAreSafeAndConsistent) {
  IncrementalVocabulary vocabulary(IncrementalVocabulary::Options{});
  std::mt19937 rng(1);
  // The frame the reader quantises over and over; learnt first, so its words exist from the start and must
  // never change while other keyframes are learnt.
  const FeatureSet frame = randomFeatures(200, rng);
  const FeatureSet frame_words = vocabulary.learn(frame);
  std::vector<FeatureSet> keyframes;
  for (int k = 0; k < 40; ++k)
    keyframes.push_back(randomFeatures(200, rng));

  std::atomic<bool> done{false};
  std::atomic<int> reads{0};
  std::atomic<int> mismatches{0};
  std::atomic<int> bad_bags{0};
  std::thread reader([&] {
    while (!done.load(std::memory_order_acquire) || reads.load() == 0) {
      const FeatureSet words = vocabulary.extract(frame);
      if (words.words != frame_words.words) mismatches.fetch_add(1);
      const BowVector bow = vocabulary.bagOfWords(words);
      double total = 0;
      for (const auto& [word, weight] : bow)
        total += weight;
      // Before the second document every idf is 0 (empty bag); afterwards the bag is normalised.
      if (!bow.empty() && std::abs(total - 1.0) > 1e-4) bad_bags.fetch_add(1);
      const std::size_t size = vocabulary.wordCount();
      if (size < 200 || size > 200 + 40 * 200) bad_bags.fetch_add(1);
      reads.fetch_add(1);
    }
  });
  for (const FeatureSet& keyframe : keyframes)
    vocabulary.learn(keyframe);
  done.store(true, std::memory_order_release);
  reader.join();

  EXPECT_GT(reads.load(), 0);
  EXPECT_EQ(mismatches.load(), 0);
  EXPECT_EQ(bad_bags.load(), 0);
  EXPECT_EQ(vocabulary.documentCount(), 41u);
  EXPECT_EQ(vocabulary.wordCount(), 200u + 40u * 200u);  // random descriptors: every one a new word
}

}  // namespace
}  // namespace modslam
