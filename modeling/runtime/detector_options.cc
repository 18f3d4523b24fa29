#include "modeling/runtime/detector_options.h"

#include "io/options.h"

namespace aerograsp {

bool DetectorOptions::Check(std::string* error) const {
  if (!CheckRegistered(*this, error)) return false;
  auto fail = [error](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  // The extractor needs at least 10 (features.max_features); say so under this option's name.
  if (max_features != 0 && max_features < 10) {
    return fail("detect.max_features must be 0 (the model's) or at least 10");
  }
  if (window_max_features != 0 && window_max_features < 10) {
    return fail("detect.window_max_features must be 0 or at least 10");
  }
  return true;
}

void DetectorOptions::Register(OptionRegistry* r) {
  r->Add("detect.match_ratio", &match_ratio, "Lowe ratio for scene-to-model matching")
      .Range(0.1, 1.0);
  r->AddChoice("detect.matcher", &matcher,
               "Descriptor matcher (auto = brute: exact; flann: LSH or k-d trees, approximate)");
  r->Add("detect.max_features", &max_features, "Most keypoints per image (0 = the model's)").Min(0);
  r->Add("detect.pnp_reprojection_px", &pnp_reprojection_px,
         "PnP RANSAC: largest inlier reprojection error, px")
      .Range(0.1, 100);
  r->Add("detect.pnp_confidence", &pnp_confidence, "PnP RANSAC confidence").Range(0.5, 0.999999);
  r->Add("detect.pnp_iterations", &pnp_iterations, "PnP RANSAC: most iterations").Min(1);
  r->AddChoice("detect.pnp_method", &pnp_method,
               "PnP method (classic RANSAC with a solver, or an OpenCV USAC variant)");
  r->AddChoice("detect.hypotheses", &hypotheses,
               "Pose hypotheses: 3D-3D RANSAC on the stereo points then PnP RANSAC on its "
               "inliers, 3D-3D only, or PnP RANSAC on every match");
  r->Add("detect.stereo_ransac_iterations", &stereo_ransac_iterations,
         "3D-3D RANSAC: most iterations")
      .Min(1);
  r->Add("detect.guided_radius_px", &guided_radius_px,
         "Guided matching radius around projected model points, px (0 = off)")
      .Range(0, 100);
  r->Add("detect.guided_max_hamming", &guided_max_hamming,
         "Guided matching: largest Hamming distance (binary descriptors)")
      .Range(1, 512);
  r->Add("detect.guided_max_l2", &guided_max_l2,
         "Guided matching: largest L2 distance of unit-normalised float descriptors")
      .Range(0.01, 2);
  r->Add("detect.min_inliers", &min_inliers, "Fewest final inliers for a detection").Min(4);
  r->Add("detect.min_hypothesis_inliers", &min_hypothesis_inliers,
         "Fewest inliers of a pose hypothesis before guided matching (at most min_inliers)")
      .Min(4);
  r->Add("detect.min_agreement_ratio", &min_agreement_ratio,
         "Fraction of RANSAC inliers that must agree with their stereo points in 3D")
      .Range(0, 1);
  r->Add("detect.agreement_m", &agreement_m, "3D-3D agreement tolerance: fixed part, m")
      .Range(1e-4, 1);
  r->Add("detect.agreement_disparity_px", &agreement_disparity_px,
         "3D-3D agreement tolerance: disparity uncertainty turned into depth, px")
      .Range(0, 20);
  r->Add("detect.refine", &refine, "Refine the pose on both rectified images");
  r->Add("detect.subpixel_disparity", &subpixel_disparity,
         "Refine the matched stereo pairs' disparity by patch alignment along the row");
  r->Add("detect.disparity_noise_px", &disparity_noise_px,
         "Noise of a patch-aligned disparity in the pose refinement, px")
      .Range(0.01, 5);
  r->Add("detect.moving_window", &moving_window, "Moving search window after a detection");
  r->Add("detect.window_margin_px", &window_margin_px, "Window margin: fixed part, px").Min(0);
  r->Add("detect.window_margin_ratio", &window_margin_ratio,
         "Window margin: fraction of the projected model box's larger side")
      .Range(0, 10);
  r->Add("detect.window_motion_gain", &window_motion_gain,
         "Window margin: multiple of the last inter-frame image motion")
      .Range(0, 20);
  r->Add("detect.predict_motion", &predict_motion,
         "Shift the window by the last inter-frame motion");
  r->Add("detect.window_min_px", &window_min_px, "Smallest window side, px").Min(8);
  r->Add("detect.window_max_features", &window_max_features,
         "Most keypoints per image inside a search window (0 = as in the whole frame)")
      .Min(0);
  r->Add("detect.window_depth_ratio", &window_depth_ratio,
         "Window depth range: the object's last depth range widened by this fraction (0 = the "
         "stereo depth limits)")
      .Range(0, 10);
  r->Add("detect.max_rotation_std_deg", &max_rotation_std_deg,
         "Largest 1-sigma rotation uncertainty of a detection, degrees")
      .Range(0.01, 180);
  r->Add("detect.left_only", &left_only,
         "When the stereo pairs find the object weakly or not at all, also match the left "
         "keypoints without a right partner (what a near occluder hides from the right camera)");
  r->Add("detect.right_only", &right_only,
         "The same fallback with the right image's keypoints (an occluder may hide the object "
         "from the left camera instead)");
  r->Add("detect.left_only_min_inliers", &left_only_min_inliers,
         "One-camera fallbacks: fewest final inliers")
      .Min(6);
  r->AddChoice("detect.left_only_pnp_method", &left_only_pnp_method,
               "One-camera fallbacks: PnP RANSAC method");
  r->Add("detect.left_only_iterations", &left_only_iterations,
         "One-camera fallbacks: most PnP RANSAC iterations")
      .Min(1);
  r->Add("detect.left_only_max_rotation_std_deg", &left_only_max_rotation_std_deg,
         "One-camera fallbacks: largest 1-sigma rotation uncertainty, degrees")
      .Range(0.01, 180);
  r->Add("detect.left_only_max_influence_deg", &left_only_max_influence_deg,
         "One-camera fallbacks: largest rotation of the pose refined without any one inlier, deg")
      .Range(0.1, 180);
  r->Add("detect.left_only_min_ambiguity_gain", &left_only_min_ambiguity_gain,
         "One-camera fallbacks: least extra squared error of the mirrored planar pose, in units of "
         "the pose's mean squared residual")
      .Min(0);
  r->Add("detect.retry_full_frame", &retry_full_frame,
         "When the windowed search fails, search the whole frame at once");
  r->Add("detect.rectify_window", &rectify_window,
         "Rectify only the image rows a windowed search reads (same pixels, less time)");
}

}  // namespace aerograsp
