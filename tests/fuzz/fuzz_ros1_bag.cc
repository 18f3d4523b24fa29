// Fuzzes ROS 1 bags as captures (io/ros1_bag.h): the input is a .bag file, opened with
// Capture::Open (header check, the rosbag storage library's index, topics, stamps, CameraInfo)
// and its first frames read. The seeds are small rendered captures written by
// ros1_bag_from_capture: raw Image, LZ4-chunked CompressedImage, and a bag without CameraInfo.
// Built only when the build reads ROS 1 bags (AEROGRASP_WITH_ROS1).
#include <cstdint>
#include <string>

#include "io/capture.h"
#include "io/error.h"
#include "tests/fuzz/fuzz_files.h"

using namespace aerograsp;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bag = fuzz::ScratchDir() + "/flight.bag";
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
