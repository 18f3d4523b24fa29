// Test support (not installed, not linked into any program): rendered captures with ground
// truth, and the accuracy of a built model against that truth.
#pragma once

#include <memory>
#include <string>

#include "io/capture.h"
#include "modeling/build.h"
#include "modeling/synth/synth.h"

namespace aerograsp {

// A capture rendered into the test temp dir, with the renderer that knows its truth.
struct RenderedCapture {
  std::string dir;
  std::unique_ptr<SynthRenderer> renderer;
  std::unique_ptr<Capture> capture;
};

// Renders `options` into TempDir()/`name` (replacing what is there) and opens it.
std::unique_ptr<RenderedCapture> RenderCapture(const SynthOptions& options,
                                               const std::string& name);

struct BuildAccuracy {
  double trajectory_rms_m = 0;  // Camera centres after a rigid fit to the truth.
  double scale_error = 0;       // |s - 1| of a similarity fit of the camera centres.
  double median_surface_m = 0;  // Model points' distance to the true object surface.
  double max_surface_m = 0;
  int points_over_2mm = 0;
  int points_over_3mm = 0;
  // Share of points whose distance to the true surface is within 2 and 3 of their own largest
  // standard deviations (Model::point_sigma_m); the distance is the error's normal part only.
  double points_within_2_sigma = 0;
  double points_within_3_sigma = 0;
  double median_sigma_m = 0;
  double frame_translation_m = 0;  // Object frame vs the true one (up to a half turn about z).
  double frame_rotation_deg = 0;
};

// Compares a build of `rendered` with its truth and prints one line starting with `label`.
BuildAccuracy MeasureBuild(const RenderedCapture& rendered, const BuildResult& result,
                           const std::string& label);

}  // namespace aerograsp
