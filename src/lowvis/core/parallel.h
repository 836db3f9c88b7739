// Parallel helpers: a fork-join over an index range on a persistent pool.
#pragma once

#include <functional>

namespace lowvis {

// Number of threads to use for a request: `requested` if > 0, else the number
// of hardware threads (at least 1).
int ResolveThreads(int requested);

// Calls fn(i) for every i in [begin, end) using up to `threads` threads
// (ResolveThreads semantics); the caller takes part. Indices are handed out
// one at a time to whichever thread is free, in increasing order. The first
// exception thrown by `fn` is rethrown in the caller after every index has
// finished or been skipped. fn must be safe to call concurrently for
// different indices.
// The helpers are persistent workers that spin up to 200 us after a job
// before sleeping. One job runs on them at a time: a call made while they are
// busy (from another thread, or nested inside fn) runs on fresh threads
// instead, so it never deadlocks. Thread-safe.
void ParallelFor(int begin, int end, int threads, const std::function<void(int)>& fn);

// Optional: call before preparing a job for ParallelFor with `threads`, so
// that sleeping workers wake up while the caller prepares it.
void ParallelPrewake(int threads);

}  // namespace lowvis
