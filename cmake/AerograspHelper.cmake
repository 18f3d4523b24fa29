# Small helper pair used by every folder: one library target per folder, tests beside the code.
#
#   aerograsp_add_library(NAME name SRCS a.cc b.cc PUBLIC_LINK ... PRIVATE_LINK ...)
#   aerograsp_add_executable(NAME name SRCS a.cc LINK ... [TEST_TOOL])
#   aerograsp_add_test(NAME name SRCS a_test.cc LINK ... [LABELS ...] [TIMEOUT s] [COST c])
#   aerograsp_add_script_test(NAME name SCRIPT tests/x.sh [ARGS ...] [TIMEOUT s] [COST c])
#
# Tests link GoogleTest's main, run from the source tree root (so `../shared/data` resolves),
# and receive AEROGRASP_SOURCE_DIR / AEROGRASP_BINARY_DIR / AEROGRASP_BIN in their environment.
# Script tests run `bash SCRIPT <path of the aerograsp program> ARGS...` the same way.
# Executables (the programs, and with TEST_TOOL the tools tests run, built only with the tests into
# <build>/tests) get the source root on their include path and the warnings, like libraries.
# TIMEOUT (default 600 s) is for a Release build; with AEROGRASP_SANITIZE it is multiplied by
# AEROGRASP_SANITIZE_TIMEOUT_FACTOR (4: ASan+UBSan at -O1 runs the project's code 2-5x slower).
# COST orders a parallel ctest run (larger first), so that the longest tests do not start last
# on a fresh machine, where ctest has no timings of its own yet: give it the test's Release
# seconds.

function(aerograsp_add_library)
  cmake_parse_arguments(ARG "" "NAME" "SRCS;PUBLIC_LINK;PRIVATE_LINK" ${ARGN})
  add_library(${ARG_NAME} ${ARG_SRCS})
  target_include_directories(${ARG_NAME} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
    $<INSTALL_INTERFACE:include/aerograsp>)
  target_link_libraries(${ARG_NAME} PUBLIC ${ARG_PUBLIC_LINK} PRIVATE ${ARG_PRIVATE_LINK})
  target_compile_options(${ARG_NAME} PRIVATE ${AEROGRASP_WARNINGS})
  set_target_properties(${ARG_NAME} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()

function(aerograsp_add_executable)
  cmake_parse_arguments(ARG "TEST_TOOL" "NAME" "SRCS;LINK" ${ARGN})
  if(ARG_TEST_TOOL AND NOT AEROGRASP_BUILD_TESTS)
    return()
  endif()
  add_executable(${ARG_NAME} ${ARG_SRCS})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LINK})
  target_include_directories(${ARG_NAME} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(${ARG_NAME} PRIVATE ${AEROGRASP_WARNINGS})
  if(ARG_TEST_TOOL)
    set_target_properties(${ARG_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  endif()
endfunction()

set(AEROGRASP_SANITIZE_TIMEOUT_FACTOR 4 CACHE STRING
  "Test timeouts are multiplied by this in a sanitizer build (AEROGRASP_SANITIZE)")

# The properties every test gets (timeout scaled for sanitizer builds, cost, labels, environment).
function(_aerograsp_test_properties name timeout cost labels)
  if(NOT timeout)
    set(timeout 600)
  endif()
  if(AEROGRASP_SANITIZE)
    math(EXPR timeout "${timeout} * ${AEROGRASP_SANITIZE_TIMEOUT_FACTOR}")
  endif()
  if(NOT cost)
    set(cost 0)
  endif()
  set_tests_properties(${name} PROPERTIES
    TIMEOUT ${timeout}
    COST ${cost}
    LABELS "${labels}"
    ENVIRONMENT "AEROGRASP_SOURCE_DIR=${PROJECT_SOURCE_DIR};AEROGRASP_BINARY_DIR=${PROJECT_BINARY_DIR};AEROGRASP_BIN=${PROJECT_BINARY_DIR}/bin/aerograsp")
endfunction()

function(aerograsp_add_test)
  if(NOT AEROGRASP_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "XVFB" "NAME;TIMEOUT;COST" "SRCS;LINK;LABELS" ${ARGN})
  add_executable(${ARG_NAME} ${ARG_SRCS})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LINK} GTest::gtest GTest::gtest_main)
  target_compile_options(${ARG_NAME} PRIVATE ${AEROGRASP_WARNINGS})
  set_target_properties(${ARG_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  add_test(NAME ${ARG_NAME} COMMAND ${ARG_NAME} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  _aerograsp_test_properties(${ARG_NAME} "${ARG_TIMEOUT}" "${ARG_COST}" "${ARG_LABELS}")
endfunction()

function(aerograsp_add_script_test)
  cmake_parse_arguments(ARG "" "NAME;SCRIPT;TIMEOUT;COST" "LABELS;ARGS" ${ARGN})
  add_test(NAME ${ARG_NAME}
    COMMAND bash ${PROJECT_SOURCE_DIR}/${ARG_SCRIPT} $<TARGET_FILE:aerograsp> ${ARG_ARGS}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  _aerograsp_test_properties(${ARG_NAME} "${ARG_TIMEOUT}" "${ARG_COST}" "${ARG_LABELS}")
endfunction()
