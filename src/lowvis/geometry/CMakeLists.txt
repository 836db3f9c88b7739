find_package(Eigen3 3.3 REQUIRED NO_MODULE)
lowvis_add_library(lowvis_geometry
  SOURCES homography.cc camera.cc rigid_transform.cc pnp.cc
  DEPS lowvis_core opencv_calib3d Eigen3::Eigen)

lowvis_add_test(lowvis_geometry_test
  SOURCES homography_test.cc camera_test.cc rigid_transform_test.cc pnp_test.cc
  DEPS lowvis_geometry)
