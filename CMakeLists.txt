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

# Sanitizer build (CI: scripts/test_sanitized.sh), e.g. -DAEROGRASP_SANITIZE=address,undefined.
# Compiles and links every project target with -fsanitize=<list>; undefined behaviour is fatal.
set(AEROGRASP_SANITIZE "" CACHE STRING
  "Comma-separated -fsanitize= list for every target (empty: none), e.g. address,undefined")
if(AEROGRASP_SANITIZE)
  set(AEROGRASP_SANITIZE_FLAGS -fsanitize=${AEROGRASP_SANITIZE} -fno-omit-frame-pointer)
  if(AEROGRASP_SANITIZE MATCHES "undefined")
    list(APPEND AEROGRASP_SANITIZE_FLAGS -fno-sanitize-recover=undefined)
  endif()
  add_compile_options(${AEROGRASP_SANITIZE_FLAGS})
  add_link_options(-fsanitize=${AEROGRASP_SANITIZE})
  message(STATUS "aerograsp: sanitizers ${AEROGRASP_SANITIZE}")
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

# The Python module (app/python): on by default when pybind11 and Python 3 with its headers are
# found. The interpreter defaults to the system's /usr/bin/python3 (its numpy and pytest are
# Debian's), not whatever python3 comes first on PATH.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter for the aerograsp module")
endif()
find_package(Python3 COMPONENTS Interpreter Development QUIET)
if(Python3_FOUND)
  find_package(pybind11 CONFIG QUIET)
endif()
if(Python3_FOUND AND pybind11_FOUND)
  set(_aerograsp_python_default ON)
else()
  set(_aerograsp_python_default OFF)
endif()
option(AEROGRASP_BUILD_PYTHON "Build the Python module (pybind11)" ${_aerograsp_python_default})
if(AEROGRASP_BUILD_PYTHON)
  if(NOT (Python3_FOUND AND pybind11_FOUND))
    message(FATAL_ERROR "AEROGRASP_BUILD_PYTHON needs pybind11 and Python 3 with its headers "
      "(apt-get install pybind11-dev python3-dev)")
  endif()
  message(STATUS "Python module: on (${Python3_EXECUTABLE}, Python ${Python3_VERSION}, pybind11 ${pybind11_VERSION})")
elseif(_aerograsp_python_default)
  message(STATUS "Python module: off (AEROGRASP_BUILD_PYTHON=OFF)")
else()
  message(STATUS "Python module: off (pybind11 or Python 3 with its headers not found: "
    "apt-get install pybind11-dev python3-dev)")
endif()

add_compile_definitions(AEROGRASP_VERSION="${PROJECT_VERSION}")

# Module order (what may link what): io <- modeling/features <- modeling/runtime <- modeling
# <- modeling/synth (the test renderer: the tests, and the CLI's `synth` and `bench render`; not
# in the installed runtime) <- viewer <- app.  io and modeling never link Qt or VTK.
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
