#include <gtest/gtest.h>

#include <thread>

#include "hida/core/bounded_queue.hpp"

using namespace std::chrono_literals;
using hida::BoundedQueue;

TEST(BoundedQueue, DropsOldestAndCounts) {
  BoundedQueue<int> q(3);
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(q.push(i));
  EXPECT_EQ(q.dropped(), 2u);
  EXPECT_EQ(*q.try_pop(), 2);
  EXPECT_EQ(*q.try_pop(), 3);
  EXPECT_EQ(*q.try_pop(), 4);
  EXPECT_FALSE(q.try_pop());
}

TEST(BoundedQueue, RefuseModeKeepsTheOldItems) {
  BoundedQueue<int> q(2, BoundedQueue<int>::WhenFull::refuse);
  EXPECT_TRUE(q.push(1));
  EXPECT_TRUE(q.push(2));
  EXPECT_FALSE(q.push(3));
  EXPECT_EQ(*q.try_pop(), 1);
  EXPECT_EQ(q.dropped(), 1u);
}

TEST(BoundedQueue, PopTimesOutAndCloseWakesWaiters) {
  BoundedQueue<int> q(4);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_FALSE(q.pop(20ms));
  EXPECT_GE(std::chrono::steady_clock::now() - t0, 20ms);
  std::thread waiter([&] { EXPECT_FALSE(q.pop(10s)); });
  std::this_thread::sleep_for(10ms);
  q.close();
  waiter.join();  // returns long before 10 s
  EXPECT_FALSE(q.push(1));
}

TEST(BoundedQueue, ProducersAndConsumerLoseNothingInRefuseMode) {
  BoundedQueue<int> q(64, BoundedQueue<int>::WhenFull::refuse);
  constexpr int kPerProducer = 20000;
  std::atomic<long> pushed_sum{0};
  std::vector<std::thread> producers;
  for (int p = 0; p < 3; ++p)
    producers.emplace_back([&, p] {
      for (int i = 0; i < kPerProducer; ++i) {
        const int v = p * kPerProducer + i;
        while (!q.push(v)) std::this_thread::yield();
        pushed_sum += v;
      }
    });
  long popped_sum = 0;
  int popped = 0;
  while (popped < 3 * kPerProducer)
    if (auto v = q.pop(1s)) popped_sum += *v, ++popped;
  for (auto& t : producers) t.join();
  EXPECT_EQ(popped_sum, pushed_sum.load());
}
