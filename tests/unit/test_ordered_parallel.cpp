// core::ordered_parallel: results consumed in order whatever the thread count, at most
// `window` items ahead, and failures surfacing in item order.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>
#include <vector>

#include "pipescan/core/ordered_parallel.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using pipescan::core::ordered_parallel;

TEST(OrderedParallel, ConsumesInOrderWithUnevenWork) {
  for (int threads : {1, 2, 5}) {
    std::vector<size_t> seen;
    ordered_parallel<size_t>(
        200, threads, 8,
        [](size_t i) {
          if (i % 7 == 0) std::this_thread::sleep_for(std::chrono::microseconds(300));
          return i * i;
        },
        [&](size_t i, size_t& v) {
          EXPECT_EQ(v, i * i);
          seen.push_back(i);
        });
    ASSERT_EQ(seen.size(), 200u) << threads;
    for (size_t i = 0; i < seen.size(); ++i) EXPECT_EQ(seen[i], i);
  }
  bool called = false;
  ordered_parallel<int>(0, 2, 4, [](size_t) { return 0; }, [&](size_t, int&) { called = true; });
  EXPECT_FALSE(called);
}

TEST(OrderedParallel, NoMoreThanTheWindowAhead) {
  std::atomic<long> started{0};
  long consumed = 0, worst = 0;
  ordered_parallel<int>(
      300, 4, 6,
      [&](size_t) {
        ++started;
        return 1;
      },
      [&](size_t, int&) {
        ++consumed;
        worst = std::max(worst, started.load() - consumed);
        std::this_thread::sleep_for(std::chrono::microseconds(50));  // a slow writer
      });
  EXPECT_EQ(consumed, 300);
  EXPECT_LE(worst, 6);
}

TEST(OrderedParallel, FirstFailureInItemOrderAndConsumerFailureStops) {
  for (int threads : {1, 3}) {
    std::vector<size_t> seen;
    try {
      ordered_parallel<int>(
          100, threads, 8,
          [](size_t i) {
            if (i == 40) std::this_thread::sleep_for(std::chrono::milliseconds(2));
            if (i == 40 || i == 45) throw std::runtime_error("item " + std::to_string(i));
            return int(i);
          },
          [&](size_t i, int&) { seen.push_back(i); });
      ADD_FAILURE() << "no exception";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "item 40");
    }
    EXPECT_EQ(seen.size(), 40u) << "the items before the failing one are consumed, as in a serial loop";
  }
  EXPECT_THROW(ordered_parallel<int>(
                   1000, 2, 4, [](size_t i) { return int(i); },
                   [](size_t i, int&) {
                     if (i == 10) throw std::logic_error("writer");
                   }),
               std::logic_error);
}

}}  // namespace PIPESCAN_TEST_UNIT
