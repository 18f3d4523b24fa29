// The online detector's options (`detect.*` in the CLI and config files). The steps they tune are
// described in modeling/runtime/detector.h; pixels are those of the rectified images.
#pragma once

#include <string>
#include <vector>

namespace aerograsp {

class OptionRegistry;

// Descriptor matcher: kAuto and kBrute are exact brute force (binary descriptors through a
// built-in popcount matcher); kFlann is approximate (LSH for binary, k-d trees for float; with
// SIFT on FAST keypoints it loses most matches).
enum class MatcherKind { kAuto, kBrute, kFlann };
inline const std::vector<std::string>& ChoiceNames(MatcherKind) {
  static const std::vector<std::string> names{"auto", "brute", "flann"};
  return names;
}

// PnP methods: OpenCV's solvers inside classic RANSAC, or one of its USAC variants.
enum class PnpMethod {
  kIterative,
  kEpnp,
  kP3p,
  kAp3p,
  kSqpnp,
  kUsacDefault,
  kUsacParallel,
  kUsacFast,
  kUsacAccurate,
  kUsacProsac,
  kUsacMagsac
};
inline const std::vector<std::string>& ChoiceNames(PnpMethod) {
  static const std::vector<std::string> names{
      "iterative",     "epnp",      "p3p",           "ap3p",        "sqpnp",      "usac_default",
      "usac_parallel", "usac_fast", "usac_accurate", "usac_prosac", "usac_magsac"};
  return names;
}

// Pose hypotheses: kStereoPnp ("stereo+pnp": 3D-3D RANSAC on the stereo points, then PnP RANSAC
// on its inliers), kStereo ("stereo": 3D-3D RANSAC only), kPnp ("pnp": PnP RANSAC on every match).
enum class Hypotheses { kStereoPnp, kStereo, kPnp };
inline const std::vector<std::string>& ChoiceNames(Hypotheses) {
  static const std::vector<std::string> names{"stereo+pnp", "stereo", "pnp"};
  return names;
}

struct DetectorOptions {
  // Lowe ratio for scene-to-model matching (best / best of another model point).
  double match_ratio = 0.9;
  MatcherKind matcher = MatcherKind::kAuto;
  // Most keypoints per image; 0 = the model's feature configuration.
  int max_features = 0;
  // PnP RANSAC: largest reprojection error of an inlier, px.
  double pnp_reprojection_px = 3.0;
  // PnP RANSAC: confidence.
  double pnp_confidence = 0.999;
  // PnP RANSAC: most iterations.
  int pnp_iterations = 500;
  PnpMethod pnp_method = PnpMethod::kEpnp;
  Hypotheses hypotheses = Hypotheses::kStereoPnp;
  // 3D-3D RANSAC: most iterations (fewer when the inlier ratio allows, at pnp_confidence).
  int stereo_ransac_iterations = 2000;
  // Guided matching after the first pose: radius around each projected model point, px (0 = off).
  double guided_radius_px = 6;
  // Guided matching: largest Hamming distance of binary descriptors, bits.
  double guided_max_hamming = 64;
  // Guided matching: largest L2 distance of unit-normalised float descriptors.
  double guided_max_l2 = 0.6;
  // Fewest final inliers (reprojection and stereo checks) for a detection.
  int min_inliers = 8;
  // Fewest inliers of a pose hypothesis (3D-3D and/or PnP RANSAC, then refined) before guided
  // matching may add correspondences (used only with guided matching; at most min_inliers).
  int min_hypothesis_inliers = 5;
  // Fewest RANSAC inliers that must also agree in 3D with their stereo points (fraction).
  double min_agreement_ratio = 0.5;
  // 3D-3D agreement: fixed part of the tolerance, m.
  double agreement_m = 0.006;
  // 3D-3D agreement: disparity uncertainty converted to depth at each point's distance, px.
  double agreement_disparity_px = 1.0;
  // Refine the pose on both rectified images.
  bool refine = true;
  // Refine the disparity of the stereo pairs used to sub-pixel precision by patch alignment along
  // the row (RefineStereoPairs); it fixes a far object's depth and out-of-plane rotation, which
  // the corners' own sub-pixel positions do not.
  bool subpixel_disparity = true;
  // 1-sigma noise of such a disparity in the pose refinement, px (keypoints: 0.5 px at the base
  // scale, more at coarser ones).
  double disparity_noise_px = 0.15;
  // Moving search window (Algorithm 2); off = always the whole frame.
  bool moving_window = true;
  // Window margin around the projected model box: fixed part, px.
  double window_margin_px = 24;
  // Window margin: fraction of the projected box's larger side.
  double window_margin_ratio = 0.15;
  // Window margin: multiple of the last inter-frame image motion of the object, px per px.
  double window_motion_gain = 1.5;
  // Shift the window by the last inter-frame motion (constant-velocity prediction).
  bool predict_motion = true;
  // Smallest window side, px.
  int window_min_px = 96;
  // Most keypoints per image inside a search window (0 = as many as in the whole frame): the
  // window holds mostly the object, so fewer keypoints still cover it and cost less to describe.
  int window_max_features = 1000;
  // Depth searched inside a window: the object's depth range at the last pose, its near end
  // divided and its far end multiplied by 1 + this fraction (within the stereo depth limits; 0 =
  // the stereo depth limits). The right image is then searched only over the disparities of that
  // range, not over every disparity down to stereo.min_depth_m.
  double window_depth_ratio = 1.0;
  // Largest 1-sigma rotation uncertainty of a detection, degrees (the reported
  // rotation_std_deg): a pose this loosely determined is more often wrong than right by 5
  // degrees or more, and the arm should not act on it.
  double max_rotation_std_deg = 2.5;
  // Left-only fallback: when the stereo pairs do not find the object (or find it weakly, with
  // fewer than left_only_min_inliers), match every left keypoint (also those without a right
  // partner: behind a near occluder the right camera often sees little of what the left one
  // sees) and run PnP RANSAC on all of them. Such a pose has few or no stereo points to check
  // it, so it must pass stricter tests (the left_only_* options below, for both fallbacks).
  bool left_only = true;
  // Right-camera fallback: the same with the right image's keypoints (the occluder may hide the
  // object from the left camera instead), run at once with the left one; the left one's pose
  // wins when both find one.
  bool right_only = true;
  // One-camera fallbacks (left_only, right_only): fewest final inliers (and at least min_inliers).
  int left_only_min_inliers = 15;
  // One-camera fallbacks (left_only, right_only): PnP method and most RANSAC iterations (a
  // minimal-sample USAC solver: often only 15-25 % of these matches are right).
  PnpMethod left_only_pnp_method = PnpMethod::kUsacDefault;
  int left_only_iterations = 700;
  // One-camera fallbacks (left_only, right_only): largest 1-sigma rotation uncertainty, degrees.
  double left_only_max_rotation_std_deg = 1.5;
  // One-camera fallbacks (left_only, right_only): largest rotation of the pose refined without any
  // one of its inliers, degrees (no single match may decide a pose that few or no stereo points
  // check).
  double left_only_max_influence_deg = 3;
  // One-camera fallbacks, the planar ambiguity: the mirrored planar pose of the inliers (IPPE's
  // other solution, refined) must leave a squared reprojection error larger by at least this
  // many times the pose's mean squared residual (a likelihood-ratio test: about chi-square units
  // when the residuals are the noise).
  double left_only_min_ambiguity_gain = 25;
  // When the windowed search fails, search the whole frame in the same frame (instead of from
  // the next frame on, as Algorithm 2 does).
  bool retry_full_frame = true;
  // Detector::Process: rectify only the rows a windowed search reads (the window's, with a margin
  // for the detectors' filters and, in the right image, the row tolerance), not whole images.
  // The searched pixels are the same either way.
  bool rectify_window = true;

  // False, with the first problem in `error`, when an option is out of its range or names an
  // unknown method.
  bool Check(std::string* error) const;
  // Registers every option under `detect.` (CLI flags, config files).
  void Register(OptionRegistry* registry);
};

}  // namespace aerograsp
