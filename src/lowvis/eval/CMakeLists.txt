lowvis_add_library(lowvis_eval
  SOURCES data.cc yorkurban.cc homography_io.cc line_metrics.cc synthetic.cc report.cc
          text_rows.cc line_runs.cc vp_metrics.cc matching_metrics.cc plot.cc
          sequences.cc vpr_metrics.cc place_datasets.cc matching_runs.cc npy.cc place_runs.cc
          tum.cc trajectory_metrics.cc trajectory_plot.cc rgbd_synthetic.cc slam_runs.cc
  DEPS lowvis_core lowvis_geometry lowvis_lines lowvis_features lowvis_match lowvis_place lowvis_slam opencv_calib3d nlohmann_json::nlohmann_json)
target_compile_definitions(lowvis_eval PRIVATE
  LOWVIS_DEFAULT_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")

lowvis_add_test(lowvis_eval_test
  SOURCES line_metrics_test.cc eval_test.cc matching_metrics_test.cc sequences_test.cc
          vpr_metrics_test.cc npy_test.cc
  DEPS lowvis_eval)

lowvis_add_test(lowvis_eval_data_test
  SOURCES eval_data_test.cc vpr_metrics_golden_test.cc place_runs_data_test.cc
  DEPS lowvis_eval
  LABELS data)

lowvis_add_test(lowvis_vp_metrics_test
  SOURCES vp_metrics_test.cc plot_test.cc
  DEPS lowvis_eval)

lowvis_add_test(lowvis_tum_test
  SOURCES tum_test.cc trajectory_metrics_test.cc
  DEPS lowvis_eval)

lowvis_add_test(lowvis_tum_data_test
  SOURCES tum_data_test.cc
  DEPS lowvis_eval
  LABELS data)

lowvis_add_test(lowvis_rgbd_synthetic_test
  SOURCES rgbd_synthetic_test.cc
  DEPS lowvis_eval)

lowvis_add_test(lowvis_slam_data_test
  SOURCES slam_runs_data_test.cc
  DEPS lowvis_eval
  LABELS data)

lowvis_add_test(lowvis_slam_runs_test
  SOURCES slam_runs_test.cc
  DEPS lowvis_eval)
