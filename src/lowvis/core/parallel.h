// Parallel helpers: a bounded std::thread fork-join over an index range.
#pragma once

#include <functional>

namespace lowvis {

// Number of threads to use for a request: `requested` if > 0, else the number
// of hardware threads (at least 1).
int ResolveThreads(int requested);

// Calls fn(i) for every i in [begin, end) using up to `threads` threads
// (ResolveThreads semantics). Indices are split into contiguous chunks, so the
// work per index should be similar. The first exception thrown by `fn` is
// rethrown in the caller after all threads have joined. fn must be safe to call
// concurrently for different indices.
void ParallelFor(int begin, int end, int threads, const std::function<void(int)>& fn);

}  // namespace lowvis
