aerograsp_add_library(NAME aerograsp_features
  SRCS features.cc
  PUBLIC_LINK aerograsp_io
)
