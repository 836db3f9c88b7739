// Wall-clock timing and summary statistics of repeated measurements.
#pragma once

#include <chrono>
#include <vector>

namespace lowvis {

// Monotonic stopwatch started at construction.
class Timer {
 public:
  Timer() : start_(Clock::now()) {}
  // Restarts the stopwatch.
  void Reset() { start_ = Clock::now(); }
  // Milliseconds since construction or the last Reset().
  [[nodiscard]] double ElapsedMs() const {
    return std::chrono::duration<double, std::milli>(Clock::now() - start_).count();
  }

 private:
  using Clock = std::chrono::steady_clock;
  Clock::time_point start_;
};

// Median, minimum and maximum of a sample; all 0 for an empty sample.
struct SampleStats {
  double median = 0;  // middle value (mean of the two middle ones for even sizes)
  double min = 0;     // smallest value
  double max = 0;     // largest value
  double mean = 0;    // arithmetic mean
  int count = 0;      // sample size
};

// Summarises `values` (taken by value: it is partially sorted).
SampleStats Summarize(std::vector<double> values);

}  // namespace lowvis
