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

include(AerograspInstall)
