# modeling/ holds no Qt and no VTK. Sub-libraries, in link order:
#   features/  exchangeable detectors and descriptors (OpenCV's and our own BRIEF/SURF/DAISY)
#   runtime/   stereo-filtered features, the online detector, arm kinematics (goes on the drone)
#   synth/     the ray-caster that renders test captures with ground truth
#   (this dir) the offline modeling pipeline: tracks, bundle adjustment, scale, segmentation
add_subdirectory(features)
add_subdirectory(runtime)
add_subdirectory(synth)

aerograsp_add_library(NAME aerograsp_modeling
  SRCS
    build.cc
    bundle_adjustment.cc
    colmap_backend.cc
    geometry.cc
    segmentation.cc
    tracks.cc
  PUBLIC_LINK aerograsp_runtime Ceres::ceres
)

aerograsp_add_test(NAME modeling_build_test SRCS build_test.cc
  LINK aerograsp_modeling aerograsp_synth)
