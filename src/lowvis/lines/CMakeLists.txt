# The validation kernel's AVX2 path gets -mavx2 in its own translation unit
# (never -march=native); elsed_kernels.cc calls it when the CPU has AVX2.
set(LOWVIS_LINES_KERNELS)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64|i.86)$")
  list(APPEND LOWVIS_LINES_KERNELS internal/elsed_validate_avx2.cc)
  set_source_files_properties(internal/elsed_validate_avx2.cc PROPERTIES COMPILE_OPTIONS "-mavx2")
endif()

lowvis_add_library(lowvis_lines
  SOURCES elsed.cc internal/elsed_kernels.cc ${LOWVIS_LINES_KERNELS}
  DEPS lowvis_core opencv_imgproc)

# Tests render synthetic scenes with lowvis_eval (a test-only dependency).
lowvis_add_test(lowvis_lines_test
  SOURCES elsed_test.cc elsed_kernels_test.cc
  DEPS lowvis_lines lowvis_eval)

lowvis_add_test(lowvis_lines_alloc_test
  SOURCES elsed_alloc_test.cc
  DEPS lowvis_lines)
