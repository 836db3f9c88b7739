lowvis_add_library(lowvis_geometry
  SOURCES homography.cc
  DEPS lowvis_core opencv_calib3d)

lowvis_add_test(lowvis_geometry_test
  SOURCES homography_test.cc
  DEPS lowvis_geometry)
