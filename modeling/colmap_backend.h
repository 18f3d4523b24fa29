// The COLMAP backend: triangulation and bundle adjustment by the `colmap` program.
//
// Debian ships COLMAP 3.8 as a program without libraries, so aerograsp drives it headless through
// its documented file formats (modeling/colmap_database.h, io/colmap_io.h). Our own steps
// 1-4 (rectification, stereo-filtered features, verified pairs, Algorithm 1 tracks) are written
// as a COLMAP workspace:
//
//   WORKSPACE/database.db        cameras 1 (left) and 2 (right): PINHOLE with the rectified
//                                intrinsics, prior_focal_length 1; images left/NAME.png and
//                                right/NAME.png; keypoints = each frame's stable features in the
//                                same order (keypoint index = stable-feature index, x + 0.5);
//                                matches and two-view geometries = our tracks (every pair of a
//                                track's observations, left and right images, and each frame's
//                                own stereo pairs), relative poses from our initial poses
//   WORKSPACE/images/{left,right}/NAME.png   the rectified images (colmap.write_images)
//   WORKSPACE/sparse/input/      mode triangulate: a text model with our initial (metric) poses
//   WORKSPACE/sparse/...         COLMAP's outputs, one folder per step
//   WORKSPACE/rig.json           the stereo rig for rig_bundle_adjuster
//   WORKSPACE/logs/STEP.log      each COLMAP step's complete output
//
// Two ways to triangulate and adjust (colmap.mode):
//   triangulate  `point_triangulator` with our initial poses (intrinsics fixed), then
//                `rig_bundle_adjuster` with the rig fixed at the calibrated baseline (colmap.rig,
//                metric by construction) or `bundle_adjuster` (left and right images adjusted as
//                independent cameras).
//   mapper       COLMAP's incremental `mapper` from our matches alone (intrinsics fixed), aligned
//                to our first registered frame and made metric with the paper's SVD fit
//                (FitScaleToStereo), then optionally `rig_bundle_adjuster` with the rig's
//                baseline in the reconstruction's scale.
// The default is triangulate + rig, chosen by measurement (scripts/bench_colmap.sh, 48-frame
// 1280x720 rendered orbit): trajectory RMS 1.53 mm, scale error 0.15 %, surface median 0.42 mm in
// 1.1 s of COLMAP, against mapper + rig 1.49 mm / 0.14 % / 0.41 mm in 4.3 s; without the rig,
// bundle_adjuster lets the scale and the right cameras drift (2.5 mm, and 93 mm on a 960x540
// orbit) and mapper + SVD scale alone is twice as far off (3.1 mm, 0.43 %).
//
// The result is mapped back into the BundleProblem so the rest of the pipeline is unchanged:
// poses of the frames' left images, for each of our tracks the COLMAP point holding most of its
// observations, and each observation active only when COLMAP kept it in that point and its
// reprojection error is below colmap.max_reproj_px. Frames COLMAP did not register are listed in
// the report ("unregistered_frames") and their observations deactivated.
//
// Errors: a missing program, a COLMAP step that fails (the message names the step, its exit
// status, its log and the log's last lines), too few registered frames or triangulated tracks
// throw Error; no model is written then. A temporary workspace is removed after a successful run
// and kept after a failure (its path is in the message).
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "io/capture.h"
#include "io/model.h"
#include "io/rectify.h"
#include "modeling/bundle_adjustment.h"
#include "modeling/tracks.h"

namespace aerograsp {

class OptionRegistry;
class Progress;

// kTriangulate ("triangulate"): our poses + point_triangulator + (rig_)bundle_adjuster. kMapper
// ("mapper"): COLMAP's incremental mapper from our matches.
enum class ColmapMode { kTriangulate, kMapper };
inline const std::vector<std::string>& ChoiceNames(ColmapMode) {
  static const std::vector<std::string> names{"triangulate", "mapper"};
  return names;
}

struct ColmapOptions {
  // The colmap program (a name on PATH or a path).
  std::string program = "colmap";
  // Workspace folder to keep (empty = a temporary folder, removed afterwards).
  std::string workspace;
  ColmapMode mode = ColmapMode::kTriangulate;
  // Final adjustment with rig_bundle_adjuster and the calibrated rig held fixed (else
  // bundle_adjuster in triangulate mode, nothing more in mapper mode).
  bool rig = true;
  // Write the rectified images into a kept workspace (colours, the GUI); a temporary workspace
  // never gets them.
  bool write_images = true;
  // Fewest frames COLMAP must register, as a fraction of the frames with tracks.
  double min_registered_ratio = 0.8;
  // Observations farther than this from COLMAP's result are deactivated, px.
  double max_reproj_px = 2.0;
  // mapper: fewest 2D-3D inliers to register an image (COLMAP's default of 30 is made for SIFT's
  // thousands of features; our stable stereo features are a few hundred per frame).
  int min_pose_inliers = 15;
  // An existing COLMAP sparse model (cameras/images/points3D .txt or .bin) of the capture's left
  // images: its poses replace our chained ones (build --from-colmap); nothing is run.
  std::string import_path;

  bool Check(std::string* error) const;
  void Register(OptionRegistry* registry);
};

// Replaces AdjustBundle when `build.backend` is colmap. `frame_indices[f]` is the capture frame
// of problem frame f. Fills `report` with COLMAP's steps and times. Throws Error (naming the
// COLMAP step and its log) when the program is missing, fails, or registers too few images.
//
// With `options.import_path` set, no COLMAP step runs: the imported model's left-image poses
// (any camera model, unrectified, arbitrary scale and world frame; images matched to frames by
// file name without extension) are rotated into the rectified cameras, our tracks are
// triangulated from them, the paper's SVD fit to the stereo points makes them metric, and our
// stereo bundle adjustment (rig fixed, `import_ba`) refines the result.
BundleReport AdjustWithColmap(const Capture& capture, const RectifiedStereo& rectified,
                              const std::vector<FrameFeatures>& frames,
                              const std::vector<Track>& tracks,
                              const std::vector<int>& frame_indices, const ColmapOptions& options,
                              BundleProblem* problem, nlohmann::json* report, Progress* progress,
                              const BundleOptions& import_ba = BundleOptions());

// The colmap program resolved to a path (a name is looked up on PATH). Throws Error naming the
// option when it does not exist or is not executable.
std::string ResolveColmapProgram(const std::string& program);

// Runs `program command args...` with its output (stdout and stderr) in `log_path`, announcing
// the step through Progress and returning its wall time, s. Throws Error naming the step, the
// exit status and the log's last lines when it fails; CancelledError (after stopping it) on
// cancel.
double RunColmapCommand(const std::string& program, const std::string& command,
                        const std::vector<std::string>& args, const std::string& log_path,
                        Progress* progress);

// `aerograsp export MODEL --colmap-workspace DIR`: a COLMAP workspace of the modeling run that
// `colmap gui --database_path DIR/database.db --image_path DIR/images --import_path DIR/sparse/0`
// opens: the rectified images (the model's capture is re-read from `model.capture_path`, or from
// `capture_path` when given, and rectified with the model's calibration), a database with the
// rectified PINHOLE cameras, keypoints = the model's observations per image, matches and two-view
// geometries between images sharing points, and sparse/0 = the model as a text model in the
// object frame (POINT3D_ID = point index + 1). Throws Error when the model has no views,
// observations or calibration, or the capture cannot be read or does not fit the model.
// Returns a summary (counts, paths).
nlohmann::json ExportColmapWorkspace(const Model& model, const std::string& dir,
                                     const std::string& capture_path = "",
                                     Progress* progress = nullptr);

}  // namespace aerograsp
