// SPDX-License-Identifier: Apache-2.0
// Tests of ParallelFor and ChunkBegin: every index exactly once, results independent of the
// thread count, chunks that partition the range.
#include "solver/math/parallel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

namespace plumb {
namespace {

TEST(ParallelFor, CallsEveryIndexExactlyOnce) {
  for (int threads : {0, 1, 2, 3, 8}) {
    for (int n : {0, 1, 2, 7, 1000}) {
      std::vector<std::atomic<int>> calls(n);
      ParallelFor(n, threads, [&](int i) { ++calls[i]; });
      for (int i = 0; i < n; ++i) {
        EXPECT_EQ(calls[i].load(), 1) << "n " << n << " threads " << threads;
      }
    }
  }
}

TEST(ParallelFor, ResultsDoNotDependOnTheThreadCount) {
  const int n = 513;
  auto run = [&](int threads) {
    std::vector<double> out(n);
    ParallelFor(n, threads, [&](int i) {
      double x = i;
      for (int k = 0; k < 200; ++k) x = std::sin(x) + 0.001 * k;
      out[i] = x;
    });
    return out;
  };
  const std::vector<double> one = run(1);
  for (int threads : {2, 3, 16}) EXPECT_EQ(run(threads), one) << threads;
}

TEST(ParallelFor, RunsOnTheCallerAndTheOtherThreadsAtOnce) {
  // Each call waits (up to 10 s) until every thread has started one: with as many indices as
  // threads, each thread, the caller included, then runs exactly one of them, concurrently.
  const int threads = 3;
  const std::thread::id caller = std::this_thread::get_id();
  std::mutex mutex;
  std::condition_variable started;
  std::set<std::thread::id> seen;
  ParallelFor(threads, threads, [&](int) {
    std::unique_lock<std::mutex> lock(mutex);
    seen.insert(std::this_thread::get_id());
    started.notify_all();
    started.wait_for(lock, std::chrono::seconds(10),
                     [&] { return static_cast<int>(seen.size()) == threads; });
  });
  EXPECT_EQ(static_cast<int>(seen.size()), threads);
  EXPECT_EQ(seen.count(caller), 1u);
}

TEST(ParallelFor, OneThreadRunsInOrderOnTheCaller) {
  std::vector<int> order;
  const std::thread::id caller = std::this_thread::get_id();
  ParallelFor(5, 1, [&](int i) {
    EXPECT_EQ(std::this_thread::get_id(), caller);
    order.push_back(i);
  });
  EXPECT_EQ(order, (std::vector<int>{0, 1, 2, 3, 4}));
}

TEST(ResolveNumThreads, ZeroMeansTheHardware) {
  EXPECT_EQ(ResolveNumThreads(3), 3);
  EXPECT_GE(ResolveNumThreads(0), 1);
  EXPECT_GE(ResolveNumThreads(-1), 1);
}

TEST(ChunkBegin, ChunksPartitionTheRangeEvenly) {
  for (int n : {0, 1, 5, 100, 1001}) {
    for (int chunks : {1, 2, 3, 7}) {
      EXPECT_EQ(ChunkBegin(n, 0, chunks), 0);
      EXPECT_EQ(ChunkBegin(n, chunks, chunks), n);
      for (int k = 0; k < chunks; ++k) {
        const int size = ChunkBegin(n, k + 1, chunks) - ChunkBegin(n, k, chunks);
        EXPECT_GE(size, n / chunks);
        EXPECT_LE(size, n / chunks + 1);
      }
    }
  }
}

}  // namespace
}  // namespace plumb
