add_executable(lowvis main.cc cli_common.cc cmd_lines.cc cmd_bench.cc cmd_eval.cc cmd_demo.cc)
target_compile_options(lowvis PRIVATE ${LOWVIS_WARNINGS})
target_link_libraries(lowvis PRIVATE lowvis_baselines lowvis_eval CLI11::CLI11 nlohmann_json::nlohmann_json)

lowvis_add_test(lowvis_cli_test
  SOURCES cli_test.cc
  DEPS lowvis_core nlohmann_json::nlohmann_json)
if(LOWVIS_BUILD_TESTS)
  add_dependencies(lowvis_cli_test lowvis)
  target_compile_definitions(lowvis_cli_test PRIVATE LOWVIS_CLI_PATH="$<TARGET_FILE:lowvis>")
endif()
