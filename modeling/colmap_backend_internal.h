// Internal to the COLMAP backend (modeling/colmap_backend.h), not installed: the pieces its
// translation units share.
//
//   colmap_workspace.cc  the workspace: folders, rectified images, database, initial text model,
//                        rig configuration, and `aerograsp export --colmap-workspace`
//   colmap_run.cc        the colmap program: resolving it, running one step with its log, and the
//                        steps of the two modes (triangulate, mapper)
//   colmap_import.cc     COLMAP's result (or an imported model) mapped back into our problem
//   colmap_backend.cc    the options and AdjustWithColmap, which strings the three together
//
// Every COLMAP file goes through io/colmap_io.h (text and binary models, the rig configuration)
// or modeling/colmap_database.h (the database).
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "io/colmap_io.h"
#include "modeling/colmap_backend.h"

namespace aerograsp {
namespace colmap_internal {

namespace fs = std::filesystem;

// COLMAP's pixel convention puts the top-left pixel centre at (0.5, 0.5), OpenCV's at (0, 0).
constexpr double kColmapPixelShift = 0.5;

// ---------------------------------------------------------------------------------------------
// The workspace (colmap_workspace.cc).

// A workspace folder: the one asked for, or a fresh temporary one.
struct Workspace {
  fs::path root;
  bool temporary = false;
  fs::path database() const { return root / "database.db"; }
  fs::path images() const { return root / "images"; }
  fs::path sparse(const std::string& name) const { return root / "sparse" / name; }
  fs::path log(const std::string& step) const { return root / "logs" / (step + ".log"); }
};
// Creates root, logs/, sparse/ and images/ (a temporary root under TMPDIR when `requested` is
// empty). Throws Error naming the folder it cannot create.
Workspace MakeWorkspace(const std::string& requested);
// Images are only worth their time in a workspace that is kept.
bool WritesImages(const ColmapOptions& options, const Workspace& ws);
// A fresh (emptied) output folder for one COLMAP step.
fs::path FreshDir(const fs::path& dir);

// Cameras 1 (left) and 2 (right) of the rectified images: PINHOLE f f cx cy in COLMAP's pixel
// convention. The database and every text model of a workspace take them from here.
std::map<uint32_t, ColmapCamera> RectifiedCameras(int width, int height, double f, double cx,
                                                  double cy);

// Where each frame's images are in the workspace: ids 2u+1 (left) and 2u+2 (right) for the u-th
// frame that has observations.
struct ImageLayout {
  std::vector<uint32_t> left_id, right_id;  // Per frame, 0 = not in the workspace.
  std::vector<std::string> left_name, right_name;
  std::map<uint32_t, std::pair<int, int>> frame_camera;  // Image id -> (frame, camera).
};
ImageLayout MakeLayout(const std::vector<FrameFeatures>& frames, const std::vector<char>& used);

// The rectified images (when WritesImages) and the database: cameras, images, keypoints (each
// frame's stable features) and, as verified matches, every pair of each track's observations.
void WriteWorkspaceInputs(const Capture& capture, const RectifiedStereo& rect,
                          const std::vector<FrameFeatures>& frames,
                          const std::vector<Track>& tracks, const std::vector<int>& frame_indices,
                          const ImageLayout& layout, const BundleProblem& problem,
                          const ColmapOptions& options, const Workspace& ws, Progress* progress);
// A text model of the workspace's images with our initial poses and no points.
void WriteInitialModel(const RectifiedStereo& rect, const ImageLayout& layout,
                       const BundleProblem& problem, const fs::path& dir);
// rig_bundle_adjuster's configuration: camera 2 (right) = camera 1 (left) moved by the baseline.
void WriteRigConfig(const fs::path& path, double baseline);

// ---------------------------------------------------------------------------------------------
// The colmap program (colmap_run.cc).

// The last `max_lines` non-blank lines of a file, each on its own "\n  | " line (for messages).
std::string TailOfFile(const std::string& path, size_t max_lines);
// The iteration count of the last adjustment report in a COLMAP log ("   Iterations : 21").
int LastIterations(const std::string& path);

// Runs the steps of one workspace, each logged to logs/LOG_NAME.log and recorded in `steps`
// ({step, seconds, log}) for the report.
class ColmapSteps {
 public:
  ColmapSteps(std::string program, const Workspace& ws, Progress* progress)
      : program_(std::move(program)), ws_(ws), progress_(progress) {}
  // Runs `colmap command args...`; `output` (when given) must then hold a binary model.
  void Run(const std::string& command, const std::vector<std::string>& args,
           const std::string& log_name, const fs::path& output = fs::path());
  void Record(nlohmann::json step) { steps_.push_back(std::move(step)); }
  const nlohmann::json& steps() const { return steps_; }
  const std::string& program() const { return program_; }
  const Workspace& workspace() const { return ws_; }

 private:
  std::string program_;
  const Workspace& ws_;
  Progress* progress_;
  nlohmann::json steps_ = nlohmann::json::array();
};

// Where a mode's steps left their model, and how it maps into our world:
// point_ours = world_from_colmap * (scale * point_colmap).
struct ColmapOutcome {
  fs::path model_dir;
  double scale = 1.0;
  Rigid3 world_from_colmap = Rigid3::Identity();
  nlohmann::json scale_report;  // mapper: the SVD fit that gave `scale`.
};

// Observation index of (frame, track, camera) in the problem.
using ObservationIndex = std::map<std::tuple<int, int, int>, size_t>;
ObservationIndex IndexObservations(const BundleProblem& problem);

// The problem's frames and tracks as the modes need them.
struct ColmapInputs {
  const std::vector<FrameFeatures>& frames;
  const std::vector<Track>& tracks;
  const RectifiedStereo& rect;
  const ImageLayout& layout;
  const ObservationIndex& obs_index;
  const std::vector<char>& used;  // Per frame: has observations.
  int used_frames;
};

// triangulate: point_triangulator from our initial poses, then (rig_)bundle_adjuster.
ColmapOutcome RunTriangulateMode(const ColmapInputs& in, const BundleProblem& problem,
                                 const ColmapOptions& options, ColmapSteps* steps);
// mapper: COLMAP's incremental mapper, aligned to the first registered frame, made metric by the
// SVD fit to the stereo points, then optionally rig_bundle_adjuster.
ColmapOutcome RunMapperMode(const ColmapInputs& in, const BundleProblem& problem,
                            const ColmapOptions& options, ColmapSteps* steps);

// ---------------------------------------------------------------------------------------------
// Results into the problem (colmap_import.cc).

struct Mapping {
  int frames_registered = 0;
  int tracks_with_point = 0;
  std::vector<int> unregistered;
};
// Poses of the registered frames' left images, for each track the COLMAP point holding most of
// its observations, and each observation active only when COLMAP kept it in that point.
Mapping ApplyReconstruction(const ColmapReconstruction& rec, const ImageLayout& layout,
                            const std::vector<Track>& tracks, const ObservationIndex& obs_index,
                            const std::vector<char>& used, double scale,
                            const Rigid3& world_from_colmap, BundleProblem* problem);
// Throws Error (beginning with `what`) when too few frames were registered or tracks kept.
void CheckRegistered(const Mapping& m, int used_frames, const ColmapOptions& options,
                     const std::string& what);
// Stereo points of frame k for every track with an active left observation there.
std::vector<std::vector<std::pair<int, Eigen::Vector3d>>> StereoPointsOfActive(
    const BundleProblem& problem, const std::vector<FrameFeatures>& frames,
    const std::vector<Track>& tracks);
// Deactivates observations farther than `max_px` from the adjusted result; returns how many.
int RemoveOutliers(BundleProblem* problem, double max_px);

// AdjustWithColmap with options.import_path: no COLMAP step runs (see colmap_backend.h).
BundleReport ImportColmapModel(const std::vector<FrameFeatures>& frames,
                               const std::vector<Track>& tracks, const RectifiedStereo& rect,
                               const ColmapOptions& options, const BundleOptions& ba_options,
                               BundleProblem* problem, nlohmann::json* report, Progress* progress);

}  // namespace colmap_internal
}  // namespace aerograsp
