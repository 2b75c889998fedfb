#include "core/concurrency/bounded_queue.hpp"

#include <algorithm>
#include <set>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace modslam {
namespace {

using namespace std::chrono_literals;

// Producer p pushes p * kPerProducer + i for i in [0, kPerProducer).
constexpr int kProducers = 4;
constexpr int kPerProducer = 20000;

TEST(BoundedQueue, BlockingPolicyLosesNothingAndDuplicatesNothing) {
  BoundedQueue<int> queue(64, OverflowPolicy::kBlock);
  std::vector<std::thread> producers;
  for (int p = 0; p < kProducers; ++p)
    producers.emplace_back([&, p] {
      for (int i = 0; i < kPerProducer; ++i)
        ASSERT_TRUE(queue.push(p * kPerProducer + i));
    });
  std::vector<int> received;
  std::vector<int> last_per_producer(kProducers, -1);
  bool fifo_per_producer = true;
  std::thread consumer([&] {
    while (received.size() < std::size_t(kProducers * kPerProducer)) {
      if (auto v = queue.pop(100ms)) {
        const int p = *v / kPerProducer;
        fifo_per_producer = fifo_per_producer && *v > last_per_producer[p];
        last_per_producer[p] = *v;
        received.push_back(*v);
      }
    }
  });
  for (auto& t : producers)
    t.join();
  consumer.join();
  std::sort(received.begin(), received.end());
  EXPECT_TRUE(std::adjacent_find(received.begin(), received.end()) == received.end()) << "duplicates";
  ASSERT_EQ(received.size(), std::size_t(kProducers * kPerProducer));
  EXPECT_EQ(received.front(), 0);
  EXPECT_EQ(received.back(), kProducers * kPerProducer - 1);
  EXPECT_TRUE(fifo_per_producer);
  const auto c = queue.counters();
  EXPECT_EQ(c.pushed, std::uint64_t(kProducers * kPerProducer));
  EXPECT_EQ(c.popped, c.pushed);
  EXPECT_EQ(c.dropped, 0u);
  EXPECT_LE(c.high_water, 64u);
}

// Under overflow every item is either delivered exactly once or counted as dropped, never both.
void checkAccountingUnderOverflow(OverflowPolicy policy) {
  BoundedQueue<int> queue(8, policy);
  std::atomic<std::uint64_t> accepted{0};
  std::vector<std::thread> producers;
  for (int p = 0; p < kProducers; ++p)
    producers.emplace_back([&, p] {
      for (int i = 0; i < kPerProducer; ++i)
        if (queue.push(p * kPerProducer + i)) accepted.fetch_add(1);
    });
  std::set<int> received;
  std::atomic<bool> producers_done{false};
  bool duplicate = false;
  std::thread consumer([&] {
    while (true) {
      auto v = queue.pop(1ms);
      if (!v) {
        if (producers_done.load()) break;
        continue;
      }
      duplicate = duplicate || !received.insert(*v).second;
      if (received.size() % 64 == 0) std::this_thread::sleep_for(50us);  // a slow consumer forces overflow
    }
  });
  for (auto& t : producers)
    t.join();
  producers_done = true;
  consumer.join();
  const auto c = queue.counters();
  EXPECT_FALSE(duplicate);
  EXPECT_GT(c.dropped, 0u) << "the test did not overflow the queue";
  EXPECT_EQ(c.pushed, accepted.load());
  EXPECT_EQ(c.popped, received.size());
  if (policy == OverflowPolicy::kDropNewest) {
    // Refused pushes are the drops; everything accepted arrives.
    EXPECT_EQ(c.pushed + c.dropped, std::uint64_t(kProducers * kPerProducer));
    EXPECT_EQ(c.popped, c.pushed);
  } else {
    // Every push is accepted; evicted items are the drops.
    EXPECT_EQ(c.pushed, std::uint64_t(kProducers * kPerProducer));
    EXPECT_EQ(c.popped + c.dropped, c.pushed);
  }
  EXPECT_LE(c.high_water, 8u);
}

TEST(BoundedQueue, DropNewestCountsRefusedItems) {
  checkAccountingUnderOverflow(OverflowPolicy::kDropNewest);
}
TEST(BoundedQueue, DropOldestCountsEvictedItems) {
  checkAccountingUnderOverflow(OverflowPolicy::kDropOldest);
}

TEST(BoundedQueue, DropOldestKeepsTheFreshestItems) {
  BoundedQueue<int> queue(3, OverflowPolicy::kDropOldest);
  for (int i = 0; i < 10; ++i)
    EXPECT_TRUE(queue.push(i));
  std::vector<int> out;
  while (auto v = queue.tryPop())
    out.push_back(*v);
  EXPECT_EQ(out, (std::vector<int>{7, 8, 9}));
  EXPECT_EQ(queue.counters().dropped, 7u);
}

TEST(BoundedQueue, CloseWakesBlockedProducerAndKeepsQueuedItems) {
  BoundedQueue<int> queue(1, OverflowPolicy::kBlock);
  ASSERT_TRUE(queue.push(1));
  std::atomic<bool> result{true};
  std::thread producer([&] { result = queue.push(2); });
  std::this_thread::sleep_for(20ms);
  queue.close();
  producer.join();
  EXPECT_FALSE(result.load());
  EXPECT_FALSE(queue.push(3));
  auto v = queue.tryPop();
  ASSERT_TRUE(v.has_value());
  EXPECT_EQ(*v, 1);
  EXPECT_FALSE(queue.tryPop().has_value());
}

TEST(BoundedQueue, PopTimesOutOnEmptyQueue) {
  BoundedQueue<int> queue(4, OverflowPolicy::kDropNewest);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_FALSE(queue.pop(20ms).has_value());
  EXPECT_GE(std::chrono::steady_clock::now() - start, 15ms);
}

TEST(BoundedQueue, PolicyNames) {
  EXPECT_EQ(parseOverflowPolicy("drop_oldest"), OverflowPolicy::kDropOldest);
  EXPECT_STREQ(overflowPolicyName(OverflowPolicy::kBlock), "block");
  EXPECT_THROW(parseOverflowPolicy("drop_some"), std::invalid_argument);
  EXPECT_THROW(BoundedQueue<int>(0, OverflowPolicy::kBlock), std::invalid_argument);
}

}  // namespace
}  // namespace modslam
