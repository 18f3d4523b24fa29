# libFuzzer targets for the readers of untrusted input (AEROGRASP_BUILD_FUZZERS=ON, clang only).
# The io library is instrumented as well; run them with scripts/fuzz.sh.
set(AEROGRASP_FUZZ_SANITIZERS address,undefined)
set(AEROGRASP_FUZZ_FLAGS -g -fno-omit-frame-pointer -fno-sanitize-recover=undefined)

target_compile_options(aerograsp_io PRIVATE
  -fsanitize=fuzzer-no-link,${AEROGRASP_FUZZ_SANITIZERS} ${AEROGRASP_FUZZ_FLAGS})
target_link_options(aerograsp_io INTERFACE -fsanitize=${AEROGRASP_FUZZ_SANITIZERS})

function(aerograsp_add_fuzzer NAME)
  add_executable(${NAME} ${NAME}.cc fuzz_files.cc ${ARGN})
  target_link_libraries(${NAME} PRIVATE aerograsp_io)
  target_compile_options(${NAME} PRIVATE ${AEROGRASP_WARNINGS}
    -fsanitize=fuzzer,${AEROGRASP_FUZZ_SANITIZERS} ${AEROGRASP_FUZZ_FLAGS})
  target_link_options(${NAME} PRIVATE -fsanitize=fuzzer,${AEROGRASP_FUZZ_SANITIZERS})
  set_target_properties(${NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
endfunction()

aerograsp_add_fuzzer(fuzz_model_reader)
aerograsp_add_fuzzer(fuzz_calibration)
aerograsp_add_fuzzer(fuzz_capture)
aerograsp_add_fuzzer(fuzz_options)
aerograsp_add_fuzzer(fuzz_ground_truth ${PROJECT_SOURCE_DIR}/app/ground_truth.cc)
aerograsp_add_fuzzer(fuzz_ros2_bag)

set(_aerograsp_fuzzers fuzz_model_reader fuzz_calibration fuzz_capture fuzz_options
  fuzz_ground_truth fuzz_ros2_bag)
if(AEROGRASP_WITH_ROS1)
  aerograsp_add_fuzzer(fuzz_ros1_bag)
  list(APPEND _aerograsp_fuzzers fuzz_ros1_bag)
endif()
add_custom_target(aerograsp_fuzzers DEPENDS ${_aerograsp_fuzzers})
