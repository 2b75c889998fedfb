// The thread groups' plumbing: a push and pop through the bounded lock-free queue (one thread, and handed
// between two threads), and publishing and reading a versioned snapshot of a map-sized persistent table
// (one changed entry per version, as a keyframe batch touches a few). Repetitions report the median.
#include <atomic>
#include <memory>
#include <thread>

#include <benchmark/benchmark.h>

#include "core/concurrency/bounded_queue.hpp"
#include "core/concurrency/persistent_table.hpp"
#include "core/concurrency/versioned_snapshot.hpp"
#include "core/entities/ids.hpp"

namespace modslam {
namespace {

void BM_QueuePushPopOneThread(benchmark::State& state) {
  BoundedQueue<std::uint64_t> queue(16, OverflowPolicy::kBlock);
  std::uint64_t value = 0;
  for (auto _ : state) {
    queue.push(value++);
    benchmark::DoNotOptimize(queue.tryPop());
  }
}
BENCHMARK(BM_QueuePushPopOneThread)->Repetitions(5)->ReportAggregatesOnly(true);

// Items handed from a producer thread to this one: the per-item cost of the tracking -> mapping hand-over.
void BM_QueueHandOverBetweenThreads(benchmark::State& state) {
  BoundedQueue<std::uint64_t> queue(64, OverflowPolicy::kBlock);
  std::atomic<bool> done{false};
  std::thread producer([&] {
    std::uint64_t value = 0;
    while (!done.load(std::memory_order_relaxed))
      queue.push(value++);
  });
  for (auto _ : state)
    benchmark::DoNotOptimize(queue.pop(std::chrono::seconds(1)));
  done = true;
  queue.close();
  producer.join();
}
BENCHMARK(BM_QueueHandOverBetweenThreads)->Repetitions(5)->ReportAggregatesOnly(true)->UseRealTime();

using Table = PersistentTable<LandmarkId, std::uint64_t>;

Table filledTable(std::uint64_t entries) {
  Table::Editor editor{Table()};
  for (std::uint64_t id = 0; id < entries; ++id)
    editor.set(LandmarkId(id), std::make_shared<const std::uint64_t>(id));
  return std::move(editor).commit();
}

// A new version of a 50k-entry table (a 7-Scenes-sized map) with one entry changed, published.
void BM_SnapshotPublishOneChange(benchmark::State& state) {
  VersionedSnapshot<Table> snapshots(filledTable(50000));
  std::uint64_t id = 0;
  for (auto _ : state) {
    Table::Editor editor(snapshots.latest()->value);
    editor.set(LandmarkId(id % 50000), std::make_shared<const std::uint64_t>(id));
    ++id;
    snapshots.publish(std::move(editor).commit());
  }
}
BENCHMARK(BM_SnapshotPublishOneChange)->Repetitions(5)->ReportAggregatesOnly(true);

// What a reader pays per frame: taking the latest version.
void BM_SnapshotRead(benchmark::State& state) {
  VersionedSnapshot<Table> snapshots(filledTable(50000));
  for (auto _ : state)
    benchmark::DoNotOptimize(snapshots.latest());
}
BENCHMARK(BM_SnapshotRead)->Repetitions(5)->ReportAggregatesOnly(true);

}  // namespace
}  // namespace modslam

BENCHMARK_MAIN();
