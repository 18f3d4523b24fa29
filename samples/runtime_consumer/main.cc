// The smallest drone-side program: load a model, run the detector over a stereo capture, print
// found/pose per frame. Built against the installed package (find_package(aerograsp)).
//
//   runtime_consumer MODEL.agm CAPTURE
#include <cstdio>
#include <exception>

#include "io/capture.h"
#include "io/model_io.h"
#include "modeling/runtime/detector.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s MODEL.agm CAPTURE\n", argv[0]);
    return 2;
  }
  try {
    aerograsp::Model model = aerograsp::ReadModel(argv[1]);
    const auto capture = aerograsp::Capture::Open(argv[2]);
    aerograsp::Detector detector({model}, capture->calibration());
    int found = 0;
    for (size_t i = 0; i < capture->size(); ++i) {
      const aerograsp::Detection d = detector.Process(capture->Read(i)).detections.at(0);
      found += d.found;
      const Eigen::Matrix4d& T = d.camera_from_object;
      std::printf("%s found=%d inliers=%d t_camera_object=(%.4f, %.4f, %.4f)\n",
                  capture->frame_name(i).c_str(), d.found ? 1 : 0, d.inliers, T(0, 3), T(1, 3),
                  T(2, 3));
    }
    std::printf("found in %d of %zu frames\n", found, capture->size());
    return found > 0 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
