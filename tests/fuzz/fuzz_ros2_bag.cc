// Fuzzes ROS 2 bags as captures (io/ros2_bag.h): the input is a rosbag2 SQLite3 file (.db3),
// opened with Capture::Open (the topics and messages tables, the CDR of CameraInfo, Image and
// CompressedImage messages, stamp pairing) and its first frames read. The seeds are two-frame
// 64x48 rendered captures written by tests/write_ros2_bag.py, with and without CameraInfo.
#include <cstdint>
#include <string>

#include "io/capture.h"
#include "io/error.h"
#include "tests/fuzz/fuzz_files.h"

using namespace aerograsp;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bag = fuzz::ScratchDir() + "/flight.db3";
  fuzz::WriteFile(bag, std::string(reinterpret_cast<const char*>(data), size));
  try {
    const std::unique_ptr<Capture> capture = Capture::Open(bag);
    for (size_t i = 0; i < capture->size() && i < 3; ++i) capture->Read(i);
  } catch (const Error& e) {
    fuzz::Refused(e);
  }
  fuzz::RemoveAll(bag);
  return 0;
}
