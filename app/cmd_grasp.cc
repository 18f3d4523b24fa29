// `aerograsp grasp suggest|add|list|remove MODEL ...`: a model's grasps, headless (batch work).
#include <cmath>
#include <iomanip>
#include <memory>
#include <sstream>

#include "app/cli_options.h"
#include "app/command.h"
#include "io/error.h"
#include "io/model_io.h"
#include "io/output_guard.h"
#include "io/text.h"
#include "io/units.h"
#include "modeling/grasp/grasp.h"

namespace aerograsp {
namespace {

// "x,y,z" -> vector; throws CLI::ValidationError naming the flag.
Eigen::VectorXd ParseNumbers(const std::string& text, const std::string& flag, int count_a,
                             int count_b = -1) {
  std::vector<double> values;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ',')) {
    try {
      size_t used = 0;
      const double v = std::stod(item, &used);
      while (used < item.size() && std::isspace(static_cast<unsigned char>(item[used]))) ++used;
      if (used != item.size() || !std::isfinite(v)) throw std::invalid_argument(item);
      values.push_back(v);
    } catch (const std::exception&) {
      throw CLI::ValidationError(flag, "'" + item + "' is not a number in '" + text + "'");
    }
  }
  const int n = static_cast<int>(values.size());
  if (n != count_a && n != count_b) {
    std::string want = std::to_string(count_a);
    if (count_b > 0) want += " or " + std::to_string(count_b);
    throw CLI::ValidationError(flag, "expected " + want + " comma-separated numbers, got " +
                                         std::to_string(n) + " in '" + text + "'");
  }
  return Eigen::Map<Eigen::VectorXd>(values.data(), n);
}

// Refuses a grasp name that the model could not store (io/text.h), before it reaches a message.
void CheckGraspName(const std::string& name) {
  const std::string problem = TextProblem(name, Model::kMaxNameBytes);
  if (!problem.empty()) {
    throw CLI::ValidationError("--name", "'" + ForMessage(name) + "' " + problem);
  }
}

std::string Vec(const Eigen::Vector3d& v, double scale, int precision) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(precision) << "(" << scale * v.x() << ", " << scale * v.y()
    << ", " << scale * v.z() << ")";
  return s.str();
}

nlohmann::json GraspJson(const Grasp& g) {
  const Eigen::Vector3d& p = g.position_in_object;
  const Eigen::Vector3d& a = g.approach_in_object;
  const Eigen::Vector3d& c = g.closing_in_object;
  return {{"name", g.name},
          {"position_m", {p.x(), p.y(), p.z()}},
          {"approach", {a.x(), a.y(), a.z()}},
          {"closing", {c.x(), c.y(), c.z()}},
          {"opening_width_m", g.opening_width_m},
          {"approach_distance_m", g.approach_distance_m},
          {"quality", g.quality}};
}

std::string GraspLine(const Grasp& g) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(1) << EscapeControl(g.name) << ": position "
    << Vec(g.position_in_object, 1000, 1) << " mm, approach " << Vec(g.approach_in_object, 1, 3)
    << ", closing " << Vec(g.closing_in_object, 1, 3) << ", opening " << 1000 * g.opening_width_m
    << " mm";
  if (g.quality >= 0) s << std::setprecision(3) << ", quality " << g.quality;
  return s.str();
}

struct SuggestCommand {
  std::string model_path;
  std::string output;
  bool write = false;
  std::string camera_from_object_text;
  GraspSuggestOptions options;
  ArmOptions arm;
  OptionRegistry registry;
  std::unique_ptr<CliOptions> cli;
  bool has_pose = false;
  Eigen::Matrix4d camera_from_object = Eigen::Matrix4d::Identity();
};

int RunSuggest(SuggestCommand& cmd, CommandContext& context) {
  Model model = ReadModel(cmd.model_path);
  const GraspSuggestResult result =
      SuggestGrasps(model, cmd.options, context.progress(),
                    cmd.has_pose ? &cmd.camera_from_object : nullptr, cmd.arm);
  std::ostringstream s;
  s << "\n"
    << result.suggestions.size() << " suggestion(s) for " << EscapeControl(model.name) << " ("
    << model.num_points() << " points, " << result.contact_candidates << " contact candidates, "
    << result.antipodal_pairs << " antipodal pairs; gripper " << std::fixed << std::setprecision(1)
    << 1000 * cmd.options.gripper.max_opening_m << " mm, friction " << std::setprecision(2)
    << cmd.options.friction << ")\n";
  if (result.rejected_plane || result.rejected_reach) {
    s << "rejected     " << result.rejected_plane << " below the support plane, "
      << result.rejected_reach << " out of the arm's reach\n";
  }
  nlohmann::json list = nlohmann::json::array();
  std::vector<std::string> written;
  for (size_t i = 0; i < result.suggestions.size(); ++i) {
    const GraspSuggestion& sug = result.suggestions[i];
    Grasp g = sug.grasp;
    if (cmd.write) {
      g.name = UniqueGraspName(model, g.name);
      AddGrasp(&model, g);
      written.push_back(g.name);
    }
    s << std::setw(2) << i + 1 << ". " << GraspLine(g) << "\n    width " << std::setprecision(1)
      << 1000 * sug.width_m << " mm, cone " << sug.cone_angle_deg << " deg; score friction "
      << std::setprecision(2) << sug.score.friction << ", width " << sug.score.width << ", centre "
      << sug.score.centre << ", approach " << sug.score.approach << "\n";
    nlohmann::json j = GraspJson(g);
    j["width_m"] = sug.width_m;
    j["cone_angle_deg"] = sug.cone_angle_deg;
    j["contacts_m"] = {{sug.contact_a.x(), sug.contact_a.y(), sug.contact_a.z()},
                       {sug.contact_b.x(), sug.contact_b.y(), sug.contact_b.z()}};
    j["score"] = {{"friction", sug.score.friction},
                  {"width", sug.score.width},
                  {"centre", sug.score.centre},
                  {"approach", sug.score.approach},
                  {"total", sug.score.total}};
    if (cmd.has_pose) j["reachable"] = sug.arm.reachable;
    list.push_back(j);
  }
  const std::string out = cmd.output.empty() ? cmd.model_path : cmd.output;
  if (cmd.write) {
    WriteModel(model, out);
    s << "wrote " << written.size() << " grasp(s) to " << out << "\n";
  }
  context.Print(s.str());
  context.EmitJson({{"model", cmd.model_path},
                    {"points", model.num_points()},
                    {"contact_candidates", result.contact_candidates},
                    {"antipodal_pairs", result.antipodal_pairs},
                    {"rejected_plane", result.rejected_plane},
                    {"rejected_reach", result.rejected_reach},
                    {"seconds", result.seconds},
                    {"suggestions", list},
                    {"written", cmd.write ? out : ""}});
  return 0;
}

void RegisterSuggest(CLI::App* grasp, RunFunction* run) {
  auto cmd = std::make_shared<SuggestCommand>();
  cmd->options.Register(&cmd->registry);
  cmd->arm.Register(&cmd->registry);
  CLI::App* sub = grasp->add_subcommand(
      "suggest", "Suggest antipodal grasps for a parallel gripper, ranked by score");
  sub->add_option("MODEL", cmd->model_path, "Model file (.agm)")->required()->type_name("FILE");
  sub->add_flag("--write", cmd->write, "Add the suggestions to the model and save it (atomic)");
  sub->add_option("-o,--output", cmd->output, "With --write: save to this file instead of MODEL");
  sub->add_option("--camera-from-object", cmd->camera_from_object_text,
                  "Keep only grasps the arm reaches with the object at this pose of the camera "
                  "(12 or 16 row-major numbers, m)");
  sub->fallthrough();
  cmd->cli = std::make_unique<CliOptions>(sub, &cmd->registry);
  cmd->cli->AddShortcut(sub, "--gripper-width", "gripper.max_opening_m",
                        "Largest gripper opening: metres or with a unit, 120mm");
  cmd->cli->AddShortcut(sub, "--friction", "grasp.friction", "Friction coefficient mu");
  cmd->cli->AddShortcut(sub, "--top", "grasp.top", "Number of suggestions");
  sub->callback([cmd, sub, run] {
    // With --write the model is saved in place (or to -o) on purpose; it is then an output, so a
    // --write-config onto it is refused like any other collision. Without --write it is an input.
    OutputGuard guard;
    if (cmd->write) {
      guard.AddOutput(cmd->output.empty() ? cmd->model_path : cmd->output, "the saved model");
      if (!cmd->output.empty() && !SamePath(cmd->output, cmd->model_path)) {
        guard.AddInput(cmd->model_path, "MODEL");
      }
    } else {
      guard.AddInput(cmd->model_path, "MODEL");
    }
    cmd->cli->AddPaths(&guard);
    guard.Check();
    cmd->cli->Apply();
    if (!cmd->camera_from_object_text.empty()) {
      const Eigen::VectorXd v =
          ParseNumbers(cmd->camera_from_object_text, "--camera-from-object", 12, 16);
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 4; ++c) cmd->camera_from_object(r, c) = v[4 * r + c];
      }
      cmd->has_pose = true;
    }
    if (!cmd->output.empty() && !cmd->write) {
      throw CLI::ValidationError("--output", "needs --write");
    }
    std::string error;
    if (!cmd->options.Check(&error) || !cmd->arm.Check(&error)) {
      throw CLI::ValidationError(error);
    }
    *run = [cmd](CommandContext& context) { return RunSuggest(*cmd, context); };
  });
}

struct AddCommand {
  std::string model_path;
  std::string output;
  std::string name;
  std::string position, approach, closing;
  std::string width = "0.08";
  std::string approach_distance = "0.1";
  GripperOptions gripper;
  OptionRegistry registry;
  std::unique_ptr<CliOptions> cli;
};

// Refuses a grasp the object and the gripper cannot have: a centre outside the model's bounding
// box grown by 20 mm plus 10 % of its largest side, an opening wider than the gripper's.
void CheckGraspFits(const Model& model, const Grasp& g, const GripperOptions& gripper,
                    const std::string& model_path) {
  if (g.opening_width_m > gripper.max_opening_m) {
    throw UsageError("--width: an opening of " + FormatMm(g.opening_width_m) +
                     " is wider than the gripper's " + FormatMm(gripper.max_opening_m) +
                     " (--gripper.max_opening_m)");
  }
  if (model.num_points() == 0) return;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const Eigen::Vector3f& p : model.points_in_object) {
    lo = lo.cwiseMin(p.cast<double>());
    hi = hi.cwiseMax(p.cast<double>());
  }
  const double margin = 0.02 + 0.1 * (hi - lo).maxCoeff();
  const Eigen::Vector3d& p = g.position_in_object;
  const Eigen::Vector3d outside = (lo - p).cwiseMax(p - hi).cwiseMax(Eigen::Vector3d::Zero());
  if ((outside.array() > margin).any()) {
    char box[256];
    std::snprintf(box, sizeof(box), "x %.1f..%.1f, y %.1f..%.1f, z %.1f..%.1f mm", 1000 * lo.x(),
                  1000 * hi.x(), 1000 * lo.y(), 1000 * hi.y(), 1000 * lo.z(), 1000 * hi.z());
    throw UsageError("--position: " + Vec(p, 1000, 1) + " mm lies " + FormatMm(outside.norm()) +
                     " outside the bounding box of " + model_path + " (" + box + ", margin " +
                     FormatMm(margin) +
                     "); lengths are in metres unless a unit is given, e.g. 0,0,75mm");
  }
}

void RegisterAdd(CLI::App* grasp, RunFunction* run) {
  auto cmd = std::make_shared<AddCommand>();
  cmd->gripper.Register(&cmd->registry);
  CLI::App* sub = grasp->add_subcommand("add", "Add a grasp to a model (atomic save)");
  sub->add_option("MODEL", cmd->model_path, "Model file (.agm)")->required()->type_name("FILE");
  sub->add_option("--name", cmd->name, "Grasp name (unique in the model)")->required();
  sub->add_option("--position", cmd->position,
                  "Centre between the fingertips x,y,z in the object frame: metres or with a "
                  "unit (0,0,75mm); within the model's bounding box plus a margin")
      ->required()
      ->type_name("X,Y,Z");
  sub->add_option("--approach", cmd->approach, "Approach axis ax,ay,az (normalised)")
      ->required()
      ->type_name("AX,AY,AZ");
  sub->add_option("--closing", cmd->closing,
                  "Closing axis cx,cy,cz (normalised; within 2 deg of orthogonal to the approach)")
      ->required()
      ->type_name("CX,CY,CZ");
  sub->add_option("--width", cmd->width,
                  "Gripper opening: metres or with a unit (80mm); at most --gripper.max_opening_m")
      ->capture_default_str()
      ->type_name("LENGTH");
  sub->add_option("--approach-distance", cmd->approach_distance,
                  "Pre-grasp stand-off: metres or with a unit (100mm)")
      ->capture_default_str()
      ->type_name("LENGTH");
  sub->add_option("-o,--output", cmd->output, "Save to this file instead of MODEL")
      ->type_name("FILE");
  sub->fallthrough();
  cmd->cli = std::make_unique<CliOptions>(sub, &cmd->registry);
  sub->callback([cmd, run] {
    cmd->cli->Apply();
    CheckGraspName(cmd->name);
    const std::vector<double> pv = ParseLengthsM(cmd->position, "--position", {3});
    const Eigen::Vector3d p(pv[0], pv[1], pv[2]);
    const Eigen::Vector3d a = ParseNumbers(cmd->approach, "--approach", 3);
    const Eigen::Vector3d c = ParseNumbers(cmd->closing, "--closing", 3);
    const double width = ParseLengthM(cmd->width, "--width");
    const double approach_distance = ParseLengthM(cmd->approach_distance, "--approach-distance");
    if (!(width > 0)) throw UsageError("--width: the opening must be more than 0 m");
    if (!(approach_distance >= 0 && approach_distance <= 2)) {
      throw UsageError("--approach-distance: " + FormatMm(approach_distance) +
                       " is outside 0..2000 mm");
    }
    std::string error;
    if (!cmd->gripper.Check(&error)) throw UsageError(error);
    *run = [cmd, p, a, c, width, approach_distance](CommandContext& context) {
      Model model = ReadModel(cmd->model_path);
      const Grasp g = MakeGrasp(cmd->name, p, a, c, width, approach_distance);
      CheckGraspFits(model, g, cmd->gripper, cmd->model_path);
      AddGrasp(&model, g);
      const std::string out = cmd->output.empty() ? cmd->model_path : cmd->output;
      WriteModel(model, out);
      context.Print("added " + GraspLine(g) + "\nwrote " + out + " (" +
                    std::to_string(model.grasps.size()) + " grasp(s))\n");
      context.EmitJson({{"model", out}, {"added", GraspJson(g)}, {"grasps", model.grasps.size()}});
      return 0;
    };
  });
}

void RegisterList(CLI::App* grasp, RunFunction* run) {
  auto path = std::make_shared<std::string>();
  CLI::App* sub = grasp->add_subcommand("list", "List a model's grasps");
  sub->add_option("MODEL", *path, "Model file (.agm)")->required()->type_name("FILE");
  sub->fallthrough();
  sub->callback([path, run] {
    *run = [path](CommandContext& context) {
      const Model model = ReadModel(*path);
      std::ostringstream s;
      s << model.grasps.size() << " grasp(s) in " << EscapeControl(*path) << "\n";
      nlohmann::json list = nlohmann::json::array();
      for (const Grasp& g : model.grasps) {
        s << "  " << GraspLine(g) << "\n";
        list.push_back(GraspJson(g));
      }
      context.Print(s.str());
      context.EmitJson({{"model", *path}, {"grasps", list}});
      return 0;
    };
  });
}

void RegisterRemove(CLI::App* grasp, RunFunction* run) {
  struct Remove {
    std::string model_path, output;
    std::vector<std::string> names;
  };
  auto cmd = std::make_shared<Remove>();
  CLI::App* sub = grasp->add_subcommand("remove", "Remove grasps by name (atomic save)");
  sub->add_option("MODEL", cmd->model_path, "Model file (.agm)")->required()->type_name("FILE");
  sub->add_option("--name", cmd->names, "Grasp name (repeat for several)")->required();
  sub->add_option("-o,--output", cmd->output, "Save to this file instead of MODEL");
  sub->fallthrough();
  sub->callback([cmd, run] {
    for (const std::string& name : cmd->names) CheckGraspName(name);
    *run = [cmd](CommandContext& context) {
      Model model = ReadModel(cmd->model_path);
      for (const std::string& name : cmd->names) RemoveGrasp(&model, name);
      const std::string out = cmd->output.empty() ? cmd->model_path : cmd->output;
      WriteModel(model, out);
      context.Print("removed " + std::to_string(cmd->names.size()) + " grasp(s); wrote " + out +
                    " (" + std::to_string(model.grasps.size()) + " left)\n");
      context.EmitJson({{"model", out}, {"removed", cmd->names}, {"grasps", model.grasps.size()}});
      return 0;
    };
  });
}

}  // namespace

void RegisterGraspCommand(CLI::App& app, RunFunction* run) {
  CLI::App* grasp = app.add_subcommand(
      "grasp", "A model's grasps: suggest (antipodal, ranked), add, list, remove");
  grasp->require_subcommand(1);
  grasp->fallthrough();
  RegisterSuggest(grasp, run);
  RegisterAdd(grasp, run);
  RegisterList(grasp, run);
  RegisterRemove(grasp, run);
}

}  // namespace aerograsp
