cmake_minimum_required(VERSION 3.20)
# C is enabled as well: Debian's VTK package config fails without it.
project(aerograsp VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

option(AEROGRASP_BUILD_TESTS "Build the tests" ON)
option(AEROGRASP_BUILD_GUI "Build the Qt+VTK studio and viewer" ON)
option(AEROGRASP_WITH_SURF "Build the SURF detector/descriptor (patent-encumbered in some places)" ON)
option(AEROGRASP_BUILD_FUZZERS "Build the libFuzzer targets of tests/fuzz (clang only; see scripts/fuzz.sh)" OFF)
if(AEROGRASP_BUILD_FUZZERS AND NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "AEROGRASP_BUILD_FUZZERS needs clang (CXX=clang++), not ${CMAKE_CXX_COMPILER_ID}")
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

set(AEROGRASP_WARNINGS -Wall -Wextra -Wno-unused-parameter)

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(AerograspHelper)

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d features2d flann videoio)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(Ceres REQUIRED)
find_package(CLI11 REQUIRED)
if(AEROGRASP_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
endif()

add_compile_definitions(AEROGRASP_VERSION="${PROJECT_VERSION}")

# Module order (what may link what): io <- modeling/features <- modeling/runtime <- modeling
# <- modeling/synth (tests only) <- viewer <- app.  io and modeling never link Qt or VTK.
add_subdirectory(io)
add_subdirectory(modeling)
if(AEROGRASP_BUILD_GUI)
  add_subdirectory(viewer)
endif()
add_subdirectory(app)
add_subdirectory(tests)
if(AEROGRASP_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()

include(AerograspInstall)
