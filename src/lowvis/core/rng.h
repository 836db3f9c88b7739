// Seeded random number generation: every random choice in lowvis takes a seed.
#pragma once

#include <cstdint>
#include <random>

namespace lowvis {

// A deterministic generator (std::mt19937_64) with convenience draws.
class Rng {
 public:
  explicit Rng(uint64_t seed) : engine_(seed) {}
  // Uniform real in [lo, hi).
  double Uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(engine_); }
  // Uniform integer in [lo, hi].
  int UniformInt(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(engine_); }
  // Normal with the given mean and standard deviation.
  double Normal(double mean, double stddev) { return std::normal_distribution<double>(mean, stddev)(engine_); }
  // The underlying engine, for std:: distributions and shuffles.
  std::mt19937_64& engine() { return engine_; }

 private:
  std::mt19937_64 engine_;
};

}  // namespace lowvis
