// Test-only: a ground-truth model built from a rendered `model` orbit, so that the detector can
// be tested before (and independently of) the modeling pipeline.
//
// Per frame of each orbit: stereo features of the rectified pair (ComputeStereoFeatures), points
// brought into the object frame with the TRUE pose
//   object_from_left_rect = inverse(left_from_object) * LeftFromLeftRect(),
// kept when within `max_surface_distance_m` of the true surface, and merged with earlier points
// closer than `merge_radius_m` (a merged point keeps every descriptor of its features, one row
// each, as a built model does).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "io/model.h"

namespace aerograsp {

struct TruthModelOptions {
  std::string feature_type = "orb+orb";  // FeatureOptions::type.
  int max_features = 2000;               // FeatureOptions::max_features.
  std::string object = "box";            // Synth object.
  int frames = 16;                       // Frames per orbit.
  // Orbits (radius m, elevation deg): a near and a far one, as a modeling capture would cover.
  std::vector<std::pair<double, double>> orbits = {{0.45, 35}, {0.8, 20}};
  int width = 640, height = 480;  // Orbit image size.
  int seed = 3;
  double max_surface_distance_m = 0.004;
  double merge_radius_m = 0.003;
};

// Renders the orbit and builds the model (name "truth-<object>", one grasp from above at the top
// face centre). Throws Error when the renderer does.
Model BuildTruthModel(const TruthModelOptions& options);

}  // namespace aerograsp
