#include "modeling/runtime/stream_detector.h"

#include <algorithm>
#include <exception>
#include <utility>

#include "io/error.h"
#include "io/progress.h"

namespace aerograsp {
namespace {

double MsBetween(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

std::string WhatOf(const std::exception& e) {
  if (const auto* cv_error = dynamic_cast<const cv::Exception*>(&e)) return cv_error->err;
  return e.what();
}

}  // namespace

bool StreamOptions::Check(std::string* error) const {
  if (queue_capacity < 1) {
    *error = "stream: queue_capacity must be at least 1";
    return false;
  }
  if (result_capacity < 1) {
    *error = "stream: result_capacity must be at least 1";
    return false;
  }
  return true;
}

StreamDetector::StreamDetector(std::unique_ptr<Detector> detector, const StreamOptions& options,
                               Callback callback)
    : detector_(std::move(detector)), options_(options), callback_(std::move(callback)) {
  if (!detector_) throw Error("stream detector: no detector given");
  std::string error;
  if (!options_.Check(&error)) throw Error(error);
  if (options_.filter_pose) {
    if (!options_.pose_filter.Check(&error)) throw Error(error);
    filters_.assign(detector_->models().size(), PoseFilter(options_.pose_filter));
  }
  next_whole_frame_ = detector_->NextSearchIsWholeFrame();
  if (options_.overlap) {
    prepare_thread_ = std::thread([this] { PrepareLoop(); });
  } else {
    prepare_done_ = true;
  }
  detect_thread_ = std::thread([this] { DetectLoop(); });
}

StreamDetector::~StreamDetector() { Stop(); }

bool StreamDetector::Push(StreamFrame frame, bool wait) {
  const auto now = std::chrono::steady_clock::now();
  std::unique_lock<std::mutex> lock(mutex_);
  const uint64_t sequence = next_sequence_++;
  ++stats_.pushed;
  const size_t capacity = static_cast<size_t>(options_.queue_capacity);
  if (wait) input_space_.wait(lock, [&] { return input_.size() < capacity || closed_; });
  if (closed_) {
    ++stats_.dropped;
    return false;
  }
  bool dropped = false;
  while (input_.size() >= capacity) {
    input_.pop_front();
    ++stats_.dropped;
    dropped = true;
  }
  Queued q;
  q.sequence = sequence;
  q.captured = frame.captured ? *frame.captured : now;
  q.pushed = now;
  q.frame = std::move(frame);
  input_.push_back(std::move(q));
  stats_.max_queued = std::max(stats_.max_queued, input_.size());
  input_changed_.notify_all();
  prepared_changed_.notify_all();
  return !dropped;
}

bool StreamDetector::PopInput(Queued* out) {
  std::unique_lock<std::mutex> lock(mutex_);
  input_changed_.wait(lock, [&] { return !input_.empty() || closed_ || stopping_; });
  if (stopping_ || input_.empty()) return false;
  *out = std::move(input_.front());
  input_.pop_front();
  input_space_.notify_all();
  return true;
}

StreamDetector::Prepared StreamDetector::Prepare(Queued&& queued, bool extract_ahead) const {
  const auto start = std::chrono::steady_clock::now();
  Prepared p;
  p.queue_wait_ms = MsBetween(queued.pushed, start);
  try {
    detector_->Rectify(queued.frame.name, queued.frame.left, queued.frame.right, &p.left_rect,
                       &p.right_rect);
    if (extract_ahead) {
      p.features = detector_->ExtractWholeFrame(p.left_rect, p.right_rect);
      p.have_features = true;
    }
  } catch (const std::exception& e) {
    p.error = WhatOf(e);
  }
  // The images are not needed any more (only their rectified grey copies).
  queued.frame.left.release();
  queued.frame.right.release();
  p.queued = std::move(queued);
  p.prepare_ms = MsBetween(start, std::chrono::steady_clock::now());
  return p;
}

bool StreamDetector::PopInputJustInTime(Queued* out) {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    // The slot must be free first: a frame prepared while another waits there would only age.
    auto wake = [&] { return stopping_ || (!prepared_ && (!input_.empty() || closed_)); };
    prepared_changed_.wait(lock, wake);
    if (stopping_ || input_.empty()) return false;
    if (!options_.just_in_time || !detect_busy_ || stage2_ms_ <= 0) break;
    // Start so that the frame is ready when stage 2 is expected to finish (with some slack).
    const auto ready_at =
        detect_started_ +
        std::chrono::duration_cast<std::chrono::steady_clock::duration>(
            std::chrono::duration<double, std::milli>(stage2_ms_ - 1.25 * stage1_ms_ - 1.0));
    if (std::chrono::steady_clock::now() >= ready_at) break;
    // A newer frame, the end of stage 2 or a stop wake this up early; then look again.
    prepared_changed_.wait_until(lock, ready_at);
  }
  *out = std::move(input_.front());
  input_.pop_front();
  input_space_.notify_all();
  return true;
}

void StreamDetector::PrepareLoop() {
  Queued q;
  while (PopInputJustInTime(&q)) {
    bool ahead = false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ahead = options_.extract_ahead && next_whole_frame_;
    }
    Prepared p = Prepare(std::move(q), ahead);
    std::lock_guard<std::mutex> lock(mutex_);
    stage1_ms_ = stage1_ms_ > 0 ? 0.7 * stage1_ms_ + 0.3 * p.prepare_ms : p.prepare_ms;
    if (stopping_) {
      ++stats_.dropped;
      break;
    }
    prepared_ = std::move(p);  // The slot was free (only this thread fills it).
    prepared_changed_.notify_all();
  }
  std::lock_guard<std::mutex> lock(mutex_);
  prepare_done_ = true;
  prepared_changed_.notify_all();
}

void StreamDetector::DetectLoop() {
  for (;;) {
    Prepared p;
    if (options_.overlap) {
      std::unique_lock<std::mutex> lock(mutex_);
      prepared_changed_.wait(lock, [&] { return prepared_ || prepare_done_ || stopping_; });
      if (stopping_ && prepared_) {
        ++stats_.dropped;
        prepared_.reset();
      }
      if (!prepared_) break;
      p = std::move(*prepared_);
      prepared_.reset();
      detect_busy_ = true;
      detect_started_ = std::chrono::steady_clock::now();
      prepared_changed_.notify_all();
    } else {
      Queued q;
      if (!PopInput(&q)) break;
      p = Prepare(std::move(q), false);
    }
    const auto start = std::chrono::steady_clock::now();
    Detect(std::move(p));
    const double ms = MsBetween(start, std::chrono::steady_clock::now());
    std::lock_guard<std::mutex> lock(mutex_);
    stage2_ms_ = stage2_ms_ > 0 ? 0.7 * stage2_ms_ + 0.3 * ms : ms;
    detect_busy_ = false;
    prepared_changed_.notify_all();
  }
  std::lock_guard<std::mutex> lock(mutex_);
  detect_done_ = true;
  results_changed_.notify_all();
}

void StreamDetector::Detect(Prepared&& p) {
  StreamResult r;
  r.sequence = p.queued.sequence;
  r.name = p.queued.frame.name;
  r.timestamp_s = p.queued.frame.timestamp_s;
  r.queue_wait_ms = p.queue_wait_ms;
  r.prepare_ms = p.prepare_ms;
  r.error = p.error;
  if (r.error.empty()) {
    try {
      r.features_ahead = p.have_features && detector_->NextSearchIsWholeFrame();
      r.detections = detector_->ProcessRectified(r.name, p.left_rect, p.right_rect, r.timestamp_s,
                                                 p.have_features ? &p.features : nullptr);
      r.detections.rectify_ms = p.prepare_ms;
      for (size_t m = 0; m < filters_.size(); ++m) {
        const Detection& d = r.detections.detections.at(m);
        filters_[m].Update(r.timestamp_s, d);
        r.filtered.push_back(Filtered(filters_[m], d));
      }
    } catch (const std::exception& e) {
      r.error = WhatOf(e);
      r.features_ahead = false;
    }
  }
  if (!r.error.empty()) {
    r.detections = FrameDetections();
    r.detections.frame = r.name;
    r.detections.timestamp_s = r.timestamp_s;
  }
  // Only this thread changes the detector's window state.
  const bool whole = detector_->NextSearchIsWholeFrame();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    next_whole_frame_ = whole;
    r.dropped_before = r.sequence - static_cast<uint64_t>(last_delivered_ + 1);
    last_delivered_ = static_cast<int64_t>(r.sequence);
    ++stats_.processed;
  }
  r.latency_ms = MsBetween(p.queued.captured, std::chrono::steady_clock::now());
  Deliver(std::move(r));
}

void StreamDetector::Deliver(StreamResult&& result) {
  if (callback_) {
    try {
      callback_(std::move(result));
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (callback_error_.empty()) callback_error_ = WhatOf(e);
    }
    return;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  results_.push_back(std::move(result));
  while (results_.size() > static_cast<size_t>(options_.result_capacity)) {
    results_.pop_front();
    ++stats_.results_dropped;
  }
  results_changed_.notify_all();
}

void StreamDetector::Join() {
  std::lock_guard<std::mutex> join(join_mutex_);
  if (prepare_thread_.joinable()) prepare_thread_.join();
  if (detect_thread_.joinable()) detect_thread_.join();
}

void StreamDetector::Finish() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
    input_changed_.notify_all();
    input_space_.notify_all();
    prepared_changed_.notify_all();
  }
  Join();
  std::lock_guard<std::mutex> lock(mutex_);
  if (!callback_error_.empty()) {
    const std::string what = callback_error_;
    callback_error_.clear();
    throw Error("stream detector: the result callback failed: " + what);
  }
}

void StreamDetector::Stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
    stopping_ = true;
    stats_.dropped += input_.size();
    input_.clear();
    input_changed_.notify_all();
    input_space_.notify_all();
    prepared_changed_.notify_all();
  }
  Join();
}

bool StreamDetector::Pop(StreamResult* result, std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  auto ready = [&] { return !results_.empty() || detect_done_; };
  if (timeout == std::chrono::milliseconds::max()) {
    results_changed_.wait(lock, ready);
  } else {
    results_changed_.wait_for(lock, timeout, ready);
  }
  if (results_.empty()) return false;
  *result = std::move(results_.front());
  results_.pop_front();
  return true;
}

StreamStats StreamDetector::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

}  // namespace aerograsp
