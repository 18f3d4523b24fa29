# The drone-side runtime: OpenCV, Eigen and the model reader only (no Ceres, Qt, VTK).
aerograsp_add_library(NAME aerograsp_runtime
  SRCS
    stereo_features.cc
    hamming.cc
    arm.cc
    detector.cc
    detector_options.cc
    detect_model.cc
    one_camera.cc
    pose_solvers.cc
    search_window.cc
    detection_json.cc
    stream_detector.cc
    pose_filter.cc
    annotate.cc
    ros_json.cc
  PUBLIC_LINK aerograsp_features
)

aerograsp_add_test(NAME runtime_arm_test SRCS arm_test.cc LINK aerograsp_runtime)
# The detector's units (sub-second): pose solvers, the Hamming matcher, the search window.
aerograsp_add_test(NAME runtime_pose_solvers_test SRCS pose_solvers_test.cc LINK aerograsp_runtime)
aerograsp_add_test(NAME runtime_hamming_test SRCS hamming_test.cc LINK aerograsp_runtime)
aerograsp_add_test(NAME runtime_search_window_test SRCS search_window_test.cc
  LINK aerograsp_runtime)
aerograsp_add_test(NAME runtime_ros_json_test SRCS ros_json_test.cc LINK aerograsp_runtime)
aerograsp_add_test(NAME runtime_annotate_test SRCS annotate_test.cc LINK aerograsp_runtime)
aerograsp_add_test(NAME runtime_stereo_features_test SRCS stereo_features_test.cc
  LINK aerograsp_runtime aerograsp_synth)
aerograsp_add_test(NAME runtime_detector_test
  SRCS detector_test.cc test_model_fixture.cc
  LINK aerograsp_runtime aerograsp_synth
  TIMEOUT 300 COST 116)

# Test tool: writes the ground-truth model (install + consumer test, benchmarks).
aerograsp_add_executable(NAME runtime_write_truth_model TEST_TOOL
  SRCS write_truth_model.cc test_model_fixture.cc
  LINK aerograsp_runtime aerograsp_synth)

aerograsp_add_test(NAME runtime_pose_filter_test SRCS pose_filter_test.cc LINK aerograsp_runtime)
aerograsp_add_test(NAME runtime_stream_detector_test
  SRCS stream_detector_test.cc test_model_fixture.cc
  LINK aerograsp_runtime aerograsp_synth
  TIMEOUT 300 COST 60)

# EuRoC: a model built with the modeling pipeline (only this test links it), detection on the other
# frames.
aerograsp_add_test(NAME runtime_detector_euroc_test SRCS detector_euroc_test.cc
  LINK aerograsp_runtime aerograsp_modeling)
