#include "modeling/colmap_backend.h"

#include <algorithm>
#include <filesystem>

#include "io/error.h"
#include "io/options.h"
#include "io/progress.h"
#include "modeling/colmap_backend_internal.h"

namespace aerograsp {
namespace fs = std::filesystem;

bool ColmapOptions::Check(std::string* error) const {
  if (!CheckRegistered(*this, error)) return false;
  if (program.empty()) {
    if (error) *error = "colmap.program must not be empty";
    return false;
  }
  return true;
}

void ColmapOptions::Register(OptionRegistry* r) {
  r->Add("colmap.program", &program, "The colmap program (name on PATH or path)");
  r->Add("colmap.workspace", &workspace, "COLMAP workspace to keep (empty = temporary)");
  r->AddChoice("colmap.mode", &mode,
               "triangulate: our poses + point_triangulator; mapper: COLMAP's incremental mapper");
  r->Add("colmap.rig", &rig, "Final rig_bundle_adjuster with the calibrated stereo rig held fixed");
  r->Add("colmap.write_images", &write_images,
         "Write the rectified images into the workspace (point colours, GUI)");
  r->Add("colmap.min_registered_ratio", &min_registered_ratio,
         "Fewest frames COLMAP must register, fraction of the frames with tracks")
      .Range(0.01, 1);
  r->Add("colmap.max_reproj_px", &max_reproj_px,
         "Observations farther than this from COLMAP's result are dropped, px")
      .Range(0.1, 100);
  r->Add("colmap.min_pose_inliers", &min_pose_inliers,
         "mapper: fewest 2D-3D inliers to register an image (twice that for the initial pair)")
      .Range(6, 10000);
  r->Add("colmap.import_path", &import_path,
         "Existing COLMAP sparse model of the left images to take the poses from (no COLMAP run)");
}

BundleReport AdjustWithColmap(const Capture& capture, const RectifiedStereo& rect,
                              const std::vector<FrameFeatures>& frames,
                              const std::vector<Track>& tracks,
                              const std::vector<int>& frame_indices, const ColmapOptions& options,
                              BundleProblem* problem, nlohmann::json* report, Progress* progress,
                              const BundleOptions& import_ba) {
  using namespace colmap_internal;  // NOLINT(build/namespaces): the backend's own pieces.
  std::string error;
  if (!options.Check(&error)) throw Error(error);
  if (frame_indices.size() != frames.size() ||
      problem->left_rect_from_world.size() != frames.size()) {
    throw Error("COLMAP backend: frames, frame indices and poses differ in number");
  }
  *report = nlohmann::json::object();
  BundleReport result;
  result.rms_before_px = problem->RmsError();
  if (!options.import_path.empty()) {
    return ImportColmapModel(frames, tracks, rect, options, import_ba, problem, report, progress);
  }
  const std::string program = ResolveColmapProgram(options.program);
  const Workspace ws = MakeWorkspace(options.workspace);
  try {
    Stopwatch clock;
    std::vector<char> used(frames.size(), 0);
    for (const auto& o : problem->observations) used[static_cast<size_t>(o.frame)] = 1;
    const int used_frames = static_cast<int>(std::count(used.begin(), used.end(), 1));
    const ImageLayout layout = MakeLayout(frames, used);
    const ObservationIndex obs_index = IndexObservations(*problem);
    WriteWorkspaceInputs(capture, rect, frames, tracks, frame_indices, layout, *problem, options,
                         ws, progress);
    ColmapSteps steps(program, ws, progress);
    steps.Record({{"step", "workspace"}, {"seconds", clock.ElapsedSeconds()}});
    const ColmapInputs in{frames, tracks, rect, layout, obs_index, used, used_frames};
    const ColmapOutcome out = options.mode == ColmapMode::kTriangulate
                                  ? RunTriangulateMode(in, *problem, options, &steps)
                                  : RunMapperMode(in, *problem, options, &steps);
    BeginStage(progress, "colmap: reading the result", 0);
    const ColmapReconstruction rec = ReadColmapModelBinary(out.model_dir.string());
    const Mapping m = ApplyReconstruction(rec, layout, tracks, obs_index, used, out.scale,
                                          out.world_from_colmap, problem);
    CheckRegistered(m, used_frames, options, "COLMAP " + ChoiceName(options.mode));
    // The stereo check of the result's scale: the SVD fit should give 1.
    const StereoScaleFit check =
        FitScaleToStereo(*problem, StereoPointsOfActive(*problem, frames, tracks));
    result.removed_observations = RemoveOutliers(problem, options.max_reproj_px);
    for (const auto& o : problem->observations) result.num_observations += o.active ? 1 : 0;
    result.rms_after_px = problem->RmsError();
    result.iterations = LastIterations(steps.steps().back().value("log", std::string()));
    result.termination = "COLMAP " + ChoiceName(options.mode) + (options.rig ? " + rig" : "") +
                         ": " + std::to_string(m.frames_registered) + " of " +
                         std::to_string(used_frames) + " frames, " +
                         std::to_string(rec.points.size()) + " points";
    (*report)["mode"] = ChoiceName(options.mode);
    (*report)["rig"] = options.rig;
    (*report)["program"] = program;
    (*report)["workspace"] = ws.temporary ? "" : ws.root.string();
    (*report)["steps"] = steps.steps();
    (*report)["images"] = 2 * used_frames;
    (*report)["frames_registered"] = m.frames_registered;
    (*report)["unregistered_frames"] = m.unregistered;
    (*report)["colmap_points"] = rec.points.size();
    (*report)["tracks_with_point"] = m.tracks_with_point;
    (*report)["scale_to_metric"] = out.scale;
    if (!out.scale_report.is_null()) (*report)["mapper_scale"] = out.scale_report;
    (*report)["stereo_check_scale"] = check.scale;
    (*report)["seconds"] = clock.ElapsedSeconds();
  } catch (const CancelledError&) {
    if (ws.temporary) {  // A cancel leaves nothing behind.
      std::error_code ec;
      fs::remove_all(ws.root, ec);
    }
    throw;
  } catch (const Error& e) {
    if (ws.temporary) {
      throw Error(std::string(e.what()) +
                  "\n(COLMAP workspace kept for inspection: " + ws.root.string() + ")");
    }
    throw;
  }
  if (ws.temporary) {
    std::error_code ec;
    fs::remove_all(ws.root, ec);
  }
  return result;
}

}  // namespace aerograsp
