find_package(Ceres 2.1 REQUIRED)

lowvis_add_library(lowvis_slam
  SOURCES rgbd_frame.cc odometry.cc keyframe_policy.cc loop_detector.cc link_estimator.cc
          pose_graph.cc slam_system.cc slam_options.cc pose_refinement.cc
  DEPS lowvis_core lowvis_geometry lowvis_features lowvis_match lowvis_place Ceres::ceres)

lowvis_add_test(lowvis_pose_graph_test
  SOURCES pose_graph_test.cc
  DEPS lowvis_slam)

lowvis_add_test(lowvis_slam_test
  SOURCES slam_test.cc
  DEPS lowvis_slam)
