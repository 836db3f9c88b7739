lowvis_add_library(lowvis_place
  SOURCES global_descriptor.cc gist.cc raw_pixels.cc sequence_matching.cc vocabulary.cc bow_database.cc
  DEPS lowvis_core opencv_imgproc opencv_objdetect)

lowvis_add_test(lowvis_place_test
  SOURCES place_test.cc vocabulary_test.cc
  DEPS lowvis_place)
