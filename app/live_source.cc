#include "app/live_source.h"

#include <filesystem>
#include <sstream>
#include <thread>

#include <opencv2/videoio.hpp>
#include <opencv2/videoio/registry.hpp>

#include "io/error.h"

namespace aerograsp {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

bool StartsWith(const std::string& s, const std::string& prefix) {
  return s.compare(0, prefix.size(), prefix) == 0;
}

std::string FrameName(size_t i) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%06zu", i);
  return buf;
}

// A recording played back on its own clock.
class PlaybackSource : public LiveSource {
 public:
  PlaybackSource(const std::string& path, const LiveSourceOptions& options)
      : capture_(Capture::Open(path, options.capture)), rate_hz_(options.rate_hz) {
    calibration_ = capture_->calibration();
    std::ostringstream d;
    d << "playback of " << path << " (" << capture_->size() << " frames) ";
    if (rate_hz_ > 0) {
      d << "at " << rate_hz_ << " fps";
    } else {
      d << "as fast as the detector takes the frames";
    }
    description_ = d.str();
  }
  bool clocked() const override { return rate_hz_ > 0; }
  size_t size() const override { return capture_->size(); }

  bool Next(StreamFrame* frame, size_t* skipped) override {
    *skipped = 0;
    if (rate_hz_ <= 0) {
      if (next_ >= capture_->size()) return false;
      Fill(next_++, frame, Clock::now());
      return true;
    }
    if (next_ == 0) start_ = Clock::now();
    // The newest frame whose time has come (frames due while the last one was read are gone).
    const double elapsed_s = std::chrono::duration<double>(Clock::now() - start_).count();
    const size_t due = static_cast<size_t>(elapsed_s * rate_hz_);
    if (due > next_) {
      *skipped = std::min(due, capture_->size()) - next_;
      next_ = due;
    }
    if (next_ >= capture_->size()) return false;
    const auto at = start_ + std::chrono::duration_cast<Clock::duration>(
                                 std::chrono::duration<double>(next_ / rate_hz_));
    std::this_thread::sleep_until(at);
    Fill(next_++, frame, at);
    return true;
  }

 private:
  void Fill(size_t i, StreamFrame* frame, Clock::time_point captured) {
    StereoFrame f = capture_->Read(i);
    frame->name = f.name;
    frame->left = f.left;
    frame->right = f.right;
    // Recorded frames are evenly spaced at the playback rate (or one unit apart without one).
    frame->timestamp_s = rate_hz_ > 0 ? i / rate_hz_ : static_cast<double>(i);
    frame->captured = captured;
  }

  std::unique_ptr<Capture> capture_;
  double rate_hz_;
  size_t next_ = 0;
  Clock::time_point start_;
};

// A side-by-side stereo camera or stream through OpenCV's videoio.
class VideoIoSource : public LiveSource {
 public:
  VideoIoSource(const std::string& what, const std::string& target, int api,
                const LiveSourceOptions& options)
      : what_(what) {
    description_ = what;
    if (options.calibration.empty()) {
      throw Error(what + ": a camera or stream needs --live-calibration (a ZED SN*.conf or a " +
                  "calibration.yaml)");
    }
    const std::string ext = fs::path(options.calibration).extension().string();
    calibration_ = ext == ".conf" ? ReadZedConf(options.calibration, options.width, options.height)
                                  : ReadCalibrationYaml(options.calibration);
    if (api == cv::CAP_GSTREAMER && !cv::videoio_registry::hasBackend(cv::CAP_GSTREAMER)) {
      throw Error(what + ": this OpenCV has no GStreamer backend (see cv::getBuildInformation())");
    }
    if (api == cv::CAP_V4L2 && !fs::exists(target)) {
      throw Error(what + ": the device " + target + " does not exist (is the camera plugged in?)");
    }
    if (!video_.open(target, api)) {
      throw Error(what + ": OpenCV's videoio could not open it (absent, busy, or not a video " +
                  "source it reads)");
    }
    if (api == cv::CAP_V4L2) {
      // One camera's size twice as wide; one buffered frame, so that a read is the newest frame.
      video_.set(cv::CAP_PROP_FRAME_WIDTH, 2 * calibration_.left.width);
      video_.set(cv::CAP_PROP_FRAME_HEIGHT, calibration_.left.height);
      video_.set(cv::CAP_PROP_BUFFERSIZE, 1);
    }
  }

  bool Next(StreamFrame* frame, size_t* skipped) override {
    *skipped = 0;
    cv::Mat image;
    if (!video_.read(image) || image.empty()) return false;
    const auto now = Clock::now();
    if (first_) start_ = now, first_ = false;
    const int w = calibration_.left.width, h = calibration_.left.height;
    if (image.cols != 2 * w || image.rows != h) {
      throw Error(what_ + ": frame of " + std::to_string(image.cols) + "x" +
                  std::to_string(image.rows) + ", the calibration describes two " +
                  std::to_string(w) + "x" + std::to_string(h) + " images side by side");
    }
    frame->name = FrameName(count_++);
    frame->left = image(cv::Rect(0, 0, w, h)).clone();
    frame->right = image(cv::Rect(w, 0, w, h)).clone();
    frame->timestamp_s = std::chrono::duration<double>(now - start_).count();
    frame->captured = now;
    return true;
  }

 private:
  std::string what_;
  cv::VideoCapture video_;
  bool first_ = true;
  Clock::time_point start_;
  size_t count_ = 0;
};

}  // namespace

std::unique_ptr<LiveSource> LiveSource::Open(const std::string& source,
                                             const LiveSourceOptions& options) {
  if (!(options.rate_hz >= 0)) throw Error("--live-rate must be >= 0 frames per second");
  if (StartsWith(source, "v4l2:") || StartsWith(source, "/dev/video")) {
    const std::string device = StartsWith(source, "v4l2:") ? source.substr(5) : source;
    return std::make_unique<VideoIoSource>("V4L2 device " + device, device, cv::CAP_V4L2, options);
  }
  if (StartsWith(source, "gst:") || source.find(" ! ") != std::string::npos) {
    const std::string pipeline = StartsWith(source, "gst:") ? source.substr(4) : source;
    return std::make_unique<VideoIoSource>("GStreamer pipeline '" + pipeline + "'", pipeline,
                                           cv::CAP_GSTREAMER, options);
  }
  for (const char* scheme : {"rtsp://", "rtp://", "http://", "https://", "udp://", "tcp://"}) {
    if (StartsWith(source, scheme)) {
      return std::make_unique<VideoIoSource>("stream " + source, source, cv::CAP_ANY, options);
    }
  }
  if (!fs::exists(source)) {
    throw Error(source +
                ": no such capture or video (a live SOURCE is a capture folder, a video, " +
                "/dev/videoN, gst:PIPELINE or a stream URL)");
  }
  return std::make_unique<PlaybackSource>(source, options);
}

}  // namespace aerograsp
