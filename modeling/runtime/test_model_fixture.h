// Test-only: a ground-truth model built from a rendered `model` orbit, so that the detector can
// be tested before (and independently of) the modeling pipeline.
//
// Per frame of each orbit: stereo features of the rectified pair (ComputeStereoFeatures), points
// brought into the object frame with the TRUE pose
//   object_from_left_rect = inverse(left_from_object) * LeftFromLeftRect(),
// kept when within `max_surface_distance_m` of the true surface, moved (`snap_to_surface`) to
// where the left camera's ray through the feature's pixel enters the true object (the stereo
// depth is far less precise than the pixel: about 10 mm per pixel of disparity at 0.8 m; a point
// whose entry lies more than `max_depth_difference_m` from it along the ray is dropped as a
// mismatch or an edge feature), and merged with earlier points
// closer than `merge_radius_m`. A merged point keeps up to `max_descriptors_per_point` of its
// features' descriptors (the medoid, then ones that differ a lot), as a built model does.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "io/model.h"
#include "modeling/synth/synth.h"

namespace aerograsp {

struct TruthModelOptions {
  std::string feature_type = "orb+orb";            // FeatureOptions::type.
  int max_features = 2000;                         // FeatureOptions::max_features.
  SynthObjectKind object = SynthObjectKind::kBox;  // Synth object.
  int frames = 16;                                 // Frames per orbit.
  // Orbits (radius m, elevation deg): a near, a far and a high one (the detector's random views
  // come from 25-70 deg elevation), as a modeling capture would cover.
  std::vector<std::pair<double, double>> orbits = {{0.45, 35}, {0.8, 20}, {0.6, 65}};
  int width = 640, height = 480;  // Orbit image size.
  int seed = 3;
  double max_surface_distance_m = 0.004;
  double merge_radius_m = 0.003;
  bool snap_to_surface = true;
  double max_depth_difference_m = 0.012;
  int max_descriptors_per_point = 3;  // 0 = every descriptor.
  // Least distance of a further kept descriptor to those kept: fraction of the bits (binary) or
  // half the L2 distance of unit-normalised float descriptors (the modeling stage uses 0.2).
  double distinct_descriptors = 0.2;
};

// Renders the orbit and builds the model (name "truth-<object>", one grasp from above at the top
// face centre). Throws Error when the renderer does.
Model BuildTruthModel(const TruthModelOptions& options);

}  // namespace aerograsp
