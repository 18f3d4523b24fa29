# modeling/ holds no Qt and no VTK. Sub-libraries, in link order:
#   features/  exchangeable detectors and descriptors (OpenCV's and our own BRIEF/SURF/DAISY)
#   runtime/   stereo-filtered features, the online detector, arm kinematics (goes on the drone)
#   synth/     the ray-caster that renders test captures with ground truth
#   grasp/     gripper geometry, grasp edits and antipodal grasp suggestions
#   (this dir) the offline modeling pipeline: tracks, bundle adjustment, scale, segmentation
add_subdirectory(features)
add_subdirectory(runtime)
add_subdirectory(synth)

find_package(SQLite3 REQUIRED)  # COLMAP databases (colmap_database.cc).
add_subdirectory(grasp)

aerograsp_add_library(NAME aerograsp_modeling
  SRCS
    build.cc
    build_stages.cc
    bundle_adjustment.cc
    colmap_backend.cc
    colmap_database.cc
    colmap_import.cc
    colmap_run.cc
    colmap_workspace.cc
    geometry.cc
    keyframes.cc
    object_motion.cc
    quality.cc
    scene_motion.cc
    segmentation.cc
    tracks.cc
  PUBLIC_LINK aerograsp_runtime Ceres::ceres
  PRIVATE_LINK SQLite::SQLite3
)

# Test support: rendered captures and the accuracy of a build against their truth.
if(AEROGRASP_BUILD_TESTS)
  aerograsp_add_library(NAME aerograsp_test_support SRCS testing/build_accuracy.cc
    PUBLIC_LINK aerograsp_modeling aerograsp_synth GTest::gtest)
endif()

aerograsp_add_test(NAME modeling_build_test SRCS build_test.cc LINK aerograsp_test_support COST 140)
aerograsp_add_test(NAME modeling_quality_test SRCS quality_test.cc LINK aerograsp_modeling)
aerograsp_add_test(NAME modeling_colmap_database_test SRCS colmap_database_test.cc
  LINK aerograsp_modeling)
aerograsp_add_test(NAME modeling_colmap_backend_test SRCS colmap_backend_test.cc
  LINK aerograsp_test_support COST 130)
aerograsp_add_test(NAME modeling_object_motion_test SRCS object_motion_test.cc LINK aerograsp_modeling)
aerograsp_add_test(NAME modeling_segmentation_test SRCS segmentation_test.cc LINK aerograsp_modeling)
aerograsp_add_test(NAME modeling_build_teabox_test SRCS build_teabox_test.cc LINK aerograsp_modeling)
aerograsp_add_test(NAME modeling_build_euroc_test SRCS build_euroc_test.cc LINK aerograsp_modeling)
aerograsp_add_test(NAME modeling_keyframes_test SRCS keyframes_test.cc LINK aerograsp_test_support
  COST 51)
