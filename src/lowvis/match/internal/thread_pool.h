// A small persistent worker pool for the matchers. lowvis::ParallelFor starts
// fresh std::threads on every call (about 40 us here), which is 10 % of a
// 2000 x 2000 Hamming kNN on two threads; waking parked workers is cheaper.
// Semantics are those of ParallelFor: fn(i) for i in [begin, end) on up to
// `threads` threads (0 = all hardware threads), the caller takes part, the
// first exception is rethrown after every index has finished or been
// skipped. One job runs at a time; a call made while the pool is busy
// (another thread, or a nested call from inside fn) falls back to
// lowvis::ParallelFor, so it never deadlocks.
#pragma once

#include <functional>

namespace lowvis::match_internal {

void PoolParallelFor(int begin, int end, int threads, const std::function<void(int)>& fn);

// Call before preparing a job for PoolParallelFor with `threads`: wakes the
// idle workers so that their wake-up overlaps the preparation.
void PoolPrewake(int threads);

}  // namespace lowvis::match_internal
