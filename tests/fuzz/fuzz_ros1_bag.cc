// Fuzzes ROS 1 bags as captures (io/ros1_bag.h): the input is a .bag file, opened with
// Capture::Open (header check, the rosbag storage library's index, topics, stamps, CameraInfo)
// and its first frames read. The seeds are small rendered captures written by
// ros1_bag_from_capture: raw Image, LZ4-chunked CompressedImage, and a bag without CameraInfo.
// Built only when the build reads ROS 1 bags (AEROGRASP_WITH_ROS1).
#include <cstddef>
#include <cstdint>

#include "tests/fuzz/fuzz_files.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  aerograsp::fuzz::OpenCaptureFile("flight.bag", data, size);
  return 0;
}
