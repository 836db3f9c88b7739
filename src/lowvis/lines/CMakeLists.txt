lowvis_add_library(lowvis_lines
  SOURCES elsed.cc internal/elsed_kernels.cc
  DEPS lowvis_core opencv_imgproc)

# Tests render synthetic scenes with lowvis_eval (a test-only dependency).
lowvis_add_test(lowvis_lines_test
  SOURCES elsed_test.cc elsed_kernels_test.cc
  DEPS lowvis_lines lowvis_eval)

lowvis_add_test(lowvis_lines_alloc_test
  SOURCES elsed_alloc_test.cc
  DEPS lowvis_lines)
