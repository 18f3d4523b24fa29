# The drone-side runtime: OpenCV, Eigen and the model reader only (no Ceres, Qt, VTK).
aerograsp_add_library(NAME aerograsp_runtime
  SRCS
    stereo_features.cc
  PUBLIC_LINK aerograsp_features
)
