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
//   9. after a detection the next search window is the projected model bounding box plus a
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
// A Detector is stateful (the windows) and not thread-safe; use one per camera stream. The options
// are in detector_options.h, the JSON form of a detection in detection_json.h.
//
// Source layout (internal headers, not installed): detector.cc (the public API and the per-frame
// search), detect_model.cc (steps 3-7 for one model), one_camera.cc (step 8), search_window.h
// (step 9), pose_solvers.h (the RANSACs and the refinement), hamming.h (binary matching).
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
#include "modeling/runtime/detection_json.h"
#include "modeling/runtime/detector_options.h"
#include "modeling/runtime/stereo_features.h"

namespace aerograsp {

struct StereoFrame;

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

// Every option of the online stage, registered as one set (detect.*, stereo.*, arm.*) by
// `aerograsp detect`, the benchmarks, the studio's Verify tab and the Python Detector.
struct DetectOptions {
  DetectorOptions detector;
  StereoMatchOptions stereo;
  ArmOptions arm;

  bool Check(std::string* error) const;
  void Register(OptionRegistry* registry);
};

class Detector {
 public:
  // Throws Error when a model has no points/descriptors, an unknown feature type, when the
  // options fail Check(), or the calibration is invalid.
  Detector(std::vector<Model> models, const StereoCalibration& calibration,
           const DetectorOptions& options = DetectorOptions(),
           const StereoMatchOptions& stereo_options = StereoMatchOptions(),
           const ArmOptions& arm_options = ArmOptions());
  Detector(std::vector<Model> models, const StereoCalibration& calibration,
           const DetectOptions& options)
      : Detector(std::move(models), calibration, options.detector, options.stereo, options.arm) {}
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
  struct FrameImages;  // The rectified images of one frame (detector_impl.h).
  // Throws Error naming the frame when an image is empty or not of the calibration's size.
  void CheckSizes(const std::string& name, const cv::Mat& left, const cv::Mat& right) const;
  // What Process and ProcessRectified share: the searches of every model in one frame.
  FrameDetections ProcessImages(const std::string& name, FrameImages* images, double timestamp_s,
                                PrecomputedFeatures* precomputed);
  std::unique_ptr<Impl> impl_;
};

}  // namespace aerograsp
