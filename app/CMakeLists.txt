# The command line program. Each subcommand is one cmd_<name>.cc.
aerograsp_add_executable(NAME aerograsp
  SRCS
  main.cc
  cli_options.cc
  terminal_progress.cc
  cmd_calib.cc
  cmd_synth.cc
  cmd_info.cc
  cmd_export.cc
  cmd_build.cc
  build_summary.cc
  cmd_detect.cc
  live_source.cc
  ground_truth.cc
  cmd_bench.cc
  bench_detect.cc
  bench_pnp.cc
  bench_features.cc
  bench_build.cc
  bench_render.cc
  cmd_grasp.cc
  LINK aerograsp_io aerograsp_runtime aerograsp_modeling aerograsp_grasp aerograsp_synth CLI11::CLI11
)
install(TARGETS aerograsp RUNTIME DESTINATION bin)

if(AEROGRASP_BUILD_GUI)
  add_subdirectory(studio)
endif()

if(AEROGRASP_BUILD_PYTHON)
  add_subdirectory(python)
endif()
