# The drone-side runtime: OpenCV, Eigen and the model reader only (no Ceres, Qt, VTK).
aerograsp_add_library(NAME aerograsp_runtime
  SRCS
    stereo_features.cc
    arm.cc
    detector.cc
    annotate.cc
  PUBLIC_LINK aerograsp_features
)

aerograsp_add_test(NAME runtime_arm_test SRCS arm_test.cc LINK aerograsp_runtime)
aerograsp_add_test(NAME runtime_detector_test
  SRCS detector_test.cc test_model_fixture.cc
  LINK aerograsp_runtime aerograsp_synth
  TIMEOUT 300)
