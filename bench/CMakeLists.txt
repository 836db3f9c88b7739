lowvis_add_benchmark(lowvis_lines_benchmark
  SOURCES lines_benchmark.cc
  DEPS lowvis_lines lowvis_baselines lowvis_eval)

# One benchmark executable per layer; each is added once its layer and source exist.
foreach(layer vp features match)
  if(TARGET lowvis_${layer} AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}_benchmark.cc)
    lowvis_add_benchmark(lowvis_${layer}_benchmark
      SOURCES ${layer}_benchmark.cc
      DEPS lowvis_${layer} lowvis_eval)
  endif()
endforeach()
