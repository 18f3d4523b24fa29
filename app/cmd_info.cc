// `aerograsp info MODEL`: what a model file holds (points, descriptors, feature configuration,
// views, grasps, bounding box, statistics, provenance), as text or with --json.
#include <filesystem>
#include <functional>
#include <iomanip>
#include <memory>
#include <sstream>

#include "app/build_summary.h"
#include "app/command.h"
#include "io/error.h"
#include "io/model_export.h"
#include "io/model_io.h"
#include "io/text.h"

namespace aerograsp {
namespace {

std::string FileSizeText(uintmax_t bytes) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(1);
  if (bytes < 1024) {
    s << bytes << " B";
  } else if (bytes < 1024 * 1024) {
    s << bytes / 1024.0 << " KiB";
  } else {
    s << bytes / (1024.0 * 1024.0) << " MiB";
  }
  return s.str();
}

std::string MmText(const Eigen::Vector3d& v_m) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(1) << "(" << 1000 * v_m.x() << ", " << 1000 * v_m.y() << ", "
    << 1000 * v_m.z() << ") mm";
  return s.str();
}

std::string AxisText(const Eigen::Vector3d& v) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(3) << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return s.str();
}

int RunInfo(const std::string& path, CommandContext& context) {
  const Model model = ReadModel(path);
  const uintmax_t file_size = std::filesystem::file_size(path);
  nlohmann::json summary = ModelSummary(model);
  summary["file"] = path;
  summary["file_size_bytes"] = file_size;

  // Every text from the file goes through EscapeControl: the reader refuses control characters
  // in names, but free-form JSON (parameters, statistics) and paths reach the terminal too.
  const auto text = [](const std::string& t) { return EscapeControl(t); };
  std::ostringstream s;
  s << std::fixed << std::setprecision(1);
  s << "model        " << text(model.name) << "\n";
  s << "file         " << text(path) << "  (" << FileSizeText(file_size) << ", format version "
    << Model::kFormatVersion << ")\n";
  s << "points       " << model.num_points() << "\n";
  if (model.descriptors.empty()) {
    s << "descriptors  none\n";
  } else {
    s << "descriptors  " << model.descriptors.rows << " x " << model.descriptors.cols << " "
      << (model.descriptors.depth() == CV_8U ? "uint8 (binary, " : "float32 (")
      << model.descriptors.cols * model.descriptors.elemSize() << " bytes each)\n";
  }
  s << "features     detector " << text(model.features.detector) << ", descriptor "
    << text(model.features.descriptor) << ", parameters "
    << text(
           model.features.parameters.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace))
    << "\n";
  s << "camera       " << model.camera.width << " x " << model.camera.height << ", f "
    << model.camera.f << ", cx " << model.camera.cx << ", cy " << model.camera.cy << ", baseline "
    << 1000 * model.camera.baseline_m << " mm (rectified)\n";
  s << "views        " << model.views.size() << "  (" << model.observations.size()
    << " stored observations)\n";
  const Eigen::Vector3d size_m = model.bbox_max_in_object - model.bbox_min_in_object;
  s << "bbox         " << 1000 * size_m.x() << " x " << 1000 * size_m.y() << " x "
    << 1000 * size_m.z() << " mm  (min " << MmText(model.bbox_min_in_object) << ", max "
    << MmText(model.bbox_max_in_object) << "; lone points left out, down to z = 0)\n";
  if (model.num_points() > 0) {
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
    for (const Eigen::Vector3f& p : model.points_in_object) {
      lo = lo.cwiseMin(p.cast<double>());
      hi = hi.cwiseMax(p.cast<double>());
    }
    s << "point extent " << 1000 * (hi - lo).x() << " x " << 1000 * (hi - lo).y() << " x "
      << 1000 * (hi - lo).z() << " mm  (all " << model.num_points() << " points)\n";
  }
  s << "grasps       " << model.grasps.size() << "\n";
  for (const Grasp& g : model.grasps) {
    s << "  " << text(g.name) << ": position " << MmText(g.position_in_object) << ", approach "
      << AxisText(g.approach_in_object) << ", closing " << AxisText(g.closing_in_object)
      << ", opening " << 1000 * g.opening_width_m << " mm, approach distance "
      << 1000 * g.approach_distance_m << " mm, quality ";
    if (g.quality < 0) {
      s << "not scored\n";
    } else {
      s << std::setprecision(2) << g.quality << std::setprecision(1) << "\n";
    }
  }
  if (model.statistics.contains("quality")) {
    std::istringstream lines(QualityText(model.statistics["quality"]));
    for (std::string line; std::getline(lines, line);) s << text(line) << "\n";
  } else {
    s << "quality      not assessed (built before the quality report)\n";
  }
  // The build's statistics, one "key: value" line each (nested objects indented), not one line
  // of JSON.
  s << "statistics   " << (model.statistics.empty() ? "none" : "") << "\n";
  std::function<void(const nlohmann::json&, const std::string&)> print =
      [&](const nlohmann::json& j, const std::string& indent) {
        for (auto it = j.begin(); it != j.end(); ++it) {
          if (it.value().is_object() && !it.value().empty()) {
            s << indent << text(it.key()) << ":\n";
            print(it.value(), indent + "  ");
          } else {
            s << indent << text(it.key()) << ": "
              << text(it.value().dump(-1, ' ', false, nlohmann::json::error_handler_t::replace))
              << "\n";
          }
        }
      };
  if (model.statistics.is_object()) print(model.statistics, "  ");
  s << "provenance   aerograsp " << (model.tool_version.empty() ? "?" : text(model.tool_version))
    << ", capture " << (model.capture_path.empty() ? "?" : text(model.capture_path)) << ", created "
    << (model.created_utc.empty() ? "?" : text(model.created_utc)) << "\n";
  context.Print(s.str());
  context.EmitJson(summary);
  return 0;
}

}  // namespace

void RegisterInfoCommand(CLI::App& app, RunFunction* run) {
  auto path = std::make_shared<std::string>();
  CLI::App* sub = app.add_subcommand(
      "info", "Summarise a model file: points, descriptors, features, views, grasps, provenance");
  sub->add_option("MODEL", *path, "Model file (.agm)")->required()->type_name("FILE");
  sub->fallthrough();  // `aerograsp info MODEL --json` as well as `aerograsp --json info MODEL`.
  sub->callback(
      [path, run] { *run = [path](CommandContext& context) { return RunInfo(*path, context); }; });
}

}  // namespace aerograsp
