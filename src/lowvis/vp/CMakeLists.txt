# lowvis_vp: FSG segment grouping, vanishing points and the horizon.
lowvis_add_library(lowvis_vp
  SOURCES fsg.cc vanishing_points.cc
  DEPS lowvis_core lowvis_lines opencv_calib3d)

# Tests render synthetic scenes with lowvis_eval (a test-only dependency).
lowvis_add_test(lowvis_vp_test
  SOURCES fsg_test.cc vanishing_points_test.cc
  DEPS lowvis_vp lowvis_eval)

lowvis_add_test(lowvis_vp_data_test
  SOURCES vp_data_test.cc
  DEPS lowvis_vp lowvis_eval
  LABELS data)
