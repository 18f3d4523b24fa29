#include "modeling/runtime/stream_detector.h"

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include "io/error.h"
#include "modeling/runtime/test_model_fixture.h"
#include "modeling/synth/synth.h"

namespace aerograsp {
namespace {

constexpr double kFramePeriodS = 1.0 / 30;

const Model& OrbModel() {
  static const Model model = [] {
    TruthModelOptions o;
    o.width = 960;
    o.height = 540;
    o.frames = 8;
    o.max_descriptors_per_point = 0;
    return BuildTruthModel(o);
  }();
  return model;
}

// The drone's approach (960x540, 24 frames), rendered once per test binary.
struct Approach {
  std::unique_ptr<SynthRenderer> renderer;
  std::vector<SynthStereoImages> images;
};

const Approach& RenderedApproach() {
  static const Approach approach = [] {
    SynthOptions so;
    so.kind = SynthKind::kApproach;
    so.frames = 24;
    so.width = 960;
    so.height = 540;
    so.seed = 9;
    Approach a;
    a.renderer = std::make_unique<SynthRenderer>(so);
    for (size_t i = 0; i < a.renderer->size(); ++i) a.images.push_back(a.renderer->RenderFrame(i));
    return a;
  }();
  return approach;
}

std::unique_ptr<Detector> MakeDetector(const DetectorOptions& options = DetectorOptions()) {
  return std::make_unique<Detector>(std::vector<Model>{OrbModel()},
                                    RenderedApproach().renderer->calibration(), options);
}

StreamFrame FrameOf(size_t i) {
  const Approach& a = RenderedApproach();
  StreamFrame f;
  f.name = a.renderer->frame(i).name;
  f.timestamp_s = i * kFramePeriodS;
  f.left = a.images[i].left;
  f.right = a.images[i].right;
  return f;
}

void ExpectSameDetection(const Detection& a, const Detection& b, const std::string& frame) {
  EXPECT_EQ(a.found, b.found) << frame;
  EXPECT_EQ(a.window, b.window) << frame;
  EXPECT_EQ(a.candidates, b.candidates) << frame;
  EXPECT_EQ(a.stereo_features, b.stereo_features) << frame;
  EXPECT_EQ(a.matches, b.matches) << frame;
  EXPECT_EQ(a.inliers, b.inliers) << frame;
  EXPECT_EQ(a.left_only, b.left_only) << frame;
  EXPECT_EQ(a.right_only, b.right_only) << frame;
  EXPECT_EQ(a.camera_from_object, b.camera_from_object) << frame;  // Bit for bit.
}

// Every frame pushed (waiting when the queue is full, so none is dropped) gives exactly the
// detections of the one-frame loop, with the moving window and without it (then every search is
// the whole frame and stage 1 extracts its features ahead), on two threads and on one. A frame of
// the wrong size in the middle gives an error result and the stream goes on.
TEST(StreamDetector, SameDetectionsAsTheOneFrameLoop) {
  const Approach& a = RenderedApproach();
  const size_t n = a.images.size();
  const size_t bad = 7;
  for (bool window : {true, false}) {
    for (bool overlap : {true, false}) {
      if (!window && !overlap) continue;
      DetectorOptions o;
      o.moving_window = window;
      auto reference = MakeDetector(o);
      std::vector<FrameDetections> expected(n);
      for (size_t i = 0; i < n; ++i) {
        if (i == bad) continue;
        const StreamFrame f = FrameOf(i);
        expected[i] = reference->Process(f.name, f.left, f.right, f.timestamp_s);
      }
      StreamOptions so;
      so.queue_capacity = 3;
      so.overlap = overlap;
      so.result_capacity = static_cast<int>(n);
      StreamDetector stream(MakeDetector(o), so);
      for (size_t i = 0; i < n; ++i) {
        StreamFrame f = FrameOf(i);
        if (i == bad) f.right = f.right(cv::Rect(0, 0, 100, 100));
        EXPECT_TRUE(stream.Push(std::move(f), /*wait=*/true));
      }
      stream.Finish();
      const StreamStats stats = stream.stats();
      EXPECT_EQ(stats.pushed, n);
      EXPECT_EQ(stats.dropped, 0u);
      EXPECT_EQ(stats.processed, n);
      EXPECT_LE(stats.max_queued, 3u);
      int found = 0, ahead = 0;
      for (size_t i = 0; i < n; ++i) {
        StreamResult r;
        ASSERT_TRUE(stream.TryPop(&r)) << "result " << i;
        ASSERT_EQ(r.sequence, i);
        EXPECT_EQ(r.dropped_before, 0u);
        EXPECT_GE(r.latency_ms, 0.0);
        if (i == bad) {
          EXPECT_NE(r.error.find(r.name), std::string::npos) << r.error;
          EXPECT_TRUE(r.detections.detections.empty());
          continue;
        }
        ASSERT_TRUE(r.error.empty()) << r.error;
        ASSERT_EQ(r.detections.detections.size(), 1u);
        ExpectSameDetection(r.detections.detections[0], expected[i].detections[0], r.name);
        found += r.detections.detections[0].found;
        ahead += r.features_ahead;
      }
      StreamResult extra;
      EXPECT_FALSE(stream.TryPop(&extra));
      std::printf("window %d overlap %d: found %d of %zu, features ahead in %d\n", window, overlap,
                  found, n - 1, ahead);
      EXPECT_GE(found, static_cast<int>(n) - 4);
      // Without the window every search is the whole frame, so stage 1's features serve every
      // frame but the first (decided before any frame) and the one after the bad frame.
      if (!window && overlap) {
        EXPECT_GE(ahead, static_cast<int>(n) - 3);
      }
    }
  }
}

// A source faster than the detector: the consumer holds the first result until every frame is
// pushed, so the detector cannot keep up at all. The input queue never grows past its capacity,
// the oldest frames are dropped and counted, the newest frame is processed, and every frame is
// accounted for (processed or dropped).
TEST(StreamDetector, FasterSourceDropsTheOldestFramesAndStaysBounded) {
  const size_t n = RenderedApproach().images.size();
  std::mutex mutex;
  std::condition_variable released_changed;
  bool released = false;
  std::vector<StreamResult> results;
  StreamOptions so;
  so.queue_capacity = 2;
  StreamDetector stream(MakeDetector(), so, [&](StreamResult&& r) {
    std::unique_lock<std::mutex> lock(mutex);
    released_changed.wait(lock, [&] { return released; });
    results.push_back(std::move(r));
  });
  int refused = 0;
  for (size_t i = 0; i < n; ++i) refused += !stream.Push(FrameOf(i));
  {
    std::lock_guard<std::mutex> lock(mutex);
    released = true;
  }
  released_changed.notify_all();
  stream.Finish();
  const StreamStats stats = stream.stats();
  EXPECT_EQ(stats.pushed, n);
  EXPECT_EQ(stats.processed + stats.dropped, n);
  EXPECT_LE(stats.max_queued, 2u);
  // In flight at most: one frame searched, one prepared, the queue.
  EXPECT_LE(stats.processed, 2u + 2u);
  EXPECT_GE(stats.dropped, n - 4);
  EXPECT_EQ(static_cast<uint64_t>(refused), stats.dropped);
  ASSERT_EQ(results.size(), stats.processed);
  EXPECT_EQ(results.back().sequence, n - 1) << "the newest frame was dropped";
  uint64_t accounted = 0;
  for (size_t k = 0; k < results.size(); ++k) {
    if (k > 0) {
      EXPECT_GT(results[k].sequence, results[k - 1].sequence);
    }
    accounted += results[k].dropped_before + 1;
    EXPECT_TRUE(results[k].error.empty()) << results[k].error;
  }
  EXPECT_EQ(accounted, n);

  // The same source paced at 60 frames per second on its own thread: whatever the machine's
  // speed, the queue stays within its capacity and every frame is accounted for.
  StreamDetector paced(MakeDetector(), so);
  std::thread source([&] {
    auto next = std::chrono::steady_clock::now();
    for (size_t i = 0; i < n; ++i) {
      std::this_thread::sleep_until(next);
      paced.Push(FrameOf(i));
      next += std::chrono::microseconds(16667);
    }
  });
  source.join();
  paced.Finish();
  const StreamStats p = paced.stats();
  EXPECT_EQ(p.processed + p.dropped, n);
  EXPECT_LE(p.max_queued, 2u);
  std::printf("60 fps playback: %llu processed, %llu dropped\n",
              static_cast<unsigned long long>(p.processed),
              static_cast<unsigned long long>(p.dropped));
}

// Projected centre of the object under its true pose, rectified left pixels.
cv::Point2d TrueCentrePx(const Detector& detector, size_t i) {
  const Approach& a = RenderedApproach();
  const RectifiedStereo& r = detector.rectified();
  Eigen::Matrix4d left_from_left_rect;
  cv::cv2eigen(cv::Mat(r.LeftFromLeftRect()), left_from_left_rect);
  const Eigen::Matrix4d left_rect_from_object =
      left_from_left_rect.inverse() * a.renderer->frame(i).left_from_object.matrix();
  const Eigen::Vector3d c =
      (left_rect_from_object * a.renderer->object().Centre().homogeneous()).head<3>();
  return {r.f * c.x() / c.z() + r.cx, r.f * c.y() / c.z() + r.cy};
}

// The object moving across the image at a known speed: the first approach frame's rectified pair
// shifted by 16 px per frame to the right (both images alike, so the disparities stay). Frames
// 0-3 are seen, 4-8 skipped, 9-11 seen. The window of frame 9 is predicted over the six frame
// periods since frame 3, so it is centred on the object (within a few pixels) and the object is
// found in it; without the times (the frames taken as consecutive) the window is predicted one
// frame ahead and lies five frames' motion (80 px) behind the object.
TEST(StreamDetector, MovingWindowPredictsOverGaps) {
  const Approach& a = RenderedApproach();
  auto timed = MakeDetector();
  auto untimed = MakeDetector();
  cv::Mat left_rect, right_rect;
  timed->Rectify("base", a.images[0].left, a.images[0].right, &left_rect, &right_rect);
  const double speed_px = 16;
  const cv::Point2d start = TrueCentrePx(*timed, 0);
  const cv::Rect full(0, 0, left_rect.cols, left_rect.rows);
  for (int k : {0, 1, 2, 3, 9, 10, 11}) {
    const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, speed_px * k, 0, 1, 0);
    cv::Mat l, r;
    cv::warpAffine(left_rect, l, shift, left_rect.size());
    cv::warpAffine(right_rect, r, shift, right_rect.size());
    const std::string name = "shifted " + std::to_string(k);
    const Detection d = timed->ProcessRectified(name, l, r, k * kFramePeriodS).detections[0];
    const Detection u = untimed->ProcessRectified(name, l, r).detections[0];
    ASSERT_TRUE(d.found) << name;
    const cv::Point2d truth(start.x + speed_px * k, start.y);
    auto offset = [&](const cv::Rect& w) {
      return std::hypot(w.x + 0.5 * w.width - truth.x, w.y + 0.5 * w.height - truth.y);
    };
    std::printf("%s: window %dx%d, centre %.1f px from the object's (untimed %.1f px, %s)\n",
                name.c_str(), d.window.width, d.window.height, offset(d.window), offset(u.window),
                u.found ? "found" : "not found");
    if (k >= 2) {
      // Tracked at constant velocity (from frame 2 on the motion is known).
      EXPECT_NE(d.window, full) << name;
      EXPECT_LT(offset(d.window), 8.0) << name;
    }
    if (k == 9) {
      EXPECT_GT(offset(u.window), 60.0) << "the untimed window should lag behind";
    }
  }
}

// Frames of a real approach skipped: the detections through the stream equal those of the
// one-frame loop given the same frames and times.
TEST(StreamDetector, GapsGiveTheOneFrameLoopsDetections) {
  const Approach& a = RenderedApproach();
  const size_t n = a.images.size();
  // Frames 0-5, a gap of 4, frames 10-13, a gap of 6, frames 20-23.
  std::vector<size_t> kept;
  for (size_t i = 0; i < n; ++i) {
    if (i <= 5 || (i >= 10 && i <= 13) || i >= 20) kept.push_back(i);
  }
  auto reference = MakeDetector();
  std::vector<Detection> expected;
  for (size_t i : kept) {
    const StreamFrame f = FrameOf(i);
    expected.push_back(reference->Process(f.name, f.left, f.right, f.timestamp_s).detections[0]);
    EXPECT_TRUE(expected.back().found) << f.name;
  }
  StreamOptions so;
  so.result_capacity = static_cast<int>(n);
  so.filter_pose = true;  // The raw detections stay as they are beside the filtered poses.
  StreamDetector stream(MakeDetector(), so);
  for (size_t i : kept) stream.Push(FrameOf(i), /*wait=*/true);
  stream.Finish();
  StreamResult r;
  size_t got = 0;
  while (stream.TryPop(&r)) {
    ASSERT_TRUE(r.error.empty()) << r.error;
    ASSERT_LT(got, kept.size());
    EXPECT_EQ(r.sequence, got);
    const Detection& d = r.detections.detections.at(0);
    ExpectSameDetection(d, expected[got], r.name);
    ASSERT_EQ(r.filtered.size(), 1u);
    EXPECT_EQ(r.filtered[0].valid, d.found);
    if (got == 0) {
      EXPECT_EQ(r.filtered[0].camera_from_object, d.camera_from_object);
    }
    if (d.found) {
      // Within a centimetre of the raw pose on this smooth approach.
      EXPECT_LT((r.filtered[0].camera_from_object.block<3, 1>(0, 3) -
                 d.camera_from_object.block<3, 1>(0, 3))
                    .norm(),
                0.01)
          << r.name;
    }
    ++got;
  }
  EXPECT_EQ(got, kept.size());
}

TEST(StreamDetector, OptionsCheck) {
  StreamOptions o;
  std::string error;
  EXPECT_TRUE(o.Check(&error));
  o.queue_capacity = 0;
  EXPECT_FALSE(o.Check(&error));
  EXPECT_NE(error.find("queue_capacity"), std::string::npos);
  EXPECT_THROW(StreamDetector(nullptr), Error);
}

}  // namespace
}  // namespace aerograsp
