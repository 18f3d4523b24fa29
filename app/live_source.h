// Live stereo sources for `aerograsp detect MODEL... --live SOURCE`.
//
// SOURCE is one of
//   - a recorded capture (any layout io/capture.h opens: a folder, a side-by-side video, two
//     videos, ...) played back in real time at `rate_hz` frames per second: frame i is due at
//     start + i / rate_hz, on its own clock, whatever the detector is doing; a frame whose time
//     has passed before it could be read is skipped (as a camera's frame is lost when nobody
//     takes it). rate_hz 0: as fast as the detector takes them, none skipped or dropped;
//   - a V4L2 device of a side-by-side stereo camera (a ZED is one UVC device with both images
//     side by side): "/dev/videoN" or "v4l2:/dev/videoN";
//   - a GStreamer pipeline ("gst:" then the pipeline, or any text with " ! ") or a stream URL
//     (rtsp://, http://, https://, udp://, tcp://) that OpenCV's videoio opens, side by side.
// Cameras and streams need `calibration`: a ZED SN*.conf (the section of `width` x `height`, one
// camera's size) or a calibration.yaml; their frames are stamped when they are read.
// Every problem (a device that does not exist or does not open, a frame of the wrong size)
// throws Error naming the source.
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include "io/calibration.h"
#include "io/capture.h"
#include "modeling/runtime/stream_detector.h"

namespace aerograsp {

struct LiveSourceOptions {
  double rate_hz = 30;      // Playback rate of a recording, frames per second (0 = no clock).
  std::string calibration;  // Cameras and streams: SN*.conf or calibration.yaml.
  int width = 1280, height = 720;  // Cameras and streams: one camera's image size.
  CaptureOptions capture;          // Recordings: as `detect` opens captures.
};

class LiveSource {
 public:
  virtual ~LiveSource() = default;
  static std::unique_ptr<LiveSource> Open(const std::string& source,
                                          const LiveSourceOptions& options);

  // "playback of CAPTURE at 30 fps", "V4L2 device /dev/video0", ...
  const std::string& description() const { return description_; }
  const StereoCalibration& calibration() const { return calibration_; }
  // Whether frames come on their own clock (a camera, a stream, a timed playback): the detector
  // must not hold them up, so the ones that come while it is busy are dropped. False: playback
  // without a clock (push and wait).
  virtual bool clocked() const { return true; }
  // Frames of a recording (0 for cameras and streams: unknown).
  virtual size_t size() const { return 0; }
  // The next frame (blocks until it is due or read); false at the end of a recording or stream.
  // `skipped` receives the frames the source let pass since the last call (playback: due while
  // the last one was being read).
  virtual bool Next(StreamFrame* frame, size_t* skipped) = 0;

 protected:
  std::string description_;
  StereoCalibration calibration_;
};

}  // namespace aerograsp
