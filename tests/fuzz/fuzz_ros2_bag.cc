// Fuzzes ROS 2 bags as captures (io/ros2_bag.h): the input is a rosbag2 SQLite3 file (.db3),
// opened with Capture::Open (the topics and messages tables, the CDR of CameraInfo, Image and
// CompressedImage messages, stamp pairing) and its first frames read. The seeds are two-frame
// 64x48 rendered captures written by tests/write_ros2_bag.py, with and without CameraInfo.
#include <cstddef>
#include <cstdint>

#include "tests/fuzz/fuzz_files.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  aerograsp::fuzz::OpenCaptureFile("flight.db3", data, size);
  return 0;
}
