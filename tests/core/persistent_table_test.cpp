#include "core/concurrency/persistent_table.hpp"

#include <memory>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "core/entities/ids.hpp"

namespace modslam {
namespace {

using Table = PersistentTable<LandmarkId, int>;
using Visit = std::tuple<std::uint64_t, const int*, const int*>;

std::vector<Visit> differences(const Table& older, const Table& newer) {
  std::vector<Visit> out;
  newer.forEachDifference(older, [&](LandmarkId id, const int* before, const int* after) {
    out.emplace_back(id.value, before, after);
  });
  return out;
}

Table filled(std::uint64_t count) {
  Table::Editor edit{Table()};
  for (std::uint64_t i = 0; i < count; ++i)
    edit.set(LandmarkId(i), std::make_shared<const int>(static_cast<int>(i)));
  return std::move(edit).commit();
}

TEST(PersistentTable, ForEachDifferenceVisitsOnlyWhatAnEditChanged) {
  const Table base = filled(4 * Table::kChunkSize);
  Table::Editor edit(base);
  edit.set(LandmarkId(600), std::make_shared<const int>(-1));     // chunk 2
  edit.erase(LandmarkId(5));                                      // chunk 0
  edit.set(LandmarkId(3000), std::make_shared<const int>(3000));  // chunk 11, past the end
  edit.set(LandmarkId(601), base.get(LandmarkId(601)));           // same value: no difference
  const Table next = std::move(edit).commit();

  // The untouched chunks are the very same objects in both tables.
  EXPECT_TRUE(next.sharesChunkWith(base, LandmarkId(300)));
  EXPECT_TRUE(next.sharesChunkWith(base, LandmarkId(900)));
  EXPECT_FALSE(next.sharesChunkWith(base, LandmarkId(600)));

  const std::vector<Visit> expected{{5, base.find(LandmarkId(5)), nullptr},
                                    {600, base.find(LandmarkId(600)), next.find(LandmarkId(600))},
                                    {3000, nullptr, next.find(LandmarkId(3000))}};
  EXPECT_EQ(differences(base, next), expected);
  // The other way round, additions and removals swap.
  const std::vector<Visit> reversed{{5, nullptr, base.find(LandmarkId(5))},
                                    {600, next.find(LandmarkId(600)), base.find(LandmarkId(600))},
                                    {3000, next.find(LandmarkId(3000)), nullptr}};
  EXPECT_EQ(differences(next, base), reversed);
  EXPECT_TRUE(differences(base, base).empty());
  EXPECT_TRUE(differences(base, Table(base)).empty());
}

TEST(PersistentTable, ForEachDifferenceSkipsSharedChunksOfALargeTable) {
  // A lineage of versions, one edit each: every step shows its one edit (the 15 shared chunks are skipped
  // by pointer), and comparing the first with the last shows all eight.
  const Table base = filled(16 * Table::kChunkSize);
  std::vector<Table> versions{base};
  for (std::uint64_t v = 1; v <= 8; ++v) {
    Table::Editor edit(versions.back());
    edit.set(LandmarkId(v * 1000), std::make_shared<const int>(-static_cast<int>(v)));
    versions.push_back(std::move(edit).commit());
  }
  for (std::uint64_t v = 1; v <= 8; ++v) {
    const auto step = differences(versions[v - 1], versions[v]);
    ASSERT_EQ(step.size(), 1u);
    EXPECT_EQ(std::get<0>(step[0]), v * 1000);
  }
  const auto all = differences(versions[0], versions[8]);
  ASSERT_EQ(all.size(), 8u);
  for (std::uint64_t v = 1; v <= 8; ++v)
    EXPECT_EQ(*std::get<2>(all[v - 1]), -static_cast<int>(v));
}

TEST(PersistentTable, ForEachDifferenceComparesUnrelatedTablesByValueObject) {
  // Equal numbers in distinct objects are different values: the table knows identity, not content.
  const Table a = filled(300);
  const Table b = filled(200);
  const auto visits = differences(a, b);
  ASSERT_EQ(visits.size(), 300u);
  for (std::uint64_t i = 0; i < 300; ++i) {
    EXPECT_EQ(std::get<0>(visits[i]), i);
    EXPECT_NE(std::get<1>(visits[i]), nullptr);
    EXPECT_EQ(std::get<2>(visits[i]) != nullptr, i < 200);
  }
  EXPECT_EQ(differences(Table(), a).size(), 300u);
  EXPECT_TRUE(differences(Table(), Table()).empty());
}

}  // namespace
}  // namespace modslam
