// The smallest drone-side program: load a model, run the detector over a stereo capture, print
// found/pose per frame; then the same frames through the streaming detector (as a camera thread
// would push them), which must find the object in the same frames. Built against the installed
// package (find_package(aerograsp)).
//
//   runtime_consumer MODEL.agm CAPTURE
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <memory>
#include <mutex>
#include <vector>

#include "io/capture.h"
#include "io/model_io.h"
#include "modeling/runtime/detector.h"
#include "modeling/runtime/stream_detector.h"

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
      // Frames taken at 30 fps: the moving window predicts with their times.
      const aerograsp::StereoFrame f = capture->Read(i);
      const aerograsp::Detection d =
          detector.Process(f.name, f.left, f.right, i / 30.0).detections.at(0);
      found += d.found;
      const Eigen::Matrix4d& T = d.camera_from_object;
      std::printf("%s found=%d inliers=%d t_camera_object=(%.4f, %.4f, %.4f)\n",
                  capture->frame_name(i).c_str(), d.found ? 1 : 0, d.inliers, T(0, 3), T(1, 3),
                  T(2, 3));
    }
    std::printf("found in %d of %zu frames\n", found, capture->size());

    // Streaming: frames pushed with their times (30 fps here), results on the detector's thread.
    std::mutex mutex;
    int stream_found = 0;
    std::vector<double> latency_ms;
    aerograsp::StreamDetector stream(
        std::make_unique<aerograsp::Detector>(std::vector<aerograsp::Model>{model},
                                              capture->calibration()),
        aerograsp::StreamOptions(), [&](aerograsp::StreamResult&& r) {
          std::lock_guard<std::mutex> lock(mutex);
          stream_found += !r.detections.detections.empty() && r.detections.detections[0].found;
          latency_ms.push_back(r.latency_ms);
        });
    for (size_t i = 0; i < capture->size(); ++i) {
      aerograsp::StereoFrame f = capture->Read(i);
      // wait = true: a recording, no frame dropped (a camera thread pushes without waiting).
      stream.Push({f.name, i / 30.0, std::chrono::steady_clock::now(), f.left, f.right}, true);
    }
    stream.Finish();
    std::sort(latency_ms.begin(), latency_ms.end());
    std::printf("stream: found in %d of %zu frames, median latency %.1f ms\n", stream_found,
                latency_ms.size(), latency_ms.empty() ? 0.0 : latency_ms[latency_ms.size() / 2]);
    if (stream_found != found) {
      std::fprintf(stderr,
                   "error: the streaming detector found the object in %d frames, the "
                   "one-frame loop in %d\n",
                   stream_found, found);
      return 1;
    }
    return found > 0 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
