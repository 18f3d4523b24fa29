// Bundle adjustment with Ceres, and the paper's stereo scale fit (§3.2).
//
// Cameras are the rectified left cameras of the frames (`left_rect_from_world`); points are track
// positions in the world frame (the first frame's rectified left camera). Observations are
// rectified pixels in the left image, or in the right image (camera = 1), which is the left
// camera translated by the baseline: the calibrated rig is fixed, so a stereo adjustment is metric
// by construction. The left-only mode is the paper's route (cvSBA could use left images only):
// scale is then free (one translation coordinate of the second frame is held to fix the gauge)
// and is recovered afterwards with `FitScaleToStereo`.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "modeling/geometry.h"

namespace aerograsp {

class OptionRegistry;
class Progress;

// kStereo ("stereo"): left and right observations, rig fixed (metric). kLeftOnly ("left-only"):
// the paper's route, left observations only, scale fitted afterwards.
enum class BundleMode { kStereo, kLeftOnly };
inline const std::vector<std::string>& ChoiceNames(BundleMode) {
  static const std::vector<std::string> names{"stereo", "left-only"};
  return names;
}

struct BundleOptions {
  BundleMode mode = BundleMode::kStereo;
  // Huber loss scale, px.
  double loss_px = 1.0;
  // Observations with a larger reprojection error are removed between the two passes, px.
  double max_reproj_px = 2.0;
  // Solver iterations per pass.
  int max_iterations = 100;
  // Solver threads (0 = all cores).
  int num_threads = 0;

  bool Check(std::string* error) const;
  void Register(OptionRegistry* registry);
};

struct BundleProblem {
  double f = 0, cx = 0, cy = 0, baseline_m = 0;  // Rectified rig.
  std::vector<Rigid3> left_rect_from_world;      // Per frame.
  std::vector<Eigen::Vector3d> point_in_world;   // Per point.
  struct Observation {
    int frame = 0;
    int point = 0;
    int camera = 0;  // 0 = left, 1 = right.
    double x = 0, y = 0;
    double sigma = 1;    // Expected localisation error, px (grows with the keypoint's scale).
    bool active = true;  // False once rejected as an outlier.
  };
  std::vector<Observation> observations;

  // Reprojection error of one observation, px.
  double ReprojectionError(const Observation& o) const;
  // The same divided by the observation's sigma (what the adjustment minimises).
  double WeightedError(const Observation& o) const { return ReprojectionError(o) / o.sigma; }
  // RMS over active observations, px.
  double RmsError() const;
};

struct BundleReport {
  double rms_before_px = 0;
  double rms_after_px = 0;
  int iterations = 0;
  int num_observations = 0;
  int removed_observations = 0;
  std::string termination;
};

// Adjusts `problem` in place: a robust pass, outlier removal, a final pass. Frame 0 is held fixed.
// Checks `progress` for a cancel between iterations (throws CancelledError).
BundleReport AdjustBundle(BundleProblem* problem, const BundleOptions& options, Progress* progress);

// Each point's position uncertainty in the world frame, from its active observations with the
// adjusted poses held fixed (so a lower bound; the poses are shared by hundreds of points and far
// better known than one point): covariance = s^2 (sum J^T J / sigma^2)^-1, where J is the
// projection's Jacobian for the point and s^2 the adjustment's variance factor (mean squared
// weighted error over all active observations, so the pixel noise is what the capture showed).
// A point with fewer than two active observations gets an infinite covariance. Metres squared.
std::vector<Eigen::Matrix3d> PointCovariances(const BundleProblem& problem);

// The largest standard deviation of a covariance (its principal axis), metres.
double LargestSigma(const Eigen::Matrix3d& covariance);

// The paper's scale recovery: for every frame k, the similarity that best maps the model points
// seen in k onto their stereo triangulation in k (SVD/Umeyama); the frame with the lowest mean
// distance score gives the scale.
struct StereoScaleFit {
  int frame = -1;
  double scale = 1.0;
  double score_m = 0;  // Mean distance after the fit, metres.
  int num_points = 0;
  // Every frame's own fitted scale (frames with fewer than 6 points left out): their spread is
  // the scale agreement between frames in the quality report.
  std::vector<double> frame_scales;
};
// `stereo_points[k]` are (point index, point_in_cam of frame k from stereo) pairs.
StereoScaleFit FitScaleToStereo(
    const BundleProblem& problem,
    const std::vector<std::vector<std::pair<int, Eigen::Vector3d>>>& stereo_points);

}  // namespace aerograsp
