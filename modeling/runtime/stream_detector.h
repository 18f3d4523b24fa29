// The streaming detector: a Detector fed by a live stream of stereo frames, its work pipelined
// over two threads, with bounded delay.
//
//   Push(frame) ──> input queue (bounded; when full the OLDEST waiting frame is dropped, counted)
//     ──> stage 1 (thread "prepare"): grey conversion and rectification of frame N+1, and, when
//         no model is tracked (every search starts in the whole frame), its whole-frame stereo
//         features (Detector::ExtractWholeFrame)
//     ──> a slot for one prepared frame (stage 1 starts a frame once the slot is free, and with
//         just_in_time only as late as lets it be ready when stage 2 is expected to be done)
//     ──> stage 2 (thread "detect"): frame N's search: features where stage 1 did not compute
//         what the search needs (inside a moving window), matching, pose, grasps
//     ──> the result: to the callback (called on the detect thread) or to a result queue (Pop).
//
// Stage 1 of the next frame runs while stage 2 works on this one, so the two cores stay busy.
// The detections are exactly those of Detector::Process called on the same frames with the same
// timestamps: stage 1 only computes what the frame's search would compute itself, and stage 2
// uses it only where its search needs exactly that (the same feature type, window and depth
// range); what a frame needs is decided by the frame before it, so inside a moving window
// stage 2 extracts the (smaller) window itself.
//
// The moving window (Algorithm 2) predicts from the frames' timestamps (Detector::Process with a
// time): a dropped frame or a gap in the stream moves the window as far as the object moved.
//
// Latency: each result carries capture-to-result time (from StreamFrame::captured, by default
// the moment of Push, to the moment the result is handed over), on std::chrono::steady_clock.
// For a camera keep the input queue short (capacity 1, the default): a frame that waits is a
// frame that is late.
//
// Thread safety: Push, Finish, Stop, Pop, TryPop and stats may be called from any thread; the
// callback runs on the detect thread, one result at a time, and must not call Finish or Stop.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include <opencv2/core.hpp>

#include "modeling/runtime/detector.h"
#include "modeling/runtime/pose_filter.h"

namespace aerograsp {

struct StreamOptions {
  // Frames that may wait for the detector; when one more arrives the oldest waiting one is
  // dropped (counted in StreamStats::dropped). At least 1.
  int queue_capacity = 1;
  // Two stages on two threads (rectification and whole-frame features of the next frame while
  // this one is searched); false = one thread does both, one frame after the other.
  bool overlap = true;
  // Stage 1 extracts the whole frame's features when no model is tracked (the next search then
  // starts there). When it guessed wrong (the frame before found the object) they are not used.
  bool extract_ahead = true;
  // Stage 1 starts the next frame only as late as lets it be ready when stage 2 is expected to
  // finish (from the last frames' stage times), and takes the newest frame then: a frame
  // prepared early would wait for stage 2 and be older by up to a frame time when searched. The
  // throughput stays (stage 2 does not wait, up to the estimate's error); off = at once.
  bool just_in_time = true;
  // A constant-velocity pose filter per model (modeling/runtime/pose_filter.h): each result
  // then carries the filtered poses beside the raw ones (StreamResult::filtered).
  bool filter_pose = false;
  PoseFilterOptions pose_filter;
  // Results kept for Pop when no callback is given; the oldest is dropped when full (counted in
  // StreamStats::results_dropped). At least 1.
  int result_capacity = 64;

  bool Check(std::string* error) const;
};

// One stereo frame of a stream.
struct StreamFrame {
  std::string name;
  // Capture time, seconds on the source's clock (increasing); the moving window predicts with it.
  double timestamp_s = 0;
  // Capture time on the steady clock, for the latency; unset = the moment of Push.
  std::optional<std::chrono::steady_clock::time_point> captured;
  cv::Mat left, right;  // As Detector::Process takes them (CV_8UC1/3/4, the calibration's size).
};

struct StreamResult {
  uint64_t sequence = 0;  // Index of the frame among all frames pushed (dropped ones included).
  std::string name;
  double timestamp_s = 0;
  FrameDetections detections;  // Empty `detections` when `error` is set.
  // With StreamOptions::filter_pose: per model, the filtered pose (invalid when not found).
  std::vector<FilteredDetection> filtered;
  // Why the frame could not be processed (e.g. a wrong image size); "" = processed.
  std::string error;
  double latency_ms = 0;        // Capture to result.
  double queue_wait_ms = 0;     // Of which waiting before stage 1 started.
  double prepare_ms = 0;        // Stage 1: rectification (+ whole-frame features when ahead).
  bool features_ahead = false;  // Stage 2 used features stage 1 computed.
  uint64_t dropped_before = 0;  // Frames dropped between the previous result and this one.
};

struct StreamStats {
  uint64_t pushed = 0;
  uint64_t dropped = 0;    // Dropped from the input queue (never processed).
  uint64_t processed = 0;  // Results produced (with or without an error).
  uint64_t results_dropped = 0;
  size_t max_queued = 0;  // Most frames ever waiting in the input queue (<= queue_capacity).
};

class StreamDetector {
 public:
  using Callback = std::function<void(StreamResult&&)>;
  // Takes the one-frame detector (its models, options and window state). Without a callback the
  // results go to a queue read with Pop / TryPop. Throws Error for invalid options.
  StreamDetector(std::unique_ptr<Detector> detector, const StreamOptions& options = StreamOptions(),
                 Callback callback = nullptr);
  // Stop(): frames still waiting are dropped.
  ~StreamDetector();
  StreamDetector(const StreamDetector&) = delete;
  StreamDetector& operator=(const StreamDetector&) = delete;

  // Queues a frame; returns false when the queue was full and its oldest frame was dropped for
  // it. With `wait`, blocks while the queue is full instead (no frame dropped: offline use).
  // After Finish/Stop, the frame is refused (counted as dropped, returns false).
  bool Push(StreamFrame frame, bool wait = false);
  // Processes every frame queued so far, then ends the threads. Idempotent. Throws Error when the
  // callback threw (the stream went on; the first such error).
  void Finish();
  // Drops the waiting frames, lets the frame in progress finish, ends the threads. Idempotent.
  void Stop();

  // The next result (waits up to `timeout`); false on timeout, or when finished and empty.
  bool Pop(StreamResult* result,
           std::chrono::milliseconds timeout = std::chrono::milliseconds::max());
  bool TryPop(StreamResult* result) { return Pop(result, std::chrono::milliseconds(0)); }

  StreamStats stats() const;
  // The detector (models, rectification, options): read-only use while the stream runs.
  const Detector& detector() const { return *detector_; }

 private:
  struct Queued {
    uint64_t sequence = 0;
    StreamFrame frame;
    std::chrono::steady_clock::time_point captured, pushed;
  };
  struct Prepared {
    Queued queued;
    cv::Mat left_rect, right_rect;
    PrecomputedFeatures features;
    bool have_features = false;
    std::string error;
    double queue_wait_ms = 0, prepare_ms = 0;
  };
  // The next frame: for the one thread of both stages (overlap off), and for stage 1.
  bool PopInput(Queued* out);
  bool PopInputJustInTime(Queued* out);
  Prepared Prepare(Queued&& queued, bool extract_ahead) const;
  void Detect(Prepared&& prepared);
  void Deliver(StreamResult&& result);
  void PrepareLoop();
  void DetectLoop();
  void Join();

  std::unique_ptr<Detector> detector_;
  const StreamOptions options_;
  std::vector<PoseFilter> filters_;  // One per model (filter_pose); the detect thread's.
  Callback callback_;

  mutable std::mutex mutex_;
  std::condition_variable input_changed_;  // Input queue: frame added or end.
  std::condition_variable input_space_;    // Input queue: room for Push(wait).
  // The prepared slot filled or emptied, stage 2 done with a frame, a frame pushed, or end.
  std::condition_variable prepared_changed_;
  std::condition_variable results_changed_;
  std::deque<Queued> input_;
  std::optional<Prepared> prepared_;
  std::deque<StreamResult> results_;
  bool closed_ = false;    // No more frames accepted.
  bool stopping_ = false;  // Drop what waits.
  bool prepare_done_ = false, detect_done_ = false;
  // Set by the detect thread after each frame: the next search starts in the whole frame.
  bool next_whole_frame_ = true;
  // Stage times (exponential averages, ms) and stage 2's frame in progress, for just_in_time.
  double stage1_ms_ = 0, stage2_ms_ = 0;
  bool detect_busy_ = false;
  std::chrono::steady_clock::time_point detect_started_;
  uint64_t next_sequence_ = 0;
  int64_t last_delivered_ = -1;  // Sequence of the last result.
  std::string callback_error_;   // The first exception the callback threw (Finish rethrows it).
  StreamStats stats_;

  std::mutex join_mutex_;
  std::thread prepare_thread_, detect_thread_;
};

}  // namespace aerograsp
