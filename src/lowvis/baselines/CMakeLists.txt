# Comparison baselines (OpenCV and opencv_contrib) behind lowvis interfaces.
lowvis_add_library(lowvis_baselines
  SOURCES line_baselines.cc
  DEPS lowvis_lines opencv_imgproc opencv_ximgproc opencv_line_descriptor)

lowvis_add_test(lowvis_baselines_test
  SOURCES line_baselines_test.cc
  DEPS lowvis_baselines)
