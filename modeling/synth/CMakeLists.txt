aerograsp_add_library(NAME aerograsp_synth
  SRCS synth.cc
  PUBLIC_LINK aerograsp_io
)
