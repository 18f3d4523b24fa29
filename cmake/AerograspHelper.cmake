# Small helper pair used by every folder: one library target per folder, tests beside the code.
#
#   aerograsp_add_library(NAME name SRCS a.cc b.cc PUBLIC_LINK ... PRIVATE_LINK ...)
#   aerograsp_add_test(NAME name SRCS a_test.cc LINK ... [LABELS ...] [XVFB])
#
# Tests link GoogleTest's main, run from the source tree root (so `../shared/data` resolves),
# and receive AEROGRASP_SOURCE_DIR / AEROGRASP_BINARY_DIR in their environment.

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

function(aerograsp_add_test)
  if(NOT AEROGRASP_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "XVFB" "NAME;TIMEOUT" "SRCS;LINK;LABELS" ${ARGN})
  add_executable(${ARG_NAME} ${ARG_SRCS})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LINK} GTest::gtest GTest::gtest_main)
  target_compile_options(${ARG_NAME} PRIVATE ${AEROGRASP_WARNINGS})
  set_target_properties(${ARG_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  add_test(NAME ${ARG_NAME} COMMAND ${ARG_NAME} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  set_tests_properties(${ARG_NAME} PROPERTIES
    TIMEOUT ${ARG_TIMEOUT}
    LABELS "${ARG_LABELS}"
    ENVIRONMENT "AEROGRASP_SOURCE_DIR=${PROJECT_SOURCE_DIR};AEROGRASP_BINARY_DIR=${PROJECT_BINARY_DIR};AEROGRASP_BIN=${PROJECT_BINARY_DIR}/bin/aerograsp")
endfunction()
