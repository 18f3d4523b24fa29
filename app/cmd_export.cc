// `aerograsp export MODEL --ply FILE --json FILE --colmap DIR --colmap-workspace DIR`: a model's
// points as binary PLY (MeshLab, CloudCompare), everything as JSON, its modeling frames as a COLMAP
// text model, or a whole COLMAP workspace (database, rectified images, sparse model) for the GUI.
#include <filesystem>
#include <memory>

#include "app/command.h"
#include "io/atomic_file.h"
#include "io/error.h"
#include "io/model_export.h"
#include "io/model_io.h"
#include "io/output_guard.h"
#include "modeling/colmap_backend.h"

namespace aerograsp {
namespace {

struct ExportCommand {
  std::string model_path;
  std::string ply_path;
  std::string json_path;
  std::string colmap_dir;
  std::string colmap_workspace;
};

uintmax_t SizeOf(const std::filesystem::path& path) {
  std::error_code ec;
  const uintmax_t size = std::filesystem::file_size(path, ec);
  return ec ? 0 : size;
}

// The model is read, every other path is written: none may be the model or another output.
OutputGuard ExportGuard(const ExportCommand& cmd) {
  OutputGuard guard;
  guard.AddInput(cmd.model_path, "MODEL");
  guard.AddOutput(cmd.ply_path, "--ply");
  guard.AddOutput(cmd.json_path, "--json");
  if (!cmd.colmap_dir.empty()) {
    const std::filesystem::path dir(cmd.colmap_dir);
    guard.AddOutput(cmd.colmap_dir, "--colmap");
    for (const char* name : {"cameras.txt", "images.txt", "points3D.txt"}) {
      guard.AddOutput((dir / name).string(), "--colmap");
    }
  }
  if (!cmd.colmap_workspace.empty()) {
    const std::filesystem::path ws(cmd.colmap_workspace);
    guard.AddOutput(cmd.colmap_workspace, "--colmap-workspace");
    guard.AddOutput((ws / "database.db").string(), "--colmap-workspace");
  }
  return guard;
}

int RunExport(const ExportCommand& cmd, CommandContext& context) {
  Progress* progress = context.progress();
  BeginStage(progress, "reading model", 0);
  const Model model = ReadModel(cmd.model_path);
  if (!cmd.colmap_workspace.empty()) {
    // The workspace re-reads the model's capture: it must not be written into that capture.
    OutputGuard guard = ExportGuard(cmd);
    guard.AddInput(model.capture_path, "the model's capture");
    guard.Check();
  }
  nlohmann::json outputs = nlohmann::json::array();
  std::string text;
  // The workspace (a folder of images and a database, written in place) comes first: it is the
  // output most likely to fail (it re-reads the capture), and nothing else is written then.
  if (!cmd.colmap_workspace.empty()) {
    nlohmann::json ws = ExportColmapWorkspace(model, cmd.colmap_workspace, "", progress);
    const std::string dir = cmd.colmap_workspace;
    text += "wrote " + dir + "/{database.db,images/,sparse/0/}  (COLMAP workspace: " +
            std::to_string(ws["images"].get<size_t>()) + " rectified images, " +
            std::to_string(ws["points"].get<size_t>()) + " points)\n  open it with: colmap gui " +
            "--database_path " + dir + "/database.db --image_path " + dir + "/images " +
            "--import_path " + dir + "/sparse/0\n";
    ws["format"] = "colmap-workspace";
    outputs.push_back(ws);
  }
  // The file outputs are one transaction: all are written to temporary files, then renamed, so
  // a failure (a full disk) leaves every old output as it was.
  OutputTransaction transaction;
  if (!cmd.ply_path.empty()) {
    BeginStage(progress, "writing PLY", 0);
    ExportModelPly(model, cmd.ply_path);
    outputs.push_back({{"format", "ply"}, {"path", cmd.ply_path}, {"points", model.num_points()}});
    text += "wrote " + cmd.ply_path + "  (binary PLY, " + std::to_string(model.num_points()) +
            " points with colours)\n";
  }
  if (!cmd.json_path.empty()) {
    BeginStage(progress, "writing JSON", 0);
    ExportModelJson(model, cmd.json_path);
    outputs.push_back({{"format", "json"}, {"path", cmd.json_path}});
    text += "wrote " + cmd.json_path + "  (JSON, descriptors base64)\n";
  }
  if (!cmd.colmap_dir.empty()) {
    BeginStage(progress, "writing COLMAP model", 0);
    ExportModelColmap(model, cmd.colmap_dir);
    outputs.push_back({{"format", "colmap"},
                       {"path", cmd.colmap_dir},
                       {"cameras", 2},
                       {"images", 2 * model.views.size()},
                       {"points", model.num_points()},
                       {"observations", model.observations.size()}});
    text += "wrote " + cmd.colmap_dir + "/{cameras,images,points3D}.txt  (COLMAP text model: " +
            std::to_string(2 * model.views.size()) + " images of the original cameras, " +
            std::to_string(model.num_points()) + " points, " +
            std::to_string(model.observations.size()) + " observations)\n";
  }
  transaction.Commit();
  for (nlohmann::json& o : outputs) {  // Sizes of the files now in place.
    const std::string format = o.value("format", ""), path = o.value("path", "");
    if (format == "ply" || format == "json") o["bytes"] = SizeOf(path);
    if (format == "colmap") {
      const std::filesystem::path dir(path);
      o["bytes"] =
          SizeOf(dir / "cameras.txt") + SizeOf(dir / "images.txt") + SizeOf(dir / "points3D.txt");
    }
  }
  context.Print(text);
  context.EmitJson({{"model", cmd.model_path}, {"name", model.name}, {"outputs", outputs}});
  return 0;
}

}  // namespace

void RegisterExportCommand(CLI::App& app, RunFunction* run) {
  auto cmd = std::make_shared<ExportCommand>();
  CLI::App* sub = app.add_subcommand(
      "export", "Export a model as binary PLY, JSON or a COLMAP text model of its modeling frames");
  sub->add_option("MODEL", cmd->model_path, "Model file (.agm)")->required()->type_name("FILE");
  sub->add_option("--ply", cmd->ply_path, "Write the points with colours as binary PLY")
      ->type_name("FILE");
  sub->add_option("--json", cmd->json_path,
                  "Write everything as JSON, descriptors base64 (the global --json summary flag "
                  "goes before 'export')")
      ->type_name("FILE");
  sub->add_option("--colmap", cmd->colmap_dir,
                  "Write cameras.txt, images.txt, points3D.txt (original cameras) into this folder")
      ->type_name("DIR");
  sub->add_option("--colmap-workspace", cmd->colmap_workspace,
                  "Write a COLMAP workspace (database.db, rectified images/, sparse/0) into this "
                  "folder for `colmap gui`; re-reads the model's capture")
      ->type_name("DIR");
  sub->callback([cmd, run] {
    if (cmd->ply_path.empty() && cmd->json_path.empty() && cmd->colmap_dir.empty() &&
        cmd->colmap_workspace.empty()) {
      throw CLI::ValidationError(
          "export", "give at least one of --ply, --json, --colmap, --colmap-workspace");
    }
    ExportGuard(*cmd).Check();
    *run = [cmd](CommandContext& context) { return RunExport(*cmd, context); };
  });
}

}  // namespace aerograsp
