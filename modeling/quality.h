// The quality report of a build: does the model cover the object, and can it be right?
//
// Stored in the model (`statistics.quality`), printed by `build` and `info`, drawn by the studio.
//   coverage     the viewing directions of the modeling views in the object frame (from the
//                object's centre towards each left camera), binned on a sphere of
//                kAzimuthBins x kElevationBins cells (30 deg each; elevation from -90 to +90
//                deg); per cell the views and the model points seen from it, and the fraction
//                of the sphere (by solid angle) that any view covers. The detector finds the
//                object from about the directions the model was seen from.
//   view_spread  the largest angle between a view direction and their mean: a straight approach
//                or a still object before a still rig gives a few degrees.
//   reprojection the adjustment's RMS error, px.
//   scale        the spread (robust standard deviation) of the scales that each frame's own
//                stereo points give against the model, %: the frames agree on the metric scale.
//   sigma        the points' position standard deviations (Model::point_sigma_m), median and
//                95th percentile, mm. Honest on rendered captures: about 95 % of the points lie
//                within 2 sigma of the true surface (modeling/build_test.cc). No standard
//                deviation of the scale is given: the frames' spread over the square root of
//                their number was 3-6x below the true scale errors on ten renders (the error is
//                bias, not noise); the spread itself is the honest bound.
//   extent       the model's bounding box in the object frame, mm.
//   up           where the object's up direction came from; from a camera "orbit" that covers
//                little azimuth (a straight approach) it is a guess, and so is the segmentation.
// A capture that cannot give an object model fails one of the checks; `problems` then names the
// cause, and the build refuses the model (exit 1) unless the user asks for a partial one
// (`quality.allow_partial`), which is then flagged `partial`.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "io/model.h"

namespace aerograsp {

class OptionRegistry;

struct QualityOptions {
  // Views whose directions all lie within this angle of their mean cannot give a 3D model of the
  // object (a straight approach), deg.
  double min_view_spread_deg = 8;
  // Frames whose stereo scales disagree by more than this (robust std.) point to a wrong
  // reconstruction, %.
  double max_scale_spread_percent = 2;
  // Largest plausible object, m (anything larger is the room, not an object).
  double max_extent_m = 1.0;
  // When the object's up direction had to come from the camera orbit (no support plane), the
  // views must cover at least this much azimuth around the object, deg.
  double min_orbit_azimuth_deg = 90;
  // Save a model that fails a check, flagged partial, instead of refusing it.
  bool allow_partial = false;

  bool Check(std::string* error) const;
  void Register(OptionRegistry* registry);
};

struct BuildQuality {
  static constexpr int kAzimuthBins = 12;
  static constexpr int kElevationBins = 6;

  int views = 0;
  int points = 0;
  double view_spread_deg = 0;
  double azimuth_span_deg = 0;  // Smallest azimuth interval holding every view.
  double elevation_min_deg = 0, elevation_max_deg = 0;
  double sphere_fraction = 0;        // Solid-angle fraction of the cells that hold a view.
  std::vector<int> views_per_cell;   // kElevationBins rows of kAzimuthBins, row 0 at -90 deg.
  std::vector<int> points_per_cell;  // Distinct model points observed from each cell's views.
  double reprojection_rms_px = 0;
  double scale_spread_percent = 0;
  int scale_frames = 0;
  double point_sigma_median_m = 0, point_sigma_p95_m = 0;
  Eigen::Vector3d extent_m = Eigen::Vector3d::Zero();
  std::string up_source;
  std::vector<std::string> problems;  // Empty when every check passes.
  bool partial = false;               // Saved although a check failed (allow_partial).

  nlohmann::json ToJson() const;
  static BuildQuality FromJson(const nlohmann::json& j);
  // Three lines for a terminal: coverage, errors, verdict, each labelled `prefix` + the part's
  // name padded to `label_width`.
  std::string Summary(const std::string& prefix = "", int label_width = 13) const;
};

// Assesses a finished model. `frame_scales` are the frames' own stereo scales
// (StereoScaleFit::frame_scales), `reprojection_rms_px` the adjustment's.
// `up_source` is the segmentation's ("support plane", "camera orbit", "image up").
BuildQuality AssessModel(const Model& model, double reprojection_rms_px,
                         const std::vector<double>& frame_scales, const std::string& up_source,
                         const QualityOptions& options);

}  // namespace aerograsp
