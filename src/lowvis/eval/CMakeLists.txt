lowvis_add_library(lowvis_eval
  SOURCES data.cc yorkurban.cc homography_io.cc line_metrics.cc synthetic.cc report.cc
          text_rows.cc line_runs.cc vp_metrics.cc matching_metrics.cc plot.cc
          sequences.cc vpr_metrics.cc place_datasets.cc matching_runs.cc npy.cc place_runs.cc
  DEPS lowvis_core lowvis_geometry lowvis_lines lowvis_features lowvis_match lowvis_place opencv_calib3d nlohmann_json::nlohmann_json)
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
