// `aerograsp build`: a stereo capture in, a metric feature model out (paper §3.1-3.2).
//
// BuildModel runs the stages of modeling/build_stages.h in order: features (on demand),
// keyframes, scene, matching, tracks, adjustment, segmentation, model, quality. Each is timed,
// reported through Progress (cancellable between units of work) and summarised in its part of
// the typed BuildSummary, which the model stores as `statistics`.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "io/capture.h"
#include "io/model.h"
#include "modeling/build_stages.h"
#include "modeling/bundle_adjustment.h"
#include "modeling/colmap_backend.h"
#include "modeling/features/features.h"
#include "modeling/keyframes.h"
#include "modeling/quality.h"
#include "modeling/runtime/stereo_features.h"
#include "modeling/scene_motion.h"
#include "modeling/segmentation.h"
#include "modeling/tracks.h"

namespace aerograsp {

class OptionRegistry;
class Progress;

// Triangulation and bundle adjustment: in-process with Ceres ("ceres") or by the colmap program
// ("colmap").
enum class BuildBackend { kCeres, kColmap };
inline const std::vector<std::string>& ChoiceNames(BuildBackend) {
  static const std::vector<std::string> names{"ceres", "colmap"};
  return names;
}

struct BuildOptions {
  // Use every n-th frame of the capture.
  int frame_step = 1;
  // Fewest stable stereo features (all frames) for an object to be modelled.
  int min_stable_features = 300;
  // Points whose mean reprojection error exceeds this are
  // dropped after the adjustment, px.
  double max_point_error_px = 0.8;
  // Most descriptors kept per model point (views that differ a lot keep more).
  int max_descriptors_per_point = 3;
  // Threads for per-frame work (0 = all cores).
  int num_threads = 0;
  // Keep 2D observations in the model (for exports and quality checks).
  bool keep_observations = true;
  // Object name (default: the capture folder's name).
  std::string name;
  BuildBackend backend = BuildBackend::kCeres;

  FeatureOptions features;
  StereoMatchOptions stereo;
  SceneOptions scene;
  KeyframeOptions keyframes;
  TrackOptions tracks;
  BundleOptions ba;
  SegmentOptions segment;
  ColmapOptions colmap;
  QualityOptions quality;

  bool Check(std::string* error) const;
  // Registers this struct's fields and every stage's ("build.", "features.", "stereo.", ...).
  void Register(OptionRegistry* registry);
};

struct BuildResult {
  Model model;
  BuildSummary summary;  // Per stage: frames, features, pairs, tracks, residuals, scale, times.
  // World = the first frame's rectified left camera; kept for tests and the studio.
  std::vector<Rigid3> left_rect_from_world;
  Rigid3 object_from_world = Rigid3::Identity();
  std::vector<int> frame_indices;  // Capture frame index of each model view.
  BuildQuality quality;            // Also in model.statistics["quality"].
};

// Runs the whole pipeline. Throws Error with a clear message when the capture cannot give a model
// (e.g. "too few stable features: 42; the object needs texture", or a failed quality check:
// "the views barely turn around the object ..."; with quality.allow_partial such a model is
// returned flagged partial instead), CancelledError on cancel.
BuildResult BuildModel(const Capture& capture, const BuildOptions& options, Progress* progress);

}  // namespace aerograsp
