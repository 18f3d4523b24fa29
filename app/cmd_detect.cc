// `aerograsp detect MODEL... CAPTURE`: the online detector over a capture, one JSON line per frame
// and model.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>

#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>

#include "app/cli_options.h"
#include "app/command.h"
#include "app/ground_truth.h"
#include "app/live_source.h"
#include "app/pose_error.h"
#include "io/atomic_file.h"
#include "io/capture.h"
#include "io/error.h"
#include "io/model_io.h"
#include "io/numeric.h"
#include "io/options.h"
#include "io/output_guard.h"
#include "modeling/runtime/annotate.h"
#include "modeling/runtime/detector.h"
#include "modeling/runtime/ros_json.h"
#include "modeling/runtime/stream_detector.h"

namespace aerograsp {
namespace {

// Scores of one model over a capture against its ground truth (ScorePose). Gross
// errors: found poses more than 20 mm or 5 degrees off (the detector's accuracy goal).
struct Score {
  int present = 0, found_present = 0, absent = 0, found_absent = 0;
  int occluded = 0, found_occluded = 0, gross = 0;
  std::vector<double> centre_mm, rotation_deg;

  void Add(const GroundTruth& gt, const GroundTruth::Frame& f, const Detection& d) {
    if (!f.present) {
      ++absent;
      found_absent += d.found;
      return;
    }
    ++present;
    occluded += f.occluded;
    if (!d.found) return;
    ++found_present;
    found_occluded += f.occluded;
    const PoseError error = ScorePose(gt, f, d.camera_from_object);
    centre_mm.push_back(1000.0 * error.centre_m);
    rotation_deg.push_back(error.rotation_deg);
    gross += centre_mm.back() > 20 || rotation_deg.back() > 5;
  }
  static double Median(std::vector<double> v) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  }
  static double Max(const std::vector<double>& v) {
    return v.empty() ? 0 : *std::max_element(v.begin(), v.end());
  }
  nlohmann::json Json() const {
    return {{"frames_with_object", present},
            {"found", found_present},
            {"detection_rate", present ? double(found_present) / present : 0.0},
            {"frames_without_object", absent},
            {"false_detections", found_absent},
            {"centre_error_mm", {{"median", Median(centre_mm)}, {"max", Max(centre_mm)}}},
            {"rotation_error_deg", {{"median", Median(rotation_deg)}, {"max", Max(rotation_deg)}}},
            {"clear", {{"frames", present - occluded}, {"found", found_present - found_occluded}}},
            {"occluded", {{"frames", occluded}, {"found", found_occluded}}},
            {"poses_over_20mm_or_5deg", gross}};
  }
};

struct DetectState {
  std::vector<std::string> inputs;  // MODEL... CAPTURE
  std::string ground_truth;
  std::string output;
  std::string annotate;
  std::string ros_frame_id;
  bool no_window = false;
  bool stop_on_bad_frame = false;
  // --live SOURCE (app/live_source.h): every input is a model.
  std::string live;
  double live_rate = 30;
  std::string live_calibration;
  std::string live_size = "1280x720";
  int live_width = 0, live_height = 0;  // live_size, read when the options are checked.
  int live_queue = 1;
  bool live_filter = false;
  CaptureOptions capture;
  DetectOptions detect;
  OptionRegistry registry;
  std::unique_ptr<CliOptions> cli;
};

// The models, the capture, the ground truth and a --config are read; -o, --annotate and
// --write-config are written.
OutputGuard DetectGuard(const DetectState& s) {
  OutputGuard guard;
  const size_t models = s.live.empty() ? s.inputs.size() - 1 : s.inputs.size();
  for (size_t i = 0; i < models && i < s.inputs.size(); ++i) guard.AddInput(s.inputs[i], "MODEL");
  if (s.live.empty() && !s.inputs.empty()) guard.AddCapture(s.inputs.back(), s.capture);
  if (!s.live.empty() && std::filesystem::exists(s.live) &&
      !std::filesystem::is_character_file(s.live)) {
    guard.AddCapture(s.live, s.capture);
  }
  guard.AddInput(s.live_calibration, "--live-calibration");
  guard.AddInput(s.ground_truth, "--ground-truth");
  guard.AddOutput(s.output, "-o");
  guard.AddOutput(s.annotate, "--annotate");
  s.cli->AddPaths(&guard);
  return guard;
}

// Usage errors (bad or out-of-range options, a bad config, an output onto an input) are thrown
// while parsing, before any file is read, as in every command: exit code 2.
void ApplyOptions(DetectState& s) {
  const size_t models = s.live.empty() ? s.inputs.size() - 1 : s.inputs.size();
  if (s.live.empty() && s.inputs.size() < 2) {
    throw UsageError(
        "give one or more models and then the capture (or the models and --live "
        "SOURCE)");
  }
  if (!s.live.empty()) {
    if (!s.ground_truth.empty()) throw UsageError("--ground-truth is for captures, not --live");
    if (!s.annotate.empty()) throw UsageError("--annotate is for captures, not --live");
    if (!(s.live_rate >= 0)) throw UsageError("--live-rate must be >= 0 frames per second");
    if (s.live_queue < 1) throw UsageError("--live-queue must be at least 1");
    ParseImageSize(s.live_size, "--live-size", &s.live_width, &s.live_height);
  }
  for (size_t i = 0; i < models; ++i) {
    for (size_t j = i + 1; j < models; ++j) {
      if (SamePath(s.inputs[i], s.inputs[j])) {
        throw UsageError(s.inputs[j] + ": the model " + s.inputs[i] +
                         " is given twice (its detections could not be told apart)");
      }
    }
  }
  DetectGuard(s).Check();
  s.cli->Apply();
  DetectGuard(s).Check();  // Again, with the capture options.
  std::string error;
  if (!s.detect.Check(&error) || !s.capture.Check(&error)) {
    throw UsageError(error);
  }
}

// Where the JSON lines go: stdout (flushed per line) or -o FILE (flushed per line into the
// temporary file, renamed into place when the run ends, also when it ends early).
class LineSink {
 public:
  LineSink(const std::string& path, bool print) : print_(print) {
    if (!path.empty()) file_ = std::make_unique<AtomicFileWriter>(path);
  }
  void Write(const nlohmann::json& line) {
    const std::string text = line.dump() + "\n";
    if (file_) {
      file_->Write(text);
    } else if (print_) {
      std::cout << text << std::flush;
    }
  }
  void Commit() {
    if (file_) file_->Commit();
  }

 private:
  bool print_;
  std::unique_ptr<AtomicFileWriter> file_;
};

// A frame that could not be read or processed: its line, and a warning naming it.
nlohmann::json BadFrameLine(const std::string& name, const std::string& error) {
  return {{"frame", name}, {"error", error}};
}

// The models in these files, read in order.
std::vector<Model> ReadModels(const std::vector<std::string>& files) {
  std::vector<Model> models;
  for (const std::string& file : files) models.push_back(ReadModel(file));
  return models;
}

// What a live run counts: filled by the detect thread (the stream's callback), read by the
// source's thread for the status lines and the summary.
struct LiveCounters {
  std::mutex mutex;
  size_t results = 0, bad = 0;
  std::vector<size_t> found;  // Frames each model was found in.
  std::vector<double> latency_ms, second_latency_ms;
  size_t second_results = 0, second_found = 0;  // Since the last status line.
  std::string first_bad;
};

// A live line's "filtered" member: the filtered pose and grasps, null until the filter is valid.
nlohmann::json FilteredJson(const FilteredDetection& f, const Detection& d) {
  nlohmann::json filtered = nullptr;
  if (f.valid) {
    filtered = {{"T_camera_object", MatrixToJson(f.camera_from_object)},
                {"updates", f.updates},
                {"grasps", nlohmann::json::array()}};
    for (size_t g = 0; g < f.camera_from_grasp.size(); ++g) {
      filtered["grasps"].push_back({{"name", d.grasps[g].name},
                                    {"T_camera_grasp", MatrixToJson(f.camera_from_grasp[g])},
                                    {"T_arm_grasp", MatrixToJson(f.arm_from_grasp[g])}});
    }
  }
  return filtered;
}

// The stream's callback: one result's lines (an error line, or one line per model with the
// live members), then its counts.
void WriteLiveResult(const DetectState& s, const std::vector<Model>& models,
                     const std::string& ros_frame_id, CommandContext& context,
                     const StreamResult& r, LineSink* sink, LiveCounters* counters) {
  if (!r.error.empty()) {
    nlohmann::json line = BadFrameLine(r.name, r.error);
    line["timestamp_s"] = r.timestamp_s;
    sink->Write(line);
    context.Warn("frame " + r.name + ": " + r.error);
  }
  size_t found = 0;
  for (size_t m = 0; m < r.detections.detections.size(); ++m) {
    const Detection& d = r.detections.detections[m];
    found += d.found;
    nlohmann::json line = DetectionToJson(d, r.name);
    line["model_file"] = s.inputs[m];
    line["ros"] = DetectionToRosJson(
        d, models[m].grasps, static_cast<int64_t>(std::llround(r.timestamp_s * 1e9)), ros_frame_id);
    line["time_ms"]["rectify"] = r.detections.rectify_ms;
    line["time_ms"]["frame"] = r.detections.total_ms;
    line["timestamp_s"] = r.timestamp_s;
    line["latency_ms"] = r.latency_ms;
    line["dropped_before"] = r.dropped_before;
    if (m < r.filtered.size()) line["filtered"] = FilteredJson(r.filtered[m], d);
    sink->Write(line);
  }
  std::lock_guard<std::mutex> lock(counters->mutex);
  ++counters->results;
  ++counters->second_results;
  if (!r.error.empty()) {
    if (counters->bad++ == 0) counters->first_bad = r.name;
    return;
  }
  for (size_t m = 0; m < r.detections.detections.size(); ++m) {
    counters->found[m] += r.detections.detections[m].found;
  }
  counters->second_found += found > 0;
  counters->latency_ms.push_back(r.latency_ms);
  counters->second_latency_ms.push_back(r.latency_ms);
}

// The status line on stderr (once a second): rate, median latency and drops over the last
// `span_s` seconds; starts the next second's counts.
void PrintLiveStatus(double span_s, size_t dropped, size_t last_dropped, LiveCounters* counters) {
  std::lock_guard<std::mutex> lock(counters->mutex);
  char buf[256];
  std::snprintf(
      buf, sizeof(buf),
      "live: %.1f fps, latency %.0f ms (median), dropped %zu (%zu in total), "
      "found in %.0f %% of frames",
      counters->second_results / span_s, Median(counters->second_latency_ms),
      dropped - last_dropped, dropped,
      counters->second_results ? 100.0 * counters->second_found / counters->second_results : 0.0);
  std::cerr << buf << "\n";
  counters->second_results = counters->second_found = 0;
  counters->second_latency_ms.clear();
}

// The end of a live run: the summary as text and JSON; throws when results were bad.
void ReportLiveRun(const DetectState& s, const LiveSource& source, const std::vector<Model>& models,
                   bool interrupted, size_t received, size_t skipped_total, double wall_s,
                   const StreamStats& st, const LiveCounters& counters, CommandContext& context) {
  const size_t dropped = st.dropped + skipped_total;
  std::ostringstream text;
  text << "\n"
       << (interrupted ? "stopped (Ctrl-C): " : "") << received + skipped_total
       << " frames from the source, " << st.processed << " processed, " << dropped << " dropped ("
       << skipped_total << " by the source, " << st.dropped << " waiting for the detector); "
       << (wall_s > 0 ? st.processed / wall_s : 0) << " fps, median latency "
       << Median(counters.latency_ms) << " ms\n";
  nlohmann::json summary = {{"live", s.live},
                            {"source", source.description()},
                            {"interrupted", interrupted},
                            {"frames", received + skipped_total},
                            {"frames_processed", st.processed},
                            {"dropped", dropped},
                            {"dropped_by_source", skipped_total},
                            {"dropped_waiting", st.dropped},
                            {"fps", wall_s > 0 ? st.processed / wall_s : 0},
                            {"median_latency_ms", Median(counters.latency_ms)},
                            {"bad_frames", counters.bad},
                            {"models", nlohmann::json::array()}};
  for (size_t m = 0; m < models.size(); ++m) {
    text << "  " << models[m].name << " (" << s.inputs[m] << "): found in " << counters.found[m]
         << " / " << st.processed << " frames\n";
    summary["models"].push_back(
        {{"name", models[m].name}, {"file", s.inputs[m]}, {"found_frames", counters.found[m]}});
  }
  if (!s.output.empty()) text << "wrote " << s.output << "\n";
  context.Print(text.str());
  context.EmitJson(summary);
  if (counters.bad > 0) {
    throw Error(std::to_string(counters.bad) + " of " + std::to_string(st.processed) +
                " frames could not be processed (their lines carry the error), first: " +
                counters.first_bad);
  }
}

// `detect --live`: frames from a live source through the streaming detector; result lines as
// for a capture (plus latency_ms, timestamp_s, dropped_before), a status line per second on
// stderr, Ctrl-C ends the run normally.
int RunDetectLive(DetectState& s, CommandContext& context) {
  using Clock = std::chrono::steady_clock;
  const std::vector<Model> models = ReadModels(s.inputs);
  LiveSourceOptions lo;
  lo.rate_hz = s.live_rate;
  lo.calibration = s.live_calibration;
  lo.capture = s.capture;
  lo.width = s.live_width;
  lo.height = s.live_height;
  const auto source = LiveSource::Open(s.live, lo);
  auto detector = std::make_unique<Detector>(models, source->calibration(), s.detect);
  // The "ros" poses: stamped with the source's clock, in the frame asked for or a ROS-style name.
  const std::string ros_frame_id =
      !s.ros_frame_id.empty() ? s.ros_frame_id : std::string("left_camera_optical_frame");
  LineSink sink(s.output, !context.flags().json);
  Progress* progress = context.progress();  // Ctrl-C requests a cancel through it.
  const bool status = !context.flags().quiet;

  LiveCounters counters;
  counters.found.assign(models.size(), 0);
  StreamOptions so;
  so.queue_capacity = s.live_queue;
  so.filter_pose = s.live_filter;
  StreamDetector stream(std::move(detector), so, [&](StreamResult&& r) {
    WriteLiveResult(s, models, ros_frame_id, context, r, &sink, &counters);
  });

  context.Print("live: " + source->description() + "\n");
  size_t received = 0, skipped_total = 0;
  bool interrupted = false;
  const auto start = Clock::now();
  auto last_status = start;
  size_t last_dropped = 0;
  try {
    StreamFrame frame;
    size_t skipped = 0;
    for (;;) {
      CheckCancelled(progress);
      const bool more = source->Next(&frame, &skipped);
      skipped_total += skipped;
      if (!more) break;
      ++received;
      stream.Push(std::move(frame), /*wait=*/!source->clocked());
      const auto now = Clock::now();
      if (status && now - last_status >= std::chrono::seconds(1)) {
        const double span_s = std::chrono::duration<double>(now - last_status).count();
        const StreamStats st = stream.stats();
        const size_t dropped = st.dropped + skipped_total;
        PrintLiveStatus(span_s, dropped, last_dropped, &counters);
        last_dropped = dropped;
        last_status = now;
      }
    }
    stream.Finish();
  } catch (const CancelledError&) {
    interrupted = true;  // Ctrl-C: the normal end of a live run.
    stream.Stop();
  } catch (...) {
    stream.Stop();
    sink.Commit();
    if (!s.output.empty()) context.kept_output = "the lines decided so far in " + s.output;
    throw;
  }
  sink.Commit();
  const double wall_s = std::chrono::duration<double>(Clock::now() - start).count();
  ReportLiveRun(s, *source, models, interrupted, received, skipped_total, wall_s, stream.stats(),
                counters, context);
  return 0;
}

// What a run over a capture counts, for its summary.
struct CaptureTally {
  explicit CaptureTally(size_t models) : found(models, 0), scores(models) {}
  std::vector<int> found;  // Frames each model was found in.
  double total_ms = 0;
  size_t processed = 0;
  std::vector<std::string> bad_frames;
  std::vector<Score> scores;  // Against --ground-truth, when given.
};

// A processed frame's lines, one per model (pose, "ros" pose stamped `stamp_ns`, times); counts
// it in `tally`, scoring it against `gt` with --ground-truth.
void WriteFrameLines(const DetectState& s, const std::vector<std::string>& model_files,
                     const Detector& detector, const GroundTruth& gt, int64_t stamp_ns,
                     const std::string& ros_frame_id, const StereoFrame& frame,
                     const FrameDetections& result, LineSink* sink, CaptureTally* tally) {
  ++tally->processed;
  tally->total_ms += result.total_ms;
  for (size_t m = 0; m < result.detections.size(); ++m) {
    const Detection& d = result.detections[m];
    tally->found[m] += d.found;
    if (!s.ground_truth.empty()) {
      auto it = gt.frames.find(frame.name);
      if (it == gt.frames.end()) {
        throw Error(s.ground_truth + ": no ground truth for frame " + frame.name);
      }
      tally->scores[m].Add(gt, it->second, d);
    }
    nlohmann::json line = DetectionToJson(d, frame.name);
    line["model_file"] = model_files[m];
    line["ros"] = DetectionToRosJson(d, detector.models()[m].grasps, stamp_ns, ros_frame_id);
    line["time_ms"]["rectify"] = result.rectify_ms;
    line["time_ms"]["frame"] = result.total_ms;
    sink->Write(line);
  }
}

// --annotate: the rectified left image with every model's detection drawn, as DIR/<frame>.jpg.
void WriteAnnotatedFrame(const std::string& dir, const Detector& detector, const StereoFrame& frame,
                         const FrameDetections& result) {
  cv::Mat image;
  detector.rectified().RectifyLeft(frame.left, &image);
  for (size_t m = 0; m < result.detections.size(); ++m) {
    AnnotateOptions annotate;
    annotate.caption_row = static_cast<int>(m);
    DrawDetection(result.detections[m], detector.models()[m], detector.rectified(), &image,
                  annotate);
  }
  DrawLegend(&image);
  const std::string path =
      (std::filesystem::path(dir) / (std::filesystem::path(frame.name).stem().string() + ".jpg"))
          .string();
  std::vector<uchar> jpeg;
  if (!cv::imencode(".jpg", image, jpeg)) {
    throw Error("cannot encode the annotated frame " + path);
  }
  WriteFileAtomic(path, std::string(jpeg.begin(), jpeg.end()));
}

// The summary's text lines for one model's score against the ground truth file `gt_path`.
std::string GroundTruthText(const std::string& gt_path, const Score& score,
                            const nlohmann::json& sc) {
  char buf[512];
  std::snprintf(buf, sizeof(buf),
                "    against %s: detection rate %.1f %% (%d of %d frames with the object), "
                "%d false detections in %d frames without it\n"
                "    clear frames %d / %d found, occluded frames %d / %d found\n"
                "    centre error median %.2f mm, max %.2f mm; rotation error median %.2f deg, "
                "max %.2f deg; %d poses more than 20 mm or 5 deg off\n",
                gt_path.c_str(), 100.0 * sc["detection_rate"].get<double>(), score.found_present,
                score.present, score.found_absent, score.absent,
                score.found_present - score.found_occluded, score.present - score.occluded,
                score.found_occluded, score.occluded, sc["centre_error_mm"]["median"].get<double>(),
                sc["centre_error_mm"]["max"].get<double>(),
                sc["rotation_error_deg"]["median"].get<double>(),
                sc["rotation_error_deg"]["max"].get<double>(), score.gross);
  return buf;
}

// The end of a run over a capture: the summary as text and JSON; throws when frames were bad.
void ReportCaptureRun(const DetectState& s, const std::string& capture_path, size_t frames,
                      const std::vector<Model>& models, const std::vector<std::string>& model_files,
                      const CaptureTally& tally, CommandContext& context) {
  std::ostringstream text;
  const size_t processed = tally.processed;
  nlohmann::json summary = {{"capture", capture_path},
                            {"frames", frames},
                            {"frames_processed", processed},
                            {"bad_frames", tally.bad_frames},
                            {"mean_frame_ms", processed ? tally.total_ms / processed : 0},
                            {"models", nlohmann::json::array()}};
  text << "\n"
       << frames << " frames, " << (processed ? tally.total_ms / processed : 0)
       << " ms per frame\n";
  for (size_t m = 0; m < models.size(); ++m) {
    text << "  " << models[m].name << " (" << model_files[m] << "): found in " << tally.found[m]
         << " / " << processed << " frames\n";
    nlohmann::json entry = {
        {"name", models[m].name}, {"file", model_files[m]}, {"found_frames", tally.found[m]}};
    if (!s.ground_truth.empty()) {
      const nlohmann::json sc = tally.scores[m].Json();
      entry["ground_truth"] = sc;
      text << GroundTruthText(s.ground_truth, tally.scores[m], sc);
    }
    summary["models"].push_back(entry);
  }
  if (!s.output.empty()) text << "wrote " << s.output << "\n";
  context.Print(text.str());
  context.EmitJson(summary);
  if (!tally.bad_frames.empty()) {
    throw Error(std::to_string(tally.bad_frames.size()) + " of " + std::to_string(frames) +
                " frames could not be read or processed (their lines carry the error), first: " +
                tally.bad_frames.front());
  }
}

// `detect MODEL... CAPTURE`: every frame of the capture through the detector, its lines written
// as it is decided (and kept when the run ends early), then the summary.
int RunDetect(DetectState& s, CommandContext& context) {
  if (s.cli->wrote_config()) return 0;
  if (s.no_window) s.detect.detector.moving_window = false;
  if (!s.live.empty()) return RunDetectLive(s, context);
  const std::string capture_path = s.inputs.back();
  const std::vector<std::string> model_files(s.inputs.begin(), s.inputs.end() - 1);
  const std::vector<Model> models = ReadModels(model_files);
  const auto capture = Capture::Open(capture_path, s.capture);
  for (const auto& w : capture->warnings()) context.Warn(w);
  Detector detector(models, capture->calibration(), s.detect);
  if (!s.annotate.empty()) std::filesystem::create_directories(s.annotate);
  GroundTruth gt;
  if (!s.ground_truth.empty()) gt = ReadGroundTruth(s.ground_truth);

  // The frame the "ros" poses are given in: as asked, else the recording's name of the left
  // camera frame (a bag's header.frame_id), else a ROS-style name for it.
  const std::string ros_frame_id = !s.ros_frame_id.empty() ? s.ros_frame_id
                                   : !capture->camera_frame_id().empty()
                                       ? capture->camera_frame_id()
                                       : std::string("left_camera_optical_frame");

  LineSink sink(s.output, !context.flags().json);
  Progress* progress = context.progress();
  BeginStage(progress, "detect", capture->size());
  CaptureTally tally(models.size());
  try {
    for (size_t i = 0; i < capture->size(); ++i) {
      CheckCancelled(progress);
      const std::string& name = capture->frame_name(i);
      StereoFrame frame;
      FrameDetections result;
      try {
        frame = capture->Read(i);
        result = detector.Process(frame);
      } catch (const CancelledError&) {
        throw;
      } catch (const std::exception& e) {
        const std::string what = dynamic_cast<const cv::Exception*>(&e)
                                     ? static_cast<const cv::Exception&>(e).err
                                     : std::string(e.what());
        sink.Write(BadFrameLine(name, what));
        context.Warn("frame " + name + ": " + what);
        tally.bad_frames.push_back(name);
        if (s.stop_on_bad_frame) {
          throw Error("frame " + name + ": " + what + " (stopped: --stop-on-bad-frame)");
        }
        Advance(progress, i + 1);
        continue;
      }
      WriteFrameLines(s, model_files, detector, gt, capture->stamp_ns(i), ros_frame_id, frame,
                      result, &sink, &tally);
      if (!s.annotate.empty()) WriteAnnotatedFrame(s.annotate, detector, frame, result);
      Advance(progress, i + 1);
    }
  } catch (...) {
    sink.Commit();  // The lines decided so far are kept, whatever ended the run.
    if (!s.output.empty()) context.kept_output = "the lines decided so far in " + s.output;
    throw;
  }
  sink.Commit();
  ReportCaptureRun(s, capture_path, capture->size(), models, model_files, tally, context);
  return 0;
}

}  // namespace

void RegisterDetectCommand(CLI::App& app, RunFunction* run) {
  auto state = std::make_shared<DetectState>();
  CLI::App* cmd = app.add_subcommand(
      "detect",
      "Find modelled objects in a stereo capture: pose per frame and model, grasps in the camera "
      "and arm frames (JSON lines)");
  cmd->add_option("MODEL...CAPTURE", state->inputs,
                  "One or more models (.agm), then the capture (with --live: models only)")
      ->required()
      ->expected(1, -1)
      ->type_name("PATH");
  cmd->add_option("-o,--output", state->output,
                  "Write the JSON lines to FILE.jsonl (default: print them on stdout)");
  cmd->add_option("--annotate", state->annotate,
                  "Write each frame, annotated as the paper's Figure 6, to DIR");
  cmd->add_option("--ground-truth", state->ground_truth,
                  "Score against a rendered capture's gt.json: detection rate, pose errors");
  cmd->add_option("--ros-frame-id", state->ros_frame_id,
                  "frame_id of the ROS-shaped poses in each line's \"ros\" (default: the bag's "
                  "left header.frame_id, else left_camera_optical_frame)");
  cmd->add_flag("--no-search-window", state->no_window,
                "Search the whole frame every time (no moving search window, Algorithm 2)");
  cmd->add_flag("--stop-on-bad-frame", state->stop_on_bad_frame,
                "Stop at the first frame that cannot be read (default: report it as a result line "
                "with its error and go on; the exit code is 1 either way)");
  cmd->add_option("--live", state->live,
                  "Detect in a live stream: a capture or video played back in real time, a "
                  "side-by-side stereo camera (/dev/videoN), gst:PIPELINE or a stream URL; "
                  "Ctrl-C stops");
  cmd->add_option("--live-rate", state->live_rate,
                  "--live playback of a recording: frames per second on their own clock (0 = as "
                  "fast as the detector goes, none dropped)");
  cmd->add_option("--live-calibration", state->live_calibration,
                  "--live camera or stream: its calibration (ZED SN*.conf or calibration.yaml)");
  cmd->add_option("--live-size", state->live_size,
                  "--live camera or stream: one camera's image size (default 1280x720)");
  cmd->add_option("--live-queue", state->live_queue,
                  "--live: frames that may wait for the detector (the oldest is dropped)");
  cmd->add_flag("--live-filter", state->live_filter,
                "--live: also a constant-velocity filtered pose per line (\"filtered\", beside "
                "the raw pose; restarted when the object is lost)");
  state->capture.Register(&state->registry);
  state->detect.Register(&state->registry);
  state->cli = std::make_unique<CliOptions>(cmd, &state->registry);
  cmd->callback([run, state] {
    ApplyOptions(*state);
    *run = [state](CommandContext& context) { return RunDetect(*state, context); };
  });
}

}  // namespace aerograsp
