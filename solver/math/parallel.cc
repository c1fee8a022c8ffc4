// SPDX-License-Identifier: Apache-2.0
// The thread count of a `num_threads` option.
#include "solver/math/parallel.h"

namespace plumb {

int ResolveNumThreads(int num_threads) {
  if (num_threads > 0) return num_threads;
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

}  // namespace plumb
