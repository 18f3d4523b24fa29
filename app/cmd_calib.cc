// `aerograsp calib CAPTURE`: what a capture holds (layout, calibration, baseline) and how well
// its rectification brings matched features onto the same row.
#include <cmath>
#include <iomanip>
#include <memory>
#include <sstream>

#include <opencv2/calib3d.hpp>

#include "app/cli_options.h"
#include "app/command.h"
#include "io/capture.h"
#include "io/error.h"
#include "io/output_guard.h"
#include "io/rectify.h"

namespace aerograsp {
namespace {

// Median |dy| below this is reported as a good rectification.
constexpr double kGoodRectificationPx = 0.5;

struct CalibCommand {
  std::string capture_path;
  CaptureOptions capture;
  RectificationCheckOptions check;
  OptionRegistry registry;
  std::unique_ptr<CliOptions> cli;
};

nlohmann::json CameraJson(const CameraIntrinsics& c) {
  return {{"width", c.width}, {"height", c.height},        {"fx", c.fx}, {"fy", c.fy}, {"cx", c.cx},
          {"cy", c.cy},       {"distortion", c.distortion}};
}

std::string CameraText(const CameraIntrinsics& c) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(3) << "fx " << c.fx << "  fy " << c.fy << "  cx " << c.cx
    << "  cy " << c.cy << std::defaultfloat << std::setprecision(4) << "  distortion [";
  for (size_t i = 0; i < c.distortion.size(); ++i) s << (i ? " " : "") << c.distortion[i];
  s << "]";
  return s.str();
}

int RunCalib(const CalibCommand& cmd, CommandContext& context) {
  const auto capture = Capture::Open(cmd.capture_path, cmd.capture);
  for (const std::string& w : capture->warnings()) context.Warn(w);
  const StereoCalibration& c = capture->calibration();
  const RectifiedStereo rect = RectifiedStereo::Compute(c);
  const RectificationCheck check =
      CheckRectification(*capture, rect, cmd.check, context.progress());

  cv::Vec3d rotation;
  cv::Rodrigues(c.right_from_left_R, rotation);
  const double rotation_deg = cv::norm(rotation) * 180.0 / CV_PI;
  const bool aligned = check.num_matches > 0 && check.median_abs_dy_px < kGoodRectificationPx;

  std::ostringstream s;
  s << std::fixed << std::setprecision(3);
  s << "capture      " << capture->path() << "\n";
  s << "format       " << capture->format() << "  (images: " << capture->layout()
    << ", calibration: " << capture->calibration_format() << ")\n";
  s << "calibration  " << c.source << "\n";
  s << "frames       " << capture->size() << "\n";
  s << "image size   " << c.left.width << " x " << c.left.height << "\n";
  s << "left         " << CameraText(c.left) << "\n";
  s << "right        " << CameraText(c.right) << "\n";
  s << "baseline     " << std::setprecision(2) << 1000.0 * c.BaselineM() << " mm  (T = ["
    << std::setprecision(5) << c.right_from_left_t[0] << ", " << c.right_from_left_t[1] << ", "
    << c.right_from_left_t[2] << "] m, rotation " << std::setprecision(3) << rotation_deg
    << " deg)\n";
  s << "rectified    f " << rect.f << "  cx " << rect.cx << "  cy " << rect.cy << "  baseline "
    << std::setprecision(2) << 1000.0 * rect.baseline_m << " mm\n";
  s << "rectification check: median |dy| " << std::setprecision(3) << check.median_abs_dy_px
    << " px (90% " << check.p90_abs_dy_px << " px) over " << check.num_matches
    << " SIFT matches in the first " << check.num_pairs
    << " pair(s): " << (aligned ? "rows correspond" : "POOR - check the calibration") << "\n";
  context.Print(s.str());

  nlohmann::json warnings = nlohmann::json::array();
  for (const std::string& w : capture->warnings()) warnings.push_back(w);
  const cv::Matx33d& R = c.right_from_left_R;
  context.EmitJson({
      {"capture", capture->path()},
      {"format", capture->format()},
      {"layout", capture->layout()},
      {"calibration_format", capture->calibration_format()},
      {"calibration_source", c.source},
      {"frames", capture->size()},
      {"left", CameraJson(c.left)},
      {"right", CameraJson(c.right)},
      {"baseline_m", c.BaselineM()},
      {"right_from_left",
       {{"R",
         {{R(0, 0), R(0, 1), R(0, 2)}, {R(1, 0), R(1, 1), R(1, 2)}, {R(2, 0), R(2, 1), R(2, 2)}}},
        {"t_m", {c.right_from_left_t[0], c.right_from_left_t[1], c.right_from_left_t[2]}},
        {"rotation_deg", rotation_deg}}},
      {"rectified",
       {{"f", rect.f}, {"cx", rect.cx}, {"cy", rect.cy}, {"baseline_m", rect.baseline_m}}},
      {"rectification_check",
       {{"feature", "sift"},
        {"pairs", check.num_pairs},
        {"matches", check.num_matches},
        {"median_abs_dy_px", check.median_abs_dy_px},
        {"p90_abs_dy_px", check.p90_abs_dy_px},
        {"rows_correspond", aligned}}},
      {"warnings", warnings},
  });
  return 0;
}

}  // namespace

void RegisterCalibCommand(CLI::App& app, RunFunction* run) {
  auto cmd = std::make_shared<CalibCommand>();
  cmd->capture.Register(&cmd->registry);
  cmd->check.Register(&cmd->registry);
  CLI::App* sub = app.add_subcommand(
      "calib", "Show a capture's layout, calibration and baseline, and check its rectification");
  sub->add_option("CAPTURE", cmd->capture_path,
                  "Capture folder (left/+right/, frames/, EuRoC mav0, ...) or side-by-side video")
      ->required()
      ->type_name("PATH");
  sub->fallthrough();  // Global flags (--json, --quiet) may follow the capture path.
  cmd->cli = std::make_unique<CliOptions>(sub, &cmd->registry);
  sub->callback([cmd, run] {
    // calib writes only --write-config: never onto the capture or the --config it reads.
    OutputGuard guard;
    guard.AddInput(cmd->capture_path, "CAPTURE");
    cmd->cli->AddPaths(&guard);
    guard.Check();
    cmd->cli->Apply();
    guard.AddCapture(cmd->capture_path, cmd->capture);
    guard.Check();
    std::string error;
    if (!cmd->capture.Check(&error) || !cmd->check.Check(&error)) throw CLI::ValidationError(error);
    *run = [cmd](CommandContext& context) { return RunCalib(*cmd, context); };
  });
}

}  // namespace aerograsp
