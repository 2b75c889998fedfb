#include "components/place_recognition/keyframe_database.hpp"

#include <algorithm>
#include <set>
#include <stdexcept>
#include <utility>

#include <gtest/gtest.h>

namespace modslam {
namespace {

BowVector bowOf(std::initializer_list<std::uint64_t> words) {
  BowVector bow;
  for (const auto w : words)
    bow.emplace_back(WordId(w), 1.0f / float(words.size()));
  return bow;
}

std::set<std::pair<std::uint64_t, std::uint64_t>> entries(const CorrespondenceSet<C3FeatureSample>& set) {
  std::set<std::pair<std::uint64_t, std::uint64_t>> out;
  for (const auto& e : set)
    out.emplace(e.word.value, e.sample.value);
  return out;
}

TEST(KeyframeDatabase, LooksUpEveryKeyframeSharingAWord) {
  KeyframeDatabase database;
  database.add(SampleId(1), bowOf({3, 7, 900}));
  database.add(SampleId(2), bowOf({7, 8}));
  database.add(SampleId(5), bowOf({900}));
  const auto index = database.snapshot();
  const BowVector query = bowOf({7, 900, 4000});
  const auto found = entries(database.match({&index->value, &query}));
  const std::set<std::pair<std::uint64_t, std::uint64_t>> expected{{7, 1}, {7, 2}, {900, 1}, {900, 5}};
  EXPECT_EQ(found, expected);
  ASSERT_NE(index->value.documents.find(SampleId(2)), nullptr);
  EXPECT_EQ(index->value.documents.find(SampleId(2))->size(), 2u);
}

TEST(KeyframeDatabase, ErasingAndReplacingUpdateThePostingsAndKeepOldVersions) {
  KeyframeDatabase database;
  database.add(SampleId(1), bowOf({3, 7}));
  database.add(SampleId(2), bowOf({7}));
  const auto before = database.snapshot();
  database.erase(SampleId(1));
  database.add(SampleId(2), bowOf({3}));  // replaces keyframe 2's words
  database.erase(SampleId(42));           // unknown: nothing happens
  const auto after = database.snapshot();
  EXPECT_GT(after->version, before->version);

  const BowVector query = bowOf({3, 7});
  EXPECT_EQ(entries(database.match({&after->value, &query})),
            (std::set<std::pair<std::uint64_t, std::uint64_t>>{{3, 2}}));
  EXPECT_EQ(after->value.postings.find(WordId(7)), nullptr) << "an empty posting list is dropped";
  EXPECT_EQ(entries(database.match({&before->value, &query})),
            (std::set<std::pair<std::uint64_t, std::uint64_t>>{{3, 1}, {7, 1}, {7, 2}}))
      << "a reader's version never changes";
}

TEST(KeyframeDatabase, AQueryWithoutIndexIsRejected) {
  KeyframeDatabase database;
  const BowVector query = bowOf({1});
  EXPECT_THROW(database.match({nullptr, &query}), std::invalid_argument);
}

}  // namespace
}  // namespace modslam
