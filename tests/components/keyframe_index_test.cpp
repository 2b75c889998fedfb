#include <algorithm>
#include <set>
#include <stdexcept>
#include <utility>

#include <gtest/gtest.h>

#include "components/component_catalogue.hpp"
#include "components/place_recognition/inverted_index_lookup.hpp"
#include "components/place_recognition/keyframe_index_store.hpp"
#include "core/composition/composition.hpp"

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

TEST(KeyframeIndex, LooksUpEveryKeyframeSharingAWord) {
  KeyframeIndexStore database;
  database.apply({{}, {{SampleId(1), bowOf({3, 7, 900})}, {SampleId(2), bowOf({7, 8})}}});
  database.apply({{}, {{SampleId(5), bowOf({900})}}});
  const auto index = database.snapshot();
  EXPECT_EQ(index->version, 2u) << "one version per applied change";
  const BowVector query = bowOf({7, 900, 4000});
  InvertedIndexLookup lookup;
  const auto found = entries(lookup.match({&index->value, &query}));
  const std::set<std::pair<std::uint64_t, std::uint64_t>> expected{{7, 1}, {7, 2}, {900, 1}, {900, 5}};
  EXPECT_EQ(found, expected);
  ASSERT_NE(index->value.documents.find(SampleId(2)), nullptr);
  EXPECT_EQ(index->value.documents.find(SampleId(2))->size(), 2u);
}

TEST(KeyframeIndex, ErasingAndReplacingUpdateThePostingsAndKeepOldVersions) {
  KeyframeIndexStore database;
  database.apply({{}, {{SampleId(1), bowOf({3, 7})}, {SampleId(2), bowOf({7})}}});
  const auto before = database.snapshot();
  // Erasures first (42 is unknown: nothing happens), then keyframe 2's words replaced.
  database.apply({{SampleId(1), SampleId(42)}, {{SampleId(2), bowOf({3})}}});
  const auto after = database.snapshot();
  EXPECT_EQ(after->version, before->version + 1);
  EXPECT_EQ(after->value.documents.find(SampleId(1)), nullptr);

  InvertedIndexLookup database_query;
  const BowVector query = bowOf({3, 7});
  EXPECT_EQ(entries(database_query.match({&after->value, &query})),
            (std::set<std::pair<std::uint64_t, std::uint64_t>>{{3, 2}}));
  EXPECT_EQ(after->value.postings.find(WordId(7)), nullptr) << "an empty posting list is dropped";
  EXPECT_EQ(entries(database_query.match({&before->value, &query})),
            (std::set<std::pair<std::uint64_t, std::uint64_t>>{{3, 1}, {7, 1}, {7, 2}}))
      << "a reader's version never changes";
}

// Replacing a bag by one of partly the same words (as new weights after an idf change): the postings of
// the words it keeps are left as they are (the same list objects), those it drops or gains change.
TEST(KeyframeIndex, ReplacingABagEditsOnlyThePostingsOfWordsThatChanged) {
  KeyframeIndexStore database;
  database.apply({{}, {{SampleId(1), bowOf({3, 7, 9})}, {SampleId(2), bowOf({7})}}});
  const auto before = database.snapshot();
  BowVector reweighted = bowOf({3, 7, 12});
  reweighted[0].second = 0.5f;
  database.apply({{}, {{SampleId(1), reweighted}}});
  const auto after = database.snapshot();
  EXPECT_EQ(after->value.postings.get(WordId(3)), before->value.postings.get(WordId(3)));
  EXPECT_EQ(after->value.postings.get(WordId(7)), before->value.postings.get(WordId(7)));
  EXPECT_EQ(after->value.postings.find(WordId(9)), nullptr);
  ASSERT_NE(after->value.postings.find(WordId(12)), nullptr);
  EXPECT_EQ(*after->value.postings.find(WordId(12)), std::vector<SampleId>{SampleId(1)});
  EXPECT_EQ(*after->value.postings.find(WordId(7)), (std::vector<SampleId>{SampleId(1), SampleId(2)}));
  EXPECT_EQ(after->value.documents.find(SampleId(1))->front().second, 0.5f);
}

TEST(KeyframeIndex, AQueryWithoutIndexOrWordsIsRejected) {
  InvertedIndexLookup lookup;
  KeyframeIndexStore database;
  const BowVector query = bowOf({1});
  EXPECT_THROW(lookup.match({nullptr, &query}), std::invalid_argument);
  EXPECT_THROW(lookup.match({&database.snapshot()->value, nullptr}), std::invalid_argument);
}

TEST(KeyframeIndex, StoreAndLookupAreRegisteredSeparatelyUnderTheirRoles) {
  auto composition = Composition::parse(
      "loop_closing:\n  database: {component: inverted_index_keyframe_store}\n"
      "  database_query: {component: inverted_index_lookup}\n");
  const ComponentRegistry& registry = builtinComponents();
  const auto store = registry.create<KeyframeIndexStorage>(composition.slot("loop_closing", "database"));
  const auto lookup =
      registry.create<KeyframeIndexLookup>(composition.slot("loop_closing", "database_query"));
  store->apply({{}, {{SampleId(3), bowOf({5})}}});
  const BowVector query = bowOf({5});
  EXPECT_EQ(entries(lookup->match({&store->snapshot()->value, &query})),
            (std::set<std::pair<std::uint64_t, std::uint64_t>>{{5, 3}}));
  // Each name is registered for its own role only.
  EXPECT_THROW(registry.create<KeyframeIndexLookup>(composition.slot("loop_closing", "database")),
               ConfigError);
  EXPECT_THROW(registry.create<KeyframeIndexStorage>(composition.slot("loop_closing", "database_query")),
               ConfigError);
}

}  // namespace
}  // namespace modslam
