# Exchangeable detectors and descriptors: OpenCV's, and the project's own BRIEF, DAISY, SURF and
# single-scale SIFT descriptor
# (SURF only with AEROGRASP_WITH_SURF: it is patent-encumbered in some places).
set(AEROGRASP_FEATURES_SRCS features.cc brief.cc daisy.cc sift_fast.cc)
if(AEROGRASP_WITH_SURF)
  list(APPEND AEROGRASP_FEATURES_SRCS surf.cc)
endif()

aerograsp_add_library(NAME aerograsp_features
  SRCS ${AEROGRASP_FEATURES_SRCS}
  PUBLIC_LINK aerograsp_io
)
if(AEROGRASP_WITH_SURF)
  target_compile_definitions(aerograsp_features PUBLIC AEROGRASP_WITH_SURF)
endif()

aerograsp_add_test(NAME features_descriptors_test SRCS descriptors_test.cc
  LINK aerograsp_features)
aerograsp_add_test(NAME features_quality_test SRCS features_quality_test.cc
  LINK aerograsp_features)
aerograsp_add_test(NAME features_sift_fast_test SRCS sift_fast_test.cc
  LINK aerograsp_features)
