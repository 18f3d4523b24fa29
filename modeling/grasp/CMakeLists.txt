# Grasp geometry, grasp list edits, arm reachability and antipodal grasp suggestions (no Qt, no VTK).
aerograsp_add_library(NAME aerograsp_grasp
  SRCS grasp.cc
  PUBLIC_LINK aerograsp_runtime
)

aerograsp_add_test(NAME grasp_test SRCS grasp_test.cc
  LINK aerograsp_grasp aerograsp_synth aerograsp_modeling TIMEOUT 120)
