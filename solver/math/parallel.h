// SPDX-License-Identifier: Apache-2.0
// The one thread loop of plumb: ParallelFor over an index range, and the thread count that a
// `num_threads` option (0 = one per hardware thread) stands for.
//
// Determinism: ParallelFor hands the indices out one at a time to whichever thread is free, so
// the order in which they run depends on the schedule. Results do not depend on the thread count
// as long as fn(i) writes only what belongs to index i. A reduction that must be cheap splits the
// range into a fixed number of chunks with ChunkBegin() and accumulates per chunk: its sum then
// depends on the number of chunks (as a parallel sum does), not on the schedule.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <thread>
#include <utility>
#include <vector>

namespace plumb {

// `num_threads` when > 0, else the number of hardware threads (at least 1).
int ResolveNumThreads(int num_threads);

// Calls fn(i) once for every i in [0, n), on min(num_threads, n) threads of which the calling
// thread is one; returns when every call has returned. With one thread (or n <= 1) the calls run
// on the calling thread in increasing order. fn must be safe to call concurrently for different
// indices.
template <typename Fn>
void ParallelFor(int n, int num_threads, Fn&& fn) {
  if (n <= 0) return;
  const int threads = std::max(1, std::min(num_threads, n));
  if (threads == 1) {
    for (int i = 0; i < n; ++i) fn(i);
    return;
  }
  std::atomic<int> next{0};
  auto work = [&]() {
    for (int i = next++; i < n; i = next++) fn(i);
  };
  std::vector<std::thread> workers;
  workers.reserve(threads - 1);
  for (int t = 1; t < threads; ++t) workers.emplace_back(work);
  work();
  for (std::thread& w : workers) w.join();
}

// First index of chunk `chunk` when [0, n) is cut into `num_chunks` contiguous chunks of sizes
// that differ by at most one: chunk k is [ChunkBegin(n, k, m), ChunkBegin(n, k + 1, m)).
inline int ChunkBegin(int n, int chunk, int num_chunks) {
  return static_cast<int>(static_cast<int64_t>(n) * chunk / num_chunks);
}

// How many chunks a reduction over n items uses on `num_threads` threads (0 = one per hardware
// thread): one per thread, but no more than one per `min_chunk_size` items beyond the first.
inline int NumChunks(int n, int num_threads, int min_chunk_size) {
  return std::max(1, std::min(ResolveNumThreads(num_threads), n / min_chunk_size + 1));
}

// Calls fn(chunk, begin, end) for each of the `num_chunks` chunks [begin, end) of [0, n)
// (ChunkBegin), one thread per chunk.
template <typename Fn>
void ParallelForChunks(int n, int num_chunks, Fn&& fn) {
  ParallelFor(num_chunks, num_chunks, [&](int k) {
    fn(k, ChunkBegin(n, k, num_chunks), ChunkBegin(n, k + 1, num_chunks));
  });
}

}  // namespace plumb
