// `aerograsp detect MODEL... CAPTURE`: the online detector over a capture, one JSON line per frame
// and model.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "app/cli_options.h"
#include "app/command.h"
#include "io/capture.h"
#include "io/error.h"
#include "io/model_io.h"
#include "io/options.h"
#include "modeling/runtime/annotate.h"
#include "modeling/runtime/detector.h"

namespace aerograsp {
namespace {

struct DetectState {
  std::vector<std::string> inputs;  // MODEL... CAPTURE
  std::string output;
  std::string annotate;
  bool no_window = false;
  CaptureOptions capture;
  DetectorOptions detector;
  StereoMatchOptions stereo;
  ArmOptions arm;
  OptionRegistry registry;
  std::unique_ptr<CliOptions> cli;
};

int RunDetect(DetectState& s, CommandContext& context) {
  s.cli->Apply();
  if (s.cli->wrote_config()) return 0;
  std::string error;
  if (!s.detector.Check(&error) || !s.stereo.Check(&error) || !s.arm.Check(&error) ||
      !s.capture.Check(&error)) {
    throw Error(error);
  }
  if (s.no_window) s.detector.moving_window = false;
  const std::string capture_path = s.inputs.back();
  std::vector<Model> models;
  for (size_t i = 0; i + 1 < s.inputs.size(); ++i) models.push_back(ReadModel(s.inputs[i]));
  const auto capture = Capture::Open(capture_path, s.capture);
  for (const auto& w : capture->warnings()) context.Warn(w);
  Detector detector(models, capture->calibration(), s.detector, s.stereo, s.arm);
  if (!s.annotate.empty()) std::filesystem::create_directories(s.annotate);

  std::ostringstream lines;
  Progress* progress = context.progress();
  BeginStage(progress, "detect", capture->size());
  std::vector<int> found(models.size(), 0);
  double total_ms = 0;
  for (size_t i = 0; i < capture->size(); ++i) {
    CheckCancelled(progress);
    const StereoFrame frame = capture->Read(i);
    const FrameDetections result = detector.Process(frame);
    total_ms += result.total_ms;
    for (size_t m = 0; m < result.detections.size(); ++m) {
      const Detection& d = result.detections[m];
      found[m] += d.found;
      nlohmann::json line = DetectionToJson(d, frame.name);
      line["time_ms"]["rectify"] = result.rectify_ms;
      line["time_ms"]["frame"] = result.total_ms;
      lines << line.dump() << "\n";
    }
    if (!s.annotate.empty()) {
      cv::Mat image;
      detector.rectified().RectifyLeft(frame.left, &image);
      for (size_t m = 0; m < result.detections.size(); ++m) {
        DrawDetection(result.detections[m], detector.models()[m], detector.rectified(), &image);
      }
      const std::string path = (std::filesystem::path(s.annotate) /
                                (std::filesystem::path(frame.name).stem().string() + ".jpg"))
                                   .string();
      if (!cv::imwrite(path, image)) throw Error("cannot write the annotated frame " + path);
    }
    Advance(progress, i + 1);
  }
  if (!s.output.empty()) WriteFileAtomic(s.output, lines.str());

  std::ostringstream text;
  nlohmann::json summary = {{"capture", capture_path},
                            {"frames", capture->size()},
                            {"mean_frame_ms", capture->size() ? total_ms / capture->size() : 0},
                            {"models", nlohmann::json::array()}};
  text << "\n"
       << capture->size() << " frames, " << (capture->size() ? total_ms / capture->size() : 0)
       << " ms per frame\n";
  for (size_t m = 0; m < models.size(); ++m) {
    text << "  " << models[m].name << ": found in " << found[m] << " / " << capture->size()
         << " frames\n";
    summary["models"].push_back({{"name", models[m].name}, {"found_frames", found[m]}});
  }
  if (!s.output.empty()) text << "wrote " << s.output << "\n";
  if (s.output.empty() && !context.flags().json) std::cout << lines.str();
  context.Print(text.str());
  context.EmitJson(summary);
  return 0;
}

}  // namespace

void RegisterDetectCommand(CLI::App& app, RunFunction* run) {
  auto state = std::make_shared<DetectState>();
  CLI::App* cmd = app.add_subcommand(
      "detect",
      "Find modelled objects in a stereo capture: pose per frame and model, grasps in the camera "
      "and arm frames (JSON lines)");
  cmd->add_option("inputs", state->inputs, "MODEL.agm... CAPTURE")->required()->expected(2, -1);
  cmd->add_option("-o,--output", state->output,
                  "Write the JSON lines to FILE.jsonl (default: print them on stdout)");
  cmd->add_option("--annotate", state->annotate,
                  "Write each frame, annotated as the paper's Figure 6, to DIR");
  cmd->add_flag("--no-window", state->no_window,
                "Search the whole frame every time (no moving window)");
  state->capture.Register(&state->registry);
  state->detector.Register(&state->registry);
  state->stereo.Register(&state->registry);
  state->arm.Register(&state->registry);
  state->cli = std::make_unique<CliOptions>(cmd, &state->registry);
  cmd->callback([run, state] {
    *run = [state](CommandContext& context) { return RunDetect(*state, context); };
  });
}

}  // namespace aerograsp
