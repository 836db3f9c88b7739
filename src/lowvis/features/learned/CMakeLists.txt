# lowvis_learned: BEBLID, BAD and HashSIFT extraction with our own trained
# tables. The tables in data/descriptors/*.txt are compiled into the library
# (generated embedded_tables.cc), so an installed binary needs no data path.
file(GLOB LOWVIS_DESCRIPTOR_TABLES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/data/descriptors/*.txt)
set(LOWVIS_EMBEDDED_TABLES_CC ${CMAKE_CURRENT_BINARY_DIR}/embedded_tables.cc)
add_custom_command(
  OUTPUT ${LOWVIS_EMBEDDED_TABLES_CC}
  COMMAND ${CMAKE_COMMAND} -DOUT=${LOWVIS_EMBEDDED_TABLES_CC} "-DFILES=${LOWVIS_DESCRIPTOR_TABLES}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_tables.cmake
  DEPENDS ${LOWVIS_DESCRIPTOR_TABLES} ${CMAKE_CURRENT_SOURCE_DIR}/embed_tables.cmake
  COMMENT "Embedding descriptor tables"
  VERBATIM)

lowvis_add_library(lowvis_learned
  SOURCES learned_tables.cc box_descriptor.cc hashsift.cc learned_descriptor.cc
          ${LOWVIS_EMBEDDED_TABLES_CC}
  DEPS lowvis_core lowvis_features opencv_imgproc)

# No errno from sqrt, so that the histogram loops vectorise.
set_source_files_properties(hashsift.cc PROPERTIES COMPILE_OPTIONS -fno-math-errno)

lowvis_add_test(lowvis_learned_test
  SOURCES learned_test.cc learned_reference.cc
  DEPS lowvis_learned)

# Speed check against OpenCV's ORB and SIFT descriptors (not built by default).
add_executable(lowvis_learned_speed EXCLUDE_FROM_ALL tools/learned_speed.cc)
target_compile_options(lowvis_learned_speed PRIVATE ${LOWVIS_WARNINGS})
target_link_libraries(lowvis_learned_speed PRIVATE lowvis_learned)
add_executable(lowvis_learned_match_check EXCLUDE_FROM_ALL tools/learned_match_check.cc)
target_compile_options(lowvis_learned_match_check PRIVATE ${LOWVIS_WARNINGS})
target_link_libraries(lowvis_learned_match_check PRIVATE lowvis_learned lowvis_eval opencv_features2d)
