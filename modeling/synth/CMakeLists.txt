# The ray caster that renders stereo test captures with ground truth (no Qt, no VTK).
aerograsp_add_library(NAME aerograsp_synth
  SRCS synth.cc
  PUBLIC_LINK aerograsp_io
)
# Default place of the bundled texture photographs (samples/textures) when run from elsewhere.
target_compile_definitions(aerograsp_synth PRIVATE AEROGRASP_SYNTH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

aerograsp_add_test(NAME synth_test SRCS synth_test.cc LINK aerograsp_synth TIMEOUT 300 COST 22)
