# lowvis_train: patch mining, BEBLID boosting, BAD greedy triplet selection,
# HashSIFT projection learning, patch-level evaluation.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
lowvis_add_library(lowvis_train
  SOURCES patch_mining.cc patch_eval.cc trainers.cc
  DEPS lowvis_learned lowvis_features lowvis_match lowvis_eval lowvis_core Eigen3::Eigen)

# Mines YorkUrban patches (skips without the data).
lowvis_add_test(lowvis_train_test
  SOURCES train_test.cc
  DEPS lowvis_train
  LABELS data)

# A private executable with only `train` and `eval patches` (the same command
# files the lowvis CLI registers), for scripts/train_descriptors.sh before
# integration and for testing. Not built by default.
add_executable(lowvis_train_tool EXCLUDE_FROM_ALL
  tools/train_tool_main.cc
  ${PROJECT_SOURCE_DIR}/apps/lowvis/cmd_train.cc
  ${PROJECT_SOURCE_DIR}/apps/lowvis/cmd_eval_patches.cc
  ${PROJECT_SOURCE_DIR}/apps/lowvis/cli_common.cc)
target_include_directories(lowvis_train_tool PRIVATE ${PROJECT_SOURCE_DIR}/apps/lowvis)
target_compile_options(lowvis_train_tool PRIVATE ${LOWVIS_WARNINGS})
target_link_libraries(lowvis_train_tool PRIVATE lowvis_train lowvis_eval lowvis_lines CLI11::CLI11
  nlohmann_json::nlohmann_json)

# Strong-viewpoint validation sequences from held-out images (not built by default).
add_executable(lowvis_hard_sequences EXCLUDE_FROM_ALL tools/hard_sequences.cc)
target_compile_options(lowvis_hard_sequences PRIVATE ${LOWVIS_WARNINGS})
target_link_libraries(lowvis_hard_sequences PRIVATE lowvis_eval lowvis_core)
