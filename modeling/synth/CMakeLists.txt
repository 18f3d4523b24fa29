# The ray caster that renders stereo test captures with ground truth (no Qt, no VTK).
aerograsp_add_library(NAME aerograsp_synth
  SRCS synth.cc
  PUBLIC_LINK aerograsp_io
)
# Default place of the bundled texture photographs (samples/textures) when run from elsewhere.
target_compile_definitions(aerograsp_synth PRIVATE AEROGRASP_SYNTH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# In a sanitizer build the renderer that makes the other tests' captures is not instrumented:
# under ASan+UBSan it renders 9-16x slower (measured, CPU seconds per 960x540 stereo frame:
# Release 0.29, -O1 ASan+UBSan 4.6, -O2 ASan+UBSan 3.8, -O2 ASan alone 2.6, uninstrumented
# 0.41), which alone would take the sanitizer job past CI's budget. Its own test, synth_test, links an instrumented
# copy, so the renderer's code is still checked.
if(AEROGRASP_SANITIZE)
  target_compile_options(aerograsp_synth PRIVATE -O2 -fno-sanitize=all)
  aerograsp_add_library(NAME aerograsp_synth_instrumented
    SRCS synth.cc
    PUBLIC_LINK aerograsp_io
  )
  target_compile_definitions(aerograsp_synth_instrumented PRIVATE AEROGRASP_SYNTH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set(_synth_test_lib aerograsp_synth_instrumented)
else()
  set(_synth_test_lib aerograsp_synth)
endif()
aerograsp_add_test(NAME synth_test SRCS synth_test.cc LINK ${_synth_test_lib} TIMEOUT 300 COST 22)

