// Test tool: writes a capture as a ROS 1 bag (io/testing/ros1_bag_writer.h), for
// tests/ros1_bag_cli_test.sh.
//   ros1_bag_from_capture CAPTURE OUT.bag [--compressed] [--lz4] [--no-camera-info]
//       [--frames N] [--info-width W] [--topics LEFT RIGHT]
#include <cstdlib>
#include <iostream>
#include <string>

#include "io/capture.h"
#include "io/testing/ros1_bag_writer.h"

int main(int argc, char** argv) {
  using aerograsp::testing_util::Ros1BagSpec;
  if (argc < 3) {
    std::cerr << "usage: ros1_bag_from_capture CAPTURE OUT.bag [--compressed] [--lz4] "
                 "[--no-camera-info] [--frames N] [--info-width W] [--topics LEFT RIGHT]\n";
    return 2;
  }
  Ros1BagSpec spec;
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--compressed") {
      spec.compressed = true;
    } else if (a == "--lz4") {
      spec.lz4 = true;
    } else if (a == "--no-camera-info") {
      spec.camera_info = false;
    } else if (a == "--frames" && i + 1 < argc) {
      spec.frames = std::strtoul(argv[++i], nullptr, 10);
    } else if (a == "--info-width" && i + 1 < argc) {
      spec.info_width = std::atoi(argv[++i]);
    } else if (a == "--topics" && i + 2 < argc) {
      spec.left_topic = argv[++i];
      spec.right_topic = argv[++i];
    } else {
      std::cerr << "ros1_bag_from_capture: unknown argument " << a << "\n";
      return 2;
    }
  }
  try {
    const auto capture = aerograsp::Capture::Open(argv[1]);
    aerograsp::testing_util::WriteRos1Bag(*capture, argv[2], spec);
  } catch (const std::exception& e) {
    std::cerr << "ros1_bag_from_capture: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
