# A program built against the INSTALLED aerograsp runtime package, as the drone's software is:
#   cmake -S samples/runtime_consumer -B build-consumer -DCMAKE_PREFIX_PATH=/path/to/prefix
cmake_minimum_required(VERSION 3.20)
project(aerograsp_runtime_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(aerograsp REQUIRED)
add_executable(runtime_consumer main.cc)
target_link_libraries(runtime_consumer PRIVATE aerograsp::runtime)
