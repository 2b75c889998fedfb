#include "core/concurrency/versioned_snapshot.hpp"

#include <atomic>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "core/concurrency/persistent_table.hpp"
#include "core/entities/ids.hpp"

namespace modslam {
namespace {

struct Point {
  LandmarkId id;
  std::uint64_t written_in_version = 0;
};

// A map-like value: a table of points plus a checksum the writer computes, so a reader can tell whether
// it ever sees a half-built version.
struct MapValue {
  PersistentTable<LandmarkId, Point> points;
  std::uint64_t expected_size = 0;
  std::uint64_t version_sum = 0;
};

TEST(VersionedSnapshot, ReadersSeeOnlyCompleteVersionsUnderConcurrentWrites) {
  VersionedSnapshot<MapValue> store;
  constexpr int kVersions = 3000;
  std::atomic<bool> done{false};
  std::atomic<int> torn{0};
  std::atomic<std::uint64_t> reads{0};

  std::vector<std::thread> readers;
  for (int r = 0; r < 3; ++r)
    readers.emplace_back([&] {
      std::uint64_t last_version = 0;
      while (!done.load(std::memory_order_acquire)) {
        const auto snapshot = store.latest();
        const MapValue& map = snapshot->value;
        std::uint64_t size = 0, sum = 0;
        map.points.forEach([&](const auto& p) {
          ++size;
          sum += p->written_in_version;
        });
        if (size != map.expected_size || sum != map.version_sum || snapshot->version < last_version) ++torn;
        last_version = snapshot->version;
        reads.fetch_add(1, std::memory_order_relaxed);
      }
    });

  std::thread writer([&] {
    MapValue current;
    for (int v = 1; v <= kVersions; ++v) {
      // Each version adds a point and rewrites one older point: structural sharing keeps the rest.
      PersistentTable<LandmarkId, Point>::Editor edit(current.points);
      const LandmarkId added(static_cast<std::uint64_t>(v - 1));
      edit.set(added, std::make_shared<const Point>(Point{added, std::uint64_t(v)}));
      const LandmarkId rewritten(static_cast<std::uint64_t>((v * 7919) % v));
      const auto old = edit.get(rewritten);
      edit.set(rewritten, std::make_shared<const Point>(Point{rewritten, std::uint64_t(v)}));
      MapValue next;
      next.points = std::move(edit).commit();
      next.expected_size = current.expected_size + 1;
      next.version_sum = current.version_sum + v + (rewritten == added ? 0 : v - old->written_in_version);
      store.publish(next);
      current = std::move(next);
    }
    done.store(true, std::memory_order_release);
  });

  writer.join();
  for (auto& t : readers)
    t.join();
  EXPECT_EQ(torn.load(), 0);
  EXPECT_GT(reads.load(), 0u);
  EXPECT_EQ(store.version(), std::uint64_t(kVersions));
  EXPECT_EQ(store.latest()->value.points.size(), std::size_t(kVersions));
}

TEST(VersionedSnapshot, OldVersionsStayValidWhileReadersHoldThem) {
  VersionedSnapshot<int> store(5);
  const auto v0 = store.latest();
  store.publish(6);
  store.publish(7);
  EXPECT_EQ(v0->version, 0u);
  EXPECT_EQ(v0->value, 5);
  EXPECT_EQ(store.latest()->value, 7);
  EXPECT_EQ(store.version(), 2u);
}

TEST(VersionedSnapshot, SecondWriterThreadIsRejected) {
  VersionedSnapshot<int> store;
  store.publish(1);
  std::thread other([&] { EXPECT_THROW(store.publish(2), std::logic_error); });
  other.join();
  store.releaseWriter();
  std::thread handover([&] { EXPECT_NO_THROW(store.publish(3)); });
  handover.join();
  EXPECT_EQ(store.latest()->value, 3);
}

TEST(PersistentTable, EditsShareUntouchedChunks) {
  PersistentTable<LandmarkId, Point> base;
  {
    PersistentTable<LandmarkId, Point>::Editor edit(base);
    for (std::uint64_t i = 0; i < 1000; ++i)
      edit.set(LandmarkId(i), std::make_shared<const Point>(Point{LandmarkId(i), 1}));
    base = std::move(edit).commit();
  }
  PersistentTable<LandmarkId, Point>::Editor edit(base);
  edit.set(LandmarkId(3), std::make_shared<const Point>(Point{LandmarkId(3), 2}));
  edit.erase(LandmarkId(900));
  const auto next = std::move(edit).commit();

  EXPECT_EQ(base.size(), 1000u);
  EXPECT_EQ(next.size(), 999u);
  EXPECT_EQ(base.get(LandmarkId(3))->written_in_version, 1u);  // the old version is untouched
  EXPECT_EQ(next.get(LandmarkId(3))->written_in_version, 2u);
  EXPECT_FALSE(next.contains(LandmarkId(900)));
  EXPECT_TRUE(base.contains(LandmarkId(900)));
  EXPECT_FALSE(next.sharesChunkWith(base, LandmarkId(3)));
  EXPECT_TRUE(next.sharesChunkWith(base, LandmarkId(300)));         // untouched chunk shared
  EXPECT_EQ(next.get(LandmarkId(300)), base.get(LandmarkId(300)));  // values themselves are never copied
  EXPECT_FALSE(next.get(LandmarkId()));                             // invalid id
  EXPECT_FALSE(next.get(LandmarkId(5000)));
}

}  // namespace
}  // namespace modslam
