lowvis_add_benchmark(lowvis_lines_benchmark
  SOURCES lines_benchmark.cc
  DEPS lowvis_lines lowvis_baselines lowvis_eval)
