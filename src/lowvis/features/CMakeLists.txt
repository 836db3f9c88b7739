# lowvis_features: keypoint detectors (our ORB-style pyramid and grid detectors,
# OpenCV adapters), the descriptor interface, our BRIEF and OpenCV adapters.
lowvis_add_library(lowvis_features
  SOURCES keypoint_detector.cc orb_detector.cc internal/fast.cc descriptor_extractor.cc brief.cc
  DEPS lowvis_core opencv_features2d opencv_imgproc)

lowvis_add_test(lowvis_features_test
  SOURCES keypoint_detector_test.cc brief_test.cc descriptor_conformance_test.cc
  DEPS lowvis_features lowvis_learned lowvis_eval)
