// The COLMAP backend: triangulation and bundle adjustment by the `colmap` program.
//
// Debian ships COLMAP as a program without libraries, so aerograsp drives it through its
// documented file formats: our own steps 1-4 (rectification, stereo-filtered features, verified
// pairs, tracks) are written as a COLMAP workspace (database.db, rectified images, a text model
// with our initial poses), COLMAP triangulates and adjusts, and the result is read back into the
// bundle problem (poses and points) and made metric from the stereo pairs.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "io/capture.h"
#include "io/rectify.h"
#include "modeling/bundle_adjustment.h"
#include "modeling/tracks.h"

namespace aerograsp {

class OptionRegistry;
class Progress;

struct ColmapOptions {
  // The colmap program (a name on PATH or a path).
  std::string program = "colmap";
  // Workspace folder to keep (empty = a temporary folder, removed afterwards).
  std::string workspace;

  bool Check(std::string* error) const;
  void Register(OptionRegistry* registry);
};

// Replaces AdjustBundle when `build.backend` is colmap. `frame_indices[f]` is the capture frame
// of problem frame f. Fills `report` with COLMAP's steps and times. Throws Error (naming the
// COLMAP step and its log) when the program is missing, fails, or registers too few images.
BundleReport AdjustWithColmap(const Capture& capture, const RectifiedStereo& rectified,
                              const std::vector<FrameFeatures>& frames,
                              const std::vector<Track>& tracks,
                              const std::vector<int>& frame_indices, const ColmapOptions& options,
                              BundleProblem* problem, nlohmann::json* report, Progress* progress);

}  // namespace aerograsp
