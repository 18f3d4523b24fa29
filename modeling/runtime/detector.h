// The online detector (paper §3.3, Algorithm 2): finds modelled objects in stereo frames and
// reports their metric pose and the pose of their grasps in the camera and arm frames.
//
// Per frame and model:
//   1. rectify the pair (once per frame, shared by every model),
//   2. compute the model's feature type in both rectified images inside the model's search
//      window and keep the stereo-consistent pairs (ComputeStereoFeatures, the modeling filter);
//      models of the same feature type and window share this work,
//   3. match the kept left descriptors to the model's descriptors (exact brute force by default,
//      or FLANN) with Lowe's ratio test against the best descriptor of another model point,
//   4. pose hypotheses (`hypotheses`): by default a 3D-3D RANSAC on the stereo points (minimal
//      samples of three matches drawn along their pairwise-distance consistency graph, a rigid
//      fit, inliers that agree in 3D and reproject in both images) and then cv::solvePnPRansac
//      (classic solver or USAC) on its inliers; or PnP RANSAC alone on every match (the paper's
//      way). The 3D-3D sample needs three right matches where EPnP needs five, so it still
//      converges when only 10-20 % of the matches are right (a small or far object),
//   5. the stereo check: a PnP inlier is kept only when its stereo-triangulated point agrees
//      with the posed model point in 3D (tolerance grows with the depth's disparity
//      uncertainty); random matches on clutter pass the reprojection test by chance far more
//      often than this check, which is what rejects false detections,
//   6. Gauss-Newton refinement (Huber-weighted, residuals weighted by 1 / keypoint scale^2) of
//      the pose on the reprojection error in BOTH rectified images (as each pair's midpoint, row
//      and disparity: the disparity, refined by patch alignment along the row, is five times
//      more precise than the corners and weighted so, `disparity_noise_px`), the inliers collected
//      again from every match and the pose refined once more; then guided matching: every model
//      point is projected and matched to the scene stereo features within `guided_radius_px` that
//      agree in 3D (descriptor distance below a bound, one feature per point), which recovers
//      the matches the ratio test dropped, and the pose is refined on the larger set,
//   7. found when the hypothesis kept `min_hypothesis_inliers` after its refinement, the final
//      inliers (after guided matching) reach `min_inliers` and the pose's rotation uncertainty
//      is below `max_rotation_std_deg`,
//   8. otherwise (or after a weak detection, with fewer inliers than this step needs), in the
//      frame's last search, the one-camera fallbacks: every keypoint of the left image
//      (`left_only`), and of the right one (`right_only`), is matched, stereo pair or not (an
//      occluder near the rig hides different parts of the object from each camera), PnP RANSAC
//      on all of them, refinement (that image's residuals, and the pairs' midpoints and
//      disparities), and stricter tests since few stereo points check the pose: more inliers,
//      the stereo pairs among them agreeing in 3D (a pair nearer than the posed point is the
//      other camera's view blocked, and does not count), a small rotation uncertainty, the
//      planar pose ambiguity resolved (IPPE's mirrored pose of the inliers, refined, must explain
//      them clearly worse), and no single inlier deciding the pose (refined without any one of
//      them, it must stay within `left_only_max_influence_deg`). The left and right ones run at
//      once on two cores; a found pose replaces a weak detection only with more inliers,
////   9. after a detection the next search window is the projected model bounding box plus a
//      margin that grows with the image motion (optionally shifted by the predicted motion: the
//      image velocity times the time since the detection, Process with timestamps), and
//      the right image is searched over the object's depth range only; a pose whose object
//      reaches out of that range is searched again in the whole frame. When the object is lost
//      the window widens back to the whole frame.
//
// Frames: `left_rect` is the rectified left camera (RectifiedStereo), `camera` the calibration's
// UNRECTIFIED left camera: camera_from_object = LeftFromLeftRect() * left_rect_from_object. The
// arm frame is described in modeling/runtime/arm.h.
//
// A Detector is stateful (the windows) and not thread-safe; use one per camera stream.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "io/calibration.h"
#include "io/model.h"
#include "io/rectify.h"
#include "modeling/runtime/arm.h"
#include "modeling/runtime/stereo_features.h"

namespace aerograsp {

class OptionRegistry;
struct StereoFrame;

struct DetectorOptions {
  // Lowe ratio for scene-to-model matching (best / best of another model point).
  double match_ratio = 0.9;
  // Matcher: auto | brute (both exact brute force; binary descriptors through a built-in popcount
  // matcher) | flann (LSH for binary, k-d trees for float; approximate: with SIFT on FAST
  // keypoints it lost nearly every match, 0 of 17 frames found against 9 with brute force).
  std::string matcher = "auto";
  // Most keypoints per image; 0 = the model's feature configuration.
  int max_features = 0;
  // PnP RANSAC: largest reprojection error of an inlier, px.
  double pnp_reprojection_px = 3.0;
  // PnP RANSAC: confidence.
  double pnp_confidence = 0.999;
  // PnP RANSAC: most iterations.
  int pnp_iterations = 500;
  // PnP method: iterative | epnp | p3p | ap3p | sqpnp | usac_default | usac_parallel | usac_fast |
  // usac_accurate | usac_prosac | usac_magsac.
  std::string pnp_method = "epnp";
  // Pose hypotheses: stereo+pnp (3D-3D RANSAC on the stereo points, then PnP RANSAC on its
  // inliers), stereo (3D-3D RANSAC only) or pnp (PnP RANSAC on every match).
  std::string hypotheses = "stereo+pnp";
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
  // 3D-3D agreement: fixed part of the tolerance, m. With the disparities aligned, 4-8 mm found
  // the same frames of 3 x 96 random views as 10 mm, and the one pose more than 5 deg off there
  // (10 inliers in a 10 px strip of one face, one of them 7 mm off in depth) came out 3.6 deg
  // off (that pair dropped, one on a second face taken instead).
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
  // scale, more at coarser ones). Measured against rendered truth (runtime_stereo_features_test):
  // 0.14 px aligned, 0.71 px as the difference of two corners. On 3 x 96 random views, 0.4 /
  // 0.25 / 0.15 / 0.1 px gave 4 / 2 / 1 / 1 poses more than 5 deg off.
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
  // degrees or more (measured: 3 of 5 such poses on 288 random views), and the arm should not
  // act on it.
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
  // minimal-sample USAC solver: often only 15-25 % of these matches are right). Measured on 114
  // occluded views: usac_magsac found 1 more than usac_default but took up to 1.9 s on frames
  // without the object; 2000 iterations found no more than 700, 300 one fewer).
  std::string left_only_pnp_method = "usac_default";
  int left_only_iterations = 700;
  // One-camera fallbacks (left_only, right_only): largest 1-sigma rotation uncertainty, degrees.
  double left_only_max_rotation_std_deg = 1.5;
  // One-camera fallbacks (left_only, right_only): largest rotation of the pose refined without any
  // one of its inliers, degrees (no single match may decide a pose that few or no stereo points
  // check). Measured on 5 x 96 random views: at most 2.4 deg for the 22 left-only poses within 5
  // deg of the truth; 5.5 deg for the one 36 mm / 5.9 deg off (15 inliers, one of them a wrong
  // match 10 px off).
  double left_only_max_influence_deg = 3;
  // One-camera fallbacks, the planar ambiguity: the mirrored planar pose of the inliers (IPPE's
  // other solution, refined) must leave a squared reprojection error larger by at least this
  // many times the pose's mean squared residual (a likelihood-ratio test: about chi-square units
  // when the residuals are the noise).
  double left_only_min_ambiguity_gain = 25;
  // When the windowed search fails, search the whole frame in the same frame (instead of from
  // the next frame on, as Algorithm 2 does).
  bool retry_full_frame = true;

  bool Check(std::string* error) const;
  void Register(OptionRegistry* registry);
};

struct DetectionTimings {
  double features_ms = 0;  // Detection + description in both images.
  double stereo_ms = 0;    // Stereo matching and filtering.
  double matching_ms = 0;  // Scene-to-model matching.
  double pnp_ms = 0;       // RANSAC, stereo check, refinement.
  double total_ms = 0;     // This model's share of the frame (features shared are counted once).
};

struct GraspDetection {
  std::string name;
  Eigen::Matrix4d camera_from_grasp = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d arm_from_grasp = Eigen::Matrix4d::Identity();
  ArmSolution arm;  // Inverse kinematics of the grasp position (arm_from_grasp translation).
};

// The result of one model in one frame.
struct Detection {
  std::string model;  // Model::name.
  bool found = false;
  int candidates = 0;       // Left keypoints detected in the window.
  int stereo_features = 0;  // Stereo-consistent pairs.
  int matches = 0;          // Matches to the model after the ratio test.
  int ransac_inliers = 0;   // PnP RANSAC inliers (reprojection only).
  int inliers = 0;          // Final inliers (reprojection in both images + 3D agreement).
  // Final inliers that are stereo pairs (the rest, found by the left-only fallback, are left
  // keypoints without a right partner, checked in the left image only).
  int stereo_inliers = 0;
  bool left_only = false;   // Found by the left-only fallback (DetectorOptions::left_only).
  bool right_only = false;  // Found by the same on the right image (DetectorOptions::right_only).
  double reprojection_error_px = 0;  // Mean left-image reprojection error of the final inliers.
  // 1-sigma uncertainty of the pose (largest axis) for 0.5 px keypoint noise, from the final
  // refinement: rotation in degrees and the object origin's position in metres.
  double rotation_std_deg = 0;
  double translation_std_m = 0;
  // Poses (valid when found): the unrectified left camera and the rectified left camera.
  Eigen::Matrix4d camera_from_object = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d left_rect_from_object = Eigen::Matrix4d::Identity();
  cv::Rect window;  // Search window used in this frame (rectified left pixels).
  DetectionTimings time;
  std::vector<GraspDetection> grasps;  // Every grasp of the model (when found).
  // For drawing (rectified left pixels): all candidates, the stereo-consistent features and the
  // final inliers.
  std::vector<cv::Point2f> candidate_px;
  std::vector<float> candidate_size;
  std::vector<cv::Point2f> stereo_px;
  std::vector<cv::Point2f> inlier_px;
};

struct FrameDetections {
  std::string frame;
  double timestamp_s = 0;  // Capture time given to Process (untimed calls: the frame count).
  double rectify_ms = 0;
  double total_ms = 0;
  std::vector<Detection> detections;  // One per model, in the detector's model order.
};

// Stereo features of a frame computed before its search (Detector::ExtractWholeFrame, on another
// thread), handed to Detector::ProcessRectified.
struct PrecomputedFeatures {
  struct Entry {
    std::string key;  // The search they serve: feature type, window and depth range.
    StereoFeatures features;
    StereoTimings timings;
  };
  std::vector<Entry> entries;
};

class Detector {
 public:
  // Throws Error when a model has no points/descriptors, an unknown feature type, when the
  // options fail Check(), or the calibration is invalid.
  Detector(std::vector<Model> models, const StereoCalibration& calibration,
           const DetectorOptions& options = DetectorOptions(),
           const StereoMatchOptions& stereo_options = StereoMatchOptions(),
           const ArmOptions& arm_options = ArmOptions());
  ~Detector();
  Detector(const Detector&) = delete;
  Detector& operator=(const Detector&) = delete;

  // Processes one stereo frame as stored (CV_8UC1 or CV_8UC3, the calibration's size).
  FrameDetections Process(const StereoFrame& frame);
  FrameDetections Process(const std::string& name, const cv::Mat& left, const cv::Mat& right);
  // The same on an already rectified grey pair.
  FrameDetections ProcessRectified(const std::string& name, const cv::Mat& left_rect_gray,
                                   const cv::Mat& right_rect_gray);
  // The same with the frame's capture time, seconds on any increasing clock. The moving window
  // predicts the object's image motion over the time since its last detection (its image
  // velocity times the elapsed time), so a skipped frame or a gap moves the window as far as the
  // object moved. The untimed calls count frames instead (one unit per call), which is the same
  // for evenly spaced frames. A time that does not increase resets the windows (whole frame);
  // a non-finite one throws Error.
  FrameDetections Process(const std::string& name, const cv::Mat& left, const cv::Mat& right,
                          double timestamp_s);
  // Forgets the search windows and motion (the next frame is searched in full).
  void Reset();

  // --- Process in steps, for the streaming detector (modeling/runtime/stream_detector.h). ---
  // Grey conversion and rectification as Process does them; throws Error naming the frame when
  // an image is empty or not of the calibration's size. Const and thread-safe: may run while
  // another thread is in ProcessRectified.
  void Rectify(const std::string& name, const cv::Mat& left, const cv::Mat& right,
               cv::Mat* left_rect_gray, cv::Mat* right_rect_gray) const;
  // The stereo features a whole-frame search of each model's feature type starts with. Const and
  // thread-safe like Rectify.
  PrecomputedFeatures ExtractWholeFrame(const cv::Mat& left_rect_gray,
                                        const cv::Mat& right_rect_gray) const;
  // Whether every model's next search starts in the whole frame (moving window off, or no model
  // tracked): then ExtractWholeFrame computes what that search needs. Not thread-safe against
  // ProcessRectified.
  bool NextSearchIsWholeFrame() const;
  // ProcessRectified with a capture time (as Process) and features computed ahead: an entry is
  // used (moved from) where a search needs exactly it, the rest is computed as usual, so the
  // detections are the same with or without them.
  FrameDetections ProcessRectified(const std::string& name, const cv::Mat& left_rect_gray,
                                   const cv::Mat& right_rect_gray, double timestamp_s,
                                   PrecomputedFeatures* precomputed = nullptr);

  const RectifiedStereo& rectified() const;
  const std::vector<Model>& models() const;
  const DetectorOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Row-major nested list [[r00, r01, r02, t0], ...] of a 4x4 transform.
nlohmann::json MatrixToJson(const Eigen::Matrix4d& m);
// One line of `aerograsp detect --output`: frame, model, found, inliers, T_camera_object (null
// when not found), reprojection_error_px, rotation_std_deg and translation_std_m (when found),
// window [x, y, w, h], time_ms, grasps (T_camera_grasp,
// T_arm_grasp, joints_deg, reachable, reason).
nlohmann::json DetectionToJson(const Detection& detection, const std::string& frame);

}  // namespace aerograsp
