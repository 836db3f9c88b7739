#include "lowvis/core/parallel.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace lowvis {
namespace {

// Fresh std::threads for one job: the fallback when the pool is busy.
void FreshThreadsFor(int begin, int end, int t, const std::function<void(int)>& fn) {
  std::atomic<int> next{begin};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto worker = [&]() {
    for (;;) {
      const int i = next.fetch_add(1);
      if (i >= end) return;
      try {
        fn(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        next.store(end);
        return;
      }
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(static_cast<size_t>(t - 1));
  for (int k = 1; k < t; ++k) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();
  if (error) std::rethrow_exception(error);
}

// A persistent worker pool. Starting fresh std::threads costs about 40 us per
// call here, and a thread that has just been created or woken can wait much
// longer for a CPU on a VM; parked workers that spin briefly after each job
// pick up back-to-back jobs within microseconds.
class Pool {
 public:
  ~Pool() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
      stopping_.store(true, std::memory_order_release);
    }
    wake_.notify_all();
    for (std::thread& t : workers_) t.join();
  }

  // Wakes the sleeping workers without a job, so that they spin (up to
  // kSpin) for the job the caller is about to post: the condition-variable
  // wake-up then overlaps the caller's preparation. No-op while a job runs.
  void Prewake() {
    std::unique_lock<std::mutex> busy(busy_, std::try_to_lock);
    if (!busy.owns_lock()) return;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (workers_.empty()) return;
      fn_ = nullptr;
      participants_ = 0;  // nobody takes a ticket
      tickets_ = 0;
      pending_ = 0;
      pending_atomic_.store(0, std::memory_order_release);
      ++generation_;
      posted_.store(generation_, std::memory_order_release);
    }
    wake_.notify_all();
  }

  // False if another job is running (the caller should fall back).
  bool TryRun(int begin, int end, int threads, const std::function<void(int)>& fn) {
    std::unique_lock<std::mutex> busy(busy_, std::try_to_lock);
    if (!busy.owns_lock()) return false;
    const int helpers = threads - 1;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      while (static_cast<int>(workers_.size()) < helpers) {
        // A new worker must see this job: it starts from the current generation.
        workers_.emplace_back([this, g = generation_] { WorkerLoop(g); });
      }
      fn_ = &fn;
      next_.store(begin);
      end_ = end;
      error_ = nullptr;
      participants_ = helpers;
      tickets_ = 0;
      pending_ = helpers;
      pending_atomic_.store(helpers, std::memory_order_release);
      ++generation_;
      posted_.store(generation_, std::memory_order_release);
    }
    wake_.notify_all();
    Work();
    // Spin briefly for the helpers before sleeping: a condition-variable
    // wake-up costs tens of microseconds, a sizeable part of a 0.4 ms job.
    SpinUntil([this] { return pending_atomic_.load(std::memory_order_acquire) == 0; });
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, [this] { return pending_ == 0; });
    fn_ = nullptr;
    if (error_) {
      std::exception_ptr e = error_;
      error_ = nullptr;
      lock.unlock();
      std::rethrow_exception(e);
    }
    return true;
  }

 private:
  void Work() {
    for (;;) {
      const int i = next_.fetch_add(1);
      if (i >= end_) return;
      try {
        (*fn_)(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex_);
        if (!error_) error_ = std::current_exception();
        next_.store(end_);
        return;
      }
    }
  }

  // Spins for at most kSpin while !done(); returns done(). For the first
  // kBusy the core only pauses between checks: a sched_yield per check, as
  // before, cost about 1 us of latency per hand-over on a VM (an empty
  // two-thread job, BM_ParallelForEmptyJob in bench/match_benchmark.cc:
  // 1.67 us before, 0.80 us now). After that the spin yields, so that more
  // threads than cores still progress.
  template <typename F>
  static bool SpinUntil(F done) {
    using Clock = std::chrono::steady_clock;
    constexpr auto kBusy = std::chrono::microseconds(20);
    constexpr auto kSpin = std::chrono::microseconds(200);
    const auto start = Clock::now();
    for (;;) {
      for (int k = 0; k < 64; ++k) {
        if (done()) return true;
        CpuRelax();
      }
      if (Clock::now() - start >= kBusy) break;
    }
    while (!done()) {
      if (Clock::now() - start >= kSpin) return false;
      std::this_thread::yield();
    }
    return true;
  }

  static void CpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#elif defined(__aarch64__)
    asm volatile("yield");
#endif
  }

  void WorkerLoop(uint64_t seen) {
    for (;;) {
      bool take = false;
      // The next job usually follows soon: spin before sleeping.
      SpinUntil([&] {
        return posted_.load(std::memory_order_acquire) != seen || stopping_.load(std::memory_order_acquire);
      });
      {
        std::unique_lock<std::mutex> lock(mutex_);
        wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
        if (stop_) return;
        seen = generation_;
        take = tickets_ < participants_;
        if (take) ++tickets_;
      }
      if (!take) continue;
      Work();
      std::lock_guard<std::mutex> lock(mutex_);
      --pending_;
      pending_atomic_.store(pending_, std::memory_order_release);
      if (pending_ == 0) done_.notify_one();
    }
  }

  std::mutex busy_;   // held by the caller for the whole job
  std::mutex mutex_;  // guards the fields below (next_ is atomic)
  std::condition_variable wake_, done_;
  std::vector<std::thread> workers_;
  const std::function<void(int)>* fn_ = nullptr;
  std::atomic<int> next_{0};
  int end_ = 0;
  std::exception_ptr error_;
  int participants_ = 0, tickets_ = 0, pending_ = 0;
  uint64_t generation_ = 0;
  bool stop_ = false;
  // Lock-free mirrors of generation_, stop_ and pending_ for the spin phases.
  std::atomic<uint64_t> posted_{0};
  std::atomic<bool> stopping_{false};
  std::atomic<int> pending_atomic_{0};
};

Pool& GetPool() {
  static Pool pool;
  return pool;
}

}  // namespace

int ResolveThreads(int requested) {
  if (requested > 0) return requested;
  const unsigned hw = std::thread::hardware_concurrency();
  return hw == 0 ? 1 : static_cast<int>(hw);
}

void ParallelPrewake(int threads) {
  if (ResolveThreads(threads) > 1) GetPool().Prewake();
}

void ParallelFor(int begin, int end, int threads, const std::function<void(int)>& fn) {
  if (end <= begin) return;
  const int t = std::min(ResolveThreads(threads), end - begin);
  if (t <= 1) {
    for (int i = begin; i < end; ++i) fn(i);
    return;
  }
  if (!GetPool().TryRun(begin, end, t, fn)) FreshThreadsFor(begin, end, t, fn);
}

}  // namespace lowvis
