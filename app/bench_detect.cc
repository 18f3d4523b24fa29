// `aerograsp bench detect MODEL... CAPTURE`: per-stage time and frames per second of the online
// detector, whole frame and with the moving window, against the floor (feature extraction alone in
// both full images), as a Markdown table.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <ctime>
#include <iomanip>
#include <mutex>
#include <sstream>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "app/cli_options.h"
#include "app/command.h"
#include "io/capture.h"
#include "io/error.h"
#include "io/model_io.h"
#include "io/numeric.h"
#include "io/options.h"
#include "io/progress.h"
#include "modeling/runtime/detector.h"
#include "modeling/runtime/stereo_features.h"
#include "modeling/runtime/stream_detector.h"

namespace aerograsp {
namespace {

struct BenchDetectState {
  std::vector<std::string> inputs;
  int frames = 0;
  int repeats = 1;
  bool live = false;
  CaptureOptions capture;
  DetectOptions detect;
  OptionRegistry registry;
  std::unique_ptr<CliOptions> cli;
};

// CPU time of the whole process (every thread), ms: the work done, whatever else the machine
// is running.
double ProcessCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}

struct Row {
  std::string mode;
  double rectify = 0, features = 0, stereo = 0, matching = 0, pnp = 0, total = 0, cpu = 0;
  int found = 0, frames = 0;
};

// `--live`: today's one-frame loop against the streaming detector (StreamDetector), in the same
// run: throughput with every frame processed (the stream pushed as fast as it takes frames), and
// the capture-to-result latency of a live source at the one-frame loop's own rate (queue of one,
// the frames it cannot take dropped) against the loop's median time per frame (its latency when a
// frame is taken the moment the loop is free).
void LiveTable(const BenchDetectState& s, const std::vector<Model>& models,
               const StereoCalibration& calibration, const std::vector<StereoFrame>& frames,
               double floor_ms, std::ostringstream* t, nlohmann::json* json) {
  using Clock = std::chrono::steady_clock;
  const size_t n = frames.size() * s.repeats;
  auto frame_of = [&](size_t k) {
    StreamFrame f;
    const StereoFrame& sf = frames[k % frames.size()];
    f.name = sf.name;
    f.left = sf.left;
    f.right = sf.right;
    f.timestamp_s = k / 30.0;
    return f;
  };
  *t << "\n| mode | one-frame loop ms | fps | streaming ms | fps | speed-up | streaming / floor | "
        "found (loop / stream) | one-frame loop latency ms, median | streaming latency ms, median "
        "| "
        "latency / one-frame time | dropped |\n";
  *t << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  (*json)["live"] = nlohmann::json::array();
  for (bool window : {false, true}) {
    DetectorOptions o = s.detect.detector;
    o.moving_window = window;
    // The one-frame loop: its time per frame is also its latency (a frame taken when it is done).
    Detector loop_detector(models, calibration, o, s.detect.stereo, s.detect.arm);
    int loop_found = 0;
    std::vector<double> loop_frame_ms;
    const auto loop_start = Clock::now();
    for (size_t k = 0; k < n; ++k) {
      const StreamFrame f = frame_of(k);
      const auto frame_start = Clock::now();
      for (const Detection& d :
           loop_detector.Process(f.name, f.left, f.right, f.timestamp_s).detections) {
        loop_found += d.found;
      }
      loop_frame_ms.push_back(
          std::chrono::duration<double, std::milli>(Clock::now() - frame_start).count());
    }
    const double loop_latency = Median(loop_frame_ms);
    const double loop_ms =
        std::chrono::duration<double, std::milli>(Clock::now() - loop_start).count() / n;
    // Streaming, every frame processed.
    std::atomic<int> stream_found{0};
    StreamOptions so;
    so.queue_capacity = 2;
    double stream_ms = 0;
    {
      StreamDetector stream(
          std::make_unique<Detector>(models, calibration, o, s.detect.stereo, s.detect.arm), so,
          [&](StreamResult&& r) {
            for (const Detection& d : r.detections.detections) {
              stream_found += d.found;
            }
          });
      const auto start = Clock::now();
      for (size_t k = 0; k < n; ++k) stream.Push(frame_of(k), /*wait=*/true);
      stream.Finish();
      stream_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count() / n;
    }
    // A live source at the one-frame loop's rate: latency and drops.
    std::mutex mutex;
    std::vector<double> latency;
    StreamOptions live;
    live.queue_capacity = 1;
    StreamStats stats;
    {
      StreamDetector stream(
          std::make_unique<Detector>(models, calibration, o, s.detect.stereo, s.detect.arm), live,
          [&](StreamResult&& r) {
            std::lock_guard<std::mutex> lock(mutex);
            latency.push_back(r.latency_ms);
          });
      auto next = Clock::now();
      const auto period = std::chrono::duration_cast<Clock::duration>(
          std::chrono::duration<double, std::milli>(loop_ms));
      for (size_t k = 0; k < n; ++k) {
        std::this_thread::sleep_until(next);
        stream.Push(frame_of(k));
        next += period;
      }
      stream.Finish();
      stats = stream.stats();
    }
    const double median_latency = Median(latency);
    const std::string mode = window ? "moving window" : "full frame";
    *t << "| " << mode << " | " << loop_ms << " | " << 1000.0 / loop_ms << " | " << stream_ms
       << " | " << 1000.0 / stream_ms << " | " << std::setprecision(2) << loop_ms / stream_ms
       << " | " << stream_ms / floor_ms << std::setprecision(1) << " | " << loop_found << " / "
       << stream_found.load() << " | " << loop_latency << " | " << median_latency << " | "
       << std::setprecision(2) << median_latency / loop_latency << std::setprecision(1) << " | "
       << stats.dropped << " / " << stats.pushed << " |\n";
    (*json)["live"].push_back({{"mode", mode},
                               {"loop_ms", loop_ms},
                               {"stream_ms", stream_ms},
                               {"loop_found", loop_found},
                               {"stream_found", stream_found.load()},
                               {"median_latency_ms", median_latency},
                               {"loop_median_latency_ms", loop_latency},
                               {"dropped", stats.dropped},
                               {"pushed", stats.pushed}});
  }
}

// The floor, ms per frame: the features of both full rectified images, as the pipeline extracts
// them (the two at once, ExtractBoth; also its process CPU time) and one after the other.
struct Floor {
  double floor_ms = 0, serial_floor_ms = 0, floor_cpu_ms = 0;
};

// The floor over `repeats` passes of the frames, after one untimed extraction.
Floor MeasureFloor(const FeatureExtractor& extractor, const RectifiedStereo& rect,
                   const std::vector<StereoFrame>& frames, int repeats) {
  Floor floor;
  {
    // One untimed extraction first: buffers, thread pool and caches warm, as in the rows below.
    cv::Mat gray = frames[0].left, left_rect, right_rect;
    if (gray.channels() == 3) cv::cvtColor(frames[0].left, gray, cv::COLOR_BGR2GRAY);
    rect.Rectify(gray, gray, &left_rect, &right_rect);
    std::vector<cv::KeyPoint> kp, kp_right;
    cv::Mat desc, desc_right;
    ExtractBoth(extractor, left_rect, cv::Rect(), right_rect, cv::Rect(), &kp, &desc, &kp_right,
                &desc_right);
  }
  for (int r = 0; r < repeats; ++r) {
    for (const StereoFrame& f : frames) {
      cv::Mat lg, rg, lr, rr;
      lg = f.left;
      rg = f.right;
      if (lg.channels() == 3) cv::cvtColor(f.left, lg, cv::COLOR_BGR2GRAY);
      if (rg.channels() == 3) cv::cvtColor(f.right, rg, cv::COLOR_BGR2GRAY);
      rect.Rectify(lg, rg, &lr, &rr);
      std::vector<cv::KeyPoint> kp, kp_right;
      cv::Mat desc, desc_right;
      Stopwatch clock;
      const double cpu_start = ProcessCpuMs();
      ExtractBoth(extractor, lr, cv::Rect(), rr, cv::Rect(), &kp, &desc, &kp_right, &desc_right);
      floor.floor_ms += clock.ElapsedMs();
      floor.floor_cpu_ms += ProcessCpuMs() - cpu_start;
      clock.Restart();
      extractor.Extract(lr, cv::Rect(), &kp, &desc);
      extractor.Extract(rr, cv::Rect(), &kp, &desc);
      floor.serial_floor_ms += clock.ElapsedMs();
    }
  }
  floor.floor_ms /= frames.size() * repeats;
  floor.serial_floor_ms /= frames.size() * repeats;
  floor.floor_cpu_ms /= frames.size() * repeats;
  return floor;
}

// Adds one frame's stage times (summed over the models), found count and CPU time to `to`.
void AddFrame(Row* to, const FrameDetections& fd, double cpu) {
  to->cpu += cpu;
  to->rectify += fd.rectify_ms;
  to->total += fd.total_ms;
  for (const Detection& d : fd.detections) {
    to->features += d.time.features_ms;
    to->stereo += d.time.stereo_ms;
    to->matching += d.time.matching_ms;
    to->pnp += d.time.pnp_ms;
    to->found += d.found;
  }
  ++to->frames;
}

// The detector's rows, per frame: full frame, moving window, and (when there were any) the
// frames the window tracked.
std::vector<Row> MeasureRows(const BenchDetectState& s, const std::vector<Model>& models,
                             const StereoCalibration& calibration, const RectifiedStereo& rect,
                             const std::vector<StereoFrame>& frames, CommandContext& context) {
  std::vector<Row> rows;
  for (bool window : {false, true}) {
    DetectorOptions o = s.detect.detector;
    o.moving_window = window;
    Detector detector(models, calibration, o, s.detect.stereo, s.detect.arm);
    // With the window, also the frames that were searched in a window (the object tracked from
    // the frame before): the steady state while the drone closes in.
    Row row, tracked;
    row.mode = window ? "moving window" : "full frame";
    tracked.mode = "moving window, tracked frames only";
    const int full_area = rect.width * rect.height;
    for (int r = 0; r < s.repeats; ++r) {
      detector.Reset();
      for (const StereoFrame& f : frames) {
        CheckCancelled(context.progress());
        const double cpu_start = ProcessCpuMs();
        const FrameDetections fd = detector.Process(f);
        const double cpu = ProcessCpuMs() - cpu_start;
        AddFrame(&row, fd, cpu);
        bool windowed = window;
        for (const Detection& d : fd.detections) windowed &= d.window.area() < full_area;
        if (windowed) AddFrame(&tracked, fd, cpu);
      }
    }
    for (Row* to : {&row, &tracked}) {
      if (to->frames == 0) continue;
      for (double* v : {&to->rectify, &to->features, &to->stereo, &to->matching, &to->pnp,
                        &to->total, &to->cpu}) {
        *v /= to->frames;
      }
    }
    rows.push_back(row);
    if (tracked.frames > 0) rows.push_back(tracked);
  }
  return rows;
}

// The Markdown table (floor rows, then the detector's) into `t`, the same numbers into `json`.
void StageTable(const BenchDetectState& s, const FeatureOptions& fo, const RectifiedStereo& rect,
                size_t num_frames, size_t num_models, const Floor& floor,
                const std::vector<Row>& rows, std::ostringstream& t, nlohmann::json& json) {
  const double floor_ms = floor.floor_ms, serial_floor_ms = floor.serial_floor_ms,
               floor_cpu_ms = floor.floor_cpu_ms;
  t << std::fixed << std::setprecision(1);
  t << "\n"
    << fo.type << ", " << rect.width << "x" << rect.height << ", " << num_frames << " frames x "
    << s.repeats << ", " << num_models << " model(s), hypotheses "
    << ChoiceName(s.detect.detector.hypotheses) << ", one-camera fallbacks: left "
    << (s.detect.detector.left_only ? "on" : "off") << ", right "
    << (s.detect.detector.right_only ? "on" : "off") << "\n\n";
  t << "| mode | rectify ms | features ms | stereo filter ms | matching ms | PnP ms | total ms | "
       "fps | found | total / floor | CPU ms (all threads) |\n";
  t << "|---|---|---|---|---|---|---|---|---|---|---|\n";
  t << "| floor, one image after the other | | " << serial_floor_ms << " | | | | "
    << serial_floor_ms << " | " << 1000.0 / serial_floor_ms << " | | " << std::setprecision(2)
    << serial_floor_ms / floor_ms << std::setprecision(1) << " | |\n";
  t << "| floor (features only, both full images at once) | | " << floor_ms << " | | | | "
    << floor_ms << " | " << 1000.0 / floor_ms << " | | 1.0 | " << floor_cpu_ms << " |\n";
  json = {{"feature_type", fo.type},        {"width", rect.width},
          {"height", rect.height},          {"frames", num_frames},
          {"floor_ms", floor_ms},           {"serial_floor_ms", serial_floor_ms},
          {"rows", nlohmann::json::array()}};
  for (const Row& r : rows) {
    t << "| " << r.mode << " | " << r.rectify << " | " << r.features << " | " << r.stereo << " | "
      << r.matching << " | " << r.pnp << " | " << r.total << " | " << 1000.0 / r.total << " | "
      << r.found << "/" << r.frames * num_models << " | " << std::setprecision(2)
      << r.total / floor_ms << std::setprecision(1) << " | " << r.cpu << " |\n";
    json["rows"].push_back({{"mode", r.mode},
                            {"rectify_ms", r.rectify},
                            {"features_ms", r.features},
                            {"stereo_ms", r.stereo},
                            {"matching_ms", r.matching},
                            {"pnp_ms", r.pnp},
                            {"total_ms", r.total},
                            {"fps", 1000.0 / r.total},
                            {"cpu_ms", r.cpu},
                            {"found", r.found}});
  }
}

// `bench detect`: the frames read once, the floor, the detector's rows, the table (and with
// --live the streaming table).
int RunBenchDetect(BenchDetectState& s, CommandContext& context) {
  s.cli->Apply();
  if (s.cli->wrote_config()) return 0;
  std::string error;
  if (!s.detect.Check(&error)) throw UsageError(error);
  const std::string capture_path = s.inputs.back();
  std::vector<Model> models;
  for (size_t i = 0; i + 1 < s.inputs.size(); ++i) models.push_back(ReadModel(s.inputs[i]));
  const auto capture = Capture::Open(capture_path, s.capture);
  const size_t n = s.frames > 0 ? std::min<size_t>(s.frames, capture->size()) : capture->size();
  std::vector<StereoFrame> frames;
  for (size_t i = 0; i < n; ++i) frames.push_back(capture->Read(i));
  if (frames.empty()) throw Error("bench detect: the capture " + capture_path + " has no frames");

  // Floor: the first model's features in both full rectified images, nothing else.
  FeatureOptions fo = FeatureOptions::FromConfig(models[0].features);
  if (s.detect.detector.max_features > 0) fo.max_features = s.detect.detector.max_features;
  const FeatureExtractor extractor(fo);
  const RectifiedStereo rect = RectifiedStereo::Compute(capture->calibration());
  const Floor floor = MeasureFloor(extractor, rect, frames, s.repeats);
  const std::vector<Row> rows =
      MeasureRows(s, models, capture->calibration(), rect, frames, context);

  std::ostringstream t;
  nlohmann::json json;
  StageTable(s, fo, rect, frames.size(), models.size(), floor, rows, t, json);
  if (s.live) LiveTable(s, models, capture->calibration(), frames, floor.floor_ms, &t, &json);
  context.Print(t.str());
  context.EmitJson(json);
  return 0;
}

}  // namespace

void RegisterBenchDetectCommand(CLI::App& bench, RunFunction* run) {
  auto state = std::make_shared<BenchDetectState>();
  CLI::App* cmd = bench.add_subcommand(
      "detect", "Detector speed per stage, whole frame and moving window, against the floor");
  cmd->add_option("MODEL...CAPTURE", state->inputs, "One or more models (.agm), then the capture")
      ->required()
      ->expected(2, -1)
      ->type_name("PATH");
  cmd->add_option("--frames", state->frames, "Use the first N frames (0 = all)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--repeats", state->repeats, "Passes over the frames")
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--live", state->live,
                "Also the streaming detector against the one-frame loop: throughput, and the "
                "latency of a live source at the loop's rate");
  state->capture.Register(&state->registry);
  state->detect.Register(&state->registry);
  state->cli = std::make_unique<CliOptions>(cmd, &state->registry);
  cmd->callback([run, state] {
    *run = [state](CommandContext& context) { return RunBenchDetect(*state, context); };
  });
}

}  // namespace aerograsp
