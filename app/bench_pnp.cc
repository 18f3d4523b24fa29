// `aerograsp bench pnp MODEL CAPTURE`: the paper's Table 2 — PnP time and pose error for
// reprojection errors 3/5/7/8 px by confidence 0.99/0.999/0.9999. The pose error needs the
// capture's gt.json (rendered captures, `aerograsp synth`); without it only times are shown.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>

#include <Eigen/Geometry>

#include "app/cli_options.h"
#include "app/command.h"
#include "app/pose_error.h"
#include "io/capture.h"
#include "io/error.h"
#include "io/model_io.h"
#include "io/options.h"
#include "modeling/runtime/detector.h"

namespace aerograsp {
namespace {

struct BenchPnpState {
  std::string model;
  std::string capture;
  int frames = 0;
  CaptureOptions capture_options;
  DetectOptions detect;
  OptionRegistry registry;
  std::unique_ptr<CliOptions> cli;
};

double Median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

int RunBenchPnp(BenchPnpState& s, CommandContext& context) {
  s.cli->Apply();
  if (s.cli->wrote_config()) return 0;
  std::string error;
  if (!s.detect.Check(&error)) throw UsageError(error);
  const Model model = ReadModel(s.model);
  const auto capture = Capture::Open(s.capture, s.capture_options);
  // Ground truth by frame name, when the capture was rendered.
  std::map<std::string, Eigen::Matrix4d> truth;
  const std::string gt_path = (std::filesystem::path(s.capture) / "gt.json").string();
  if (std::filesystem::exists(gt_path)) {
    std::ifstream in(gt_path);
    nlohmann::json gt;
    try {
      in >> gt;
      for (const auto& f : gt.at("frames")) {
        if (!f.at("object_present").get<bool>()) continue;
        Eigen::Matrix4d T;
        for (int r = 0; r < 4; ++r) {
          for (int c = 0; c < 4; ++c) T(r, c) = f.at("T_left_from_object")[r][c].get<double>();
        }
        truth[f.at("name").get<std::string>()] = T;
      }
    } catch (const std::exception& e) {
      throw Error(gt_path + ": " + e.what());
    }
  }
  const size_t n = s.frames > 0 ? std::min<size_t>(s.frames, capture->size()) : capture->size();
  std::vector<StereoFrame> frames;
  for (size_t i = 0; i < n; ++i) frames.push_back(capture->Read(i));
  const Eigen::Vector3d centre = 0.5 * (model.bbox_min_in_object + model.bbox_max_in_object);

  const double reprojections[] = {3, 5, 7, 8};
  const double confidences[] = {0.99, 0.999, 0.9999};
  std::ostringstream time_table, error_table;
  time_table << std::fixed << std::setprecision(1);
  error_table << std::fixed << std::setprecision(2);
  time_table << "\nPnP time (RANSAC + stereo check + refinement), mean ms per frame; " << n
             << " frames, method " << ChoiceName(s.detect.detector.pnp_method) << ", hypotheses "
             << ChoiceName(s.detect.detector.hypotheses)
             << ", no one-camera fallback\n\n| confidence |";
  error_table << "\nPose error (median centre error mm / median rotation deg / found frames)\n\n"
              << "| confidence |";
  for (double r : reprojections) {
    time_table << " " << r << " px |";
    error_table << " " << r << " px |";
  }
  time_table << "\n|---|---|---|---|---|\n";
  error_table << "\n|---|---|---|---|---|\n";
  nlohmann::json json = nlohmann::json::array();
  for (double confidence : confidences) {
    time_table << "| " << std::setprecision(4) << confidence << std::setprecision(1) << " |";
    error_table << "| " << std::setprecision(4) << confidence << std::setprecision(2) << " |";
    for (double reprojection : reprojections) {
      DetectorOptions o = s.detect.detector;
      o.pnp_confidence = confidence;
      o.pnp_reprojection_px = reprojection;
      o.moving_window = false;             // Every frame sees the same matches in every cell.
      o.left_only = o.right_only = false;  // PnP on the stereo matches only, as the paper's.
      Detector detector({model}, capture->calibration(), o, s.detect.stereo, s.detect.arm);
      double pnp_ms = 0;
      int found = 0;
      std::vector<double> centre_mm, rotation_deg;
      for (const StereoFrame& f : frames) {
        CheckCancelled(context.progress());
        const Detection d = detector.Process(f).detections.at(0);
        pnp_ms += d.time.pnp_ms;
        found += d.found;
        auto it = truth.find(f.name);
        if (d.found && it != truth.end()) {
          const Eigen::Matrix4d& T = it->second;
          const Eigen::Matrix4d& E = d.camera_from_object;
          centre_mm.push_back(1000 * ((E.block<3, 3>(0, 0) * centre + E.block<3, 1>(0, 3)) -
                                      (T.block<3, 3>(0, 0) * centre + T.block<3, 1>(0, 3)))
                                         .norm());
          rotation_deg.push_back(RotationErrorDeg(T.block<3, 3>(0, 0), E.block<3, 3>(0, 0)));
        }
      }
      pnp_ms /= std::max<size_t>(1, frames.size());
      time_table << " " << pnp_ms << " |";
      error_table << " " << Median(centre_mm) << " / " << Median(rotation_deg) << " / " << found
                  << " |";
      json.push_back({{"confidence", confidence},
                      {"reprojection_px", reprojection},
                      {"pnp_ms", pnp_ms},
                      {"found", found},
                      {"median_centre_error_mm", Median(centre_mm)},
                      {"median_rotation_error_deg", Median(rotation_deg)}});
    }
    time_table << "\n";
    error_table << "\n";
  }
  context.Print(time_table.str() + (truth.empty() ? std::string() : error_table.str()));
  context.EmitJson({{"model", s.model}, {"capture", s.capture}, {"cells", json}});
  return 0;
}

}  // namespace

void RegisterBenchPnpCommand(CLI::App& bench, RunFunction* run) {
  auto state = std::make_shared<BenchPnpState>();
  CLI::App* cmd = bench.add_subcommand(
      "pnp", "The paper's Table 2: PnP time and pose error by reprojection error and confidence");
  cmd->add_option("MODEL", state->model, "Model file (.agm)")->required()->type_name("FILE");
  cmd->add_option("CAPTURE", state->capture, "Capture folder (with gt.json for the pose error)")
      ->required();
  cmd->add_option("--frames", state->frames, "Use the first N frames (0 = all)")
      ->check(CLI::NonNegativeNumber);
  state->capture_options.Register(&state->registry);
  state->detect.Register(&state->registry);
  state->cli = std::make_unique<CliOptions>(cmd, &state->registry);
  cmd->callback([run, state] {
    *run = [state](CommandContext& context) { return RunBenchPnp(*state, context); };
  });
}

}  // namespace aerograsp
