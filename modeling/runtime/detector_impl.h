// Detector::Impl: the detector's state and its per-model steps (internal to aerograsp_runtime;
// not installed). The method is described in detector.h; the steps are spread over
//   detector.cc      construction, the public API, the per-frame search of each model
//                    (SearchModel: window, shared stereo features, fallbacks, depth check),
//   detect_model.cc  the stereo search of one model: match, hypothesise, stereo check, refine,
//                    guided matching, conclude (DetectModel),
//   one_camera.cc    the one-camera fallbacks (DetectModelOneCamera),
// with the solvers in pose_solvers.h, the Hamming matcher in hamming.h and the moving window in
// search_window.h.
//
// Frames (docs/frames.md): poses R, t are left_rect_from_object (the rectified left camera),
// except in the right-camera fallback, where they are right_rect_from_object until Conclude moves
// them to the left camera. `pinhole` is the rectified rig seen from the left camera.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include "modeling/runtime/detector.h"
#include "modeling/runtime/pose_solvers.h"
#include "modeling/runtime/search_window.h"

namespace aerograsp {

// Scene-to-model matches: model point -> (descriptor distance, query row), the closest query per
// point.
using PointMatches = std::map<uint32_t, std::pair<float, int>>;

// A float copy of `descriptors` with every row scaled to unit L2 norm (zero rows stay zero).
cv::Mat UnitRows(const cv::Mat& descriptors);
// Residual weight of a keypoint of `size`: 1 / (its size over the detector's base size)^2, at
// most 1 (coarse pyramid levels locate keypoints less precisely); 1 when either size is unknown.
double ScaleWeight(double size, double base_size);
// The pixels, stereo point and weights of scene stereo pair q of `f` in `c`; `aligned_weight` is
// the disparity weight of a pair whose disparity patch alignment measured.
void TakePair(const StereoFeatures& f, int q, double base_size, double aligned_weight,
              Correspondence* c);

// The rectified images of one frame. Given whole (ProcessRectified), or rectified on demand
// (Process with detect.rectify_window): a search asks for the rows it reads (Ensure) and only
// those are remapped, each row band once; the rest stays black and is never read.
struct Detector::FrameImages {
  cv::Mat left_rect, right_rect;
  // On demand only: the input images (colour or grey), their grey conversion, the input rows
  // each rectified row reads (`source_rows`), and the rows done so far, [lo, hi) per camera:
  // rectified (`lo`, `hi`) and converted to grey (`gray_lo`, `gray_hi`).
  const RectifiedStereo* rectified = nullptr;
  const std::vector<cv::Vec2i>* source_rows = nullptr;  // [2]: per camera.
  const cv::Mat* input[2] = {nullptr, nullptr};
  cv::Mat gray[2];
  int lo[2] = {0, 0}, hi[2] = {0, 0};
  int gray_lo[2] = {0, 0}, gray_hi[2] = {0, 0};
  double ms = 0;  // Time spent converting and rectifying on demand.

  // Rectifies rows [y0, y1) of camera 0 (left) or 1 (right), if not done yet.
  void Ensure(int camera, int y0, int y1);
  // Converts input rows [y0, y1) of a camera to grey, if not done yet.
  void EnsureGray(int camera, int y0, int y1);
};

struct Detector::Impl {
  struct ModelState {
    std::shared_ptr<FeatureExtractor> extractor;
    std::string feature_key;
    // The extractor used inside a search window (fewer features: window_max_features).
    std::shared_ptr<FeatureExtractor> window_extractor;
    std::string window_feature_key;
    cv::Ptr<cv::DescriptorMatcher> matcher;
    // A second matcher for the right-camera fallback, which runs at the same time as the left one
    // (an OpenCV matcher is not safe to share between threads). Made and trained on its own, not
    // cloned: a FLANN index cannot be cloned.
    cv::Ptr<cv::DescriptorMatcher> right_matcher;
    int knn = 2;
    // Descriptor rows of each model point, and the descriptors as compared by guided matching
    // (float descriptors unit-normalised).
    std::vector<std::vector<int>> point_descriptors;
    cv::Mat guided_descriptors;
    bool binary = true;
    // Built-in Hamming matcher (binary descriptors of whole 64-bit words, brute force): the
    // descriptors as one continuous matrix and the words per row; 0 = use `matcher`.
    cv::Mat hamming_model;
    int hamming_words = 0;
    // Keypoint size at the finest scale (ORB's patch size); 0 = do not weight by scale.
    double base_size = 0;
    // The moving search window (its box is the model's bounding box).
    SearchWindow search;
  };

  // Stereo features of one search (SearchKey), shared by the models of the same feature type and
  // window in a frame (and those computed ahead); `reported`: a model's timings already count
  // them.
  struct CachedFeatures {
    StereoFeatures features;
    StereoTimings timings;
    bool reported = false;
  };
  using FeatureCache = std::map<std::string, CachedFeatures>;

  std::vector<Model> models;
  DetectorOptions options;
  StereoMatchOptions stereo_options;
  ArmOptions arm_options;
  RectifiedStereo rectified;
  // Per camera and rectified row: the input rows [first, last) its remap reads.
  std::vector<cv::Vec2i> source_rows[2];
  Eigen::Matrix4d left_from_left_rect = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d arm_from_camera = Eigen::Matrix4d::Identity();
  StereoPinhole pinhole;
  cv::Rect full;
  std::vector<ModelState> states;
  // Time of the last frame (Process's timestamp, or the frame count for untimed calls).
  bool has_time = false;
  double last_time = 0;

  // --- detector.cc: the search of one model in one frame. ---
  // The state of `model` (checked: throws Error naming it) for the options, rectification and
  // frame set; extractors of the same configuration are shared through `extractors`.
  ModelState MakeModelState(
      const Model& model,
      std::map<std::string, std::shared_ptr<FeatureExtractor>>* extractors) const;
  // Model m searched in `window` (features from `cache`, computed there when missing), then the
  // one-camera fallbacks when `last` (no full-frame retry follows) and the stereo search did not
  // find it, or only weakly; a pose whose object leaves the searched depth band is dropped.
  Detection SearchModel(size_t m, const cv::Rect& window, bool last, Detector::FrameImages* images,
                        FeatureCache* cache) const;
  // The left and right fallbacks on `f` (at once when both are on); a found pose replaces `det`
  // when det was not found or has fewer inliers. Their time is added to det's.
  void RunOneCameraFallbacks(size_t m, const StereoFeatures& f, const PointMatches& pair_matches,
                             Detection* det) const;
  // The cache key of a search: feature type, window, depth range.
  static std::string SearchKey(const std::string& feature_key, const cv::Rect& window,
                               const StereoMatchOptions& stereo);

  // --- detect_model.cc: the stereo search of one model. ---
  // `features` may have sub-pixel refinement pending (refined in place for the pairs used).
  // `pair_matches` (optional) receives the scene-to-model matches of the stereo pairs
  // (MatchToModel of the pairs' descriptors).
  Detection DetectModel(size_t m, StereoFeatures& features, const cv::Mat& left_rect,
                        const cv::Mat& right_rect, PointMatches* pair_matches = nullptr) const;
  // Scene-to-model matching of `descriptors` (ratio test against the best descriptor of another
  // model point): model point -> (descriptor distance, query row), the closest query per point.
  // `right_matcher`: use the right-camera fallback's copy of an OpenCV matcher.
  PointMatches MatchToModel(size_t m, const cv::Mat& descriptors, bool right_matcher = false) const;
  // DetectModel's steps. The detection's search statistics and drawing points of `f`.
  Detection DescribeSearch(size_t m, const StereoFeatures& f) const;
  // Match: the stereo pairs of `f` matched to model m, one pair per model point.
  std::vector<Correspondence> MatchPairs(size_t m, const StereoFeatures& f,
                                         PointMatches* pair_matches) const;
  // Sub-pixel refinement of the scene pairs in `cs` (when pending), their pixels and stereo
  // points taken again.
  void RefinePixels(size_t m, const cv::Mat& left_rect, const cv::Mat& right_rect,
                    StereoFeatures* f, std::vector<Correspondence>* cs) const;
  // Hypothesise: 3D-3D RANSAC and/or PnP RANSAC (options.hypotheses) with the stereo check;
  // false when no hypothesis keeps `min_inliers`. `ransac_inliers`: the RANSAC's inlier count.
  bool Hypothesise(const std::vector<Correspondence>& corr, int min_inliers, Eigen::Matrix3d* R,
                   Eigen::Vector3d* t, std::vector<int>* use, int* ransac_inliers) const;
  // Stereo check of a PnP pose: the inliers `pnp_inliers` whose stereo point agrees with the
  // posed model point; when some do not, the rigid 3D fit of the inliers replaces R, t if more
  // agree with it (a planar-looking set can make PnP flip).
  std::vector<int> StereoCheck(const std::vector<Correspondence>& corr,
                               const std::vector<int>& pnp_inliers, Eigen::Matrix3d* R,
                               Eigen::Vector3d* t) const;
  // Refine: refinement on `use`, the inliers collected again from every match, twice; true when
  // `min_inliers` remain.
  bool RefineOnInliers(const std::vector<Correspondence>& corr, int min_inliers, Eigen::Matrix3d* R,
                       Eigen::Vector3d* t, std::vector<int>* use) const;
  // Guided matching: GuidedMatches around the pose; adopted (with `use` its inliers, the pose
  // refined again) when it gives more correspondences and at least as many inliers.
  void GuidedMatching(size_t m, const cv::Mat& left_rect, const cv::Mat& right_rect,
                      StereoFeatures* f, Eigen::Matrix3d* R, Eigen::Vector3d* t,
                      std::vector<Correspondence>* corr, std::vector<int>* use) const;
  // Every model point projected under R, t and matched to the scene pairs within
  // guided_radius_px that agree in 3D (descriptor distance below the guided bound, one scene
  // feature per point), then the `matched` ones whose point and scene feature are still free.
  std::vector<Correspondence> GuidedMatches(size_t m, const StereoFeatures& features,
                                            const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                                            const std::vector<Correspondence>& matched) const;
  // The correspondences of `cs` that the pose R, t explains: the left reprojection within
  // pnp_reprojection_px and, for a stereo pair, the right one too and its 3D point agreeing.
  // `disagreeing` (optional): the stereo pairs that pass in the left image only, except those
  // whose stereo point lies nearer than the posed model point: there the other camera's view of
  // the point is blocked (by an occluder) and its partner is a feature of what blocks it, which
  // neither confirms nor contradicts the pose.
  // `cam`: the rig seen from the camera the correspondences' left_px are in (default the left).
  std::vector<int> CollectInliers(const std::vector<Correspondence>& cs, const Eigen::Matrix3d& R,
                                  const Eigen::Vector3d& t, int* disagreeing = nullptr,
                                  const StereoPinhole* cam = nullptr) const;
  // Conclude: fills the pose, its uncertainty (from the refinement's `information`), the inliers
  // and the grasps of `det` from the final pose R, t and inliers `use` of `corr`; found when
  // `accept` and the rotation uncertainty is at most `max_rotation_std_deg`. With `right_camera`
  // the pose and the correspondences are those of the right-camera fallback (RightCamera()).
  void Conclude(size_t m, const std::vector<Correspondence>& corr, const std::vector<int>& use,
                const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                const Eigen::Matrix<double, 6, 6>& information, bool accept,
                double max_rotation_std_deg, Detection* det, bool right_camera = false) const;

  // --- one_camera.cc. ---
  // The one-camera fallback (DetectorOptions::left_only, right_only): every keypoint of the left
  // (or the right) image matched, stereo pair or not, with `pair_matches` from DetectModel (only
  // the keypoints without a partner are matched again; DetectModel refined those pairs).
  // Reads `features` only, so the two cameras' fallbacks may run at once.
  Detection DetectModelOneCamera(size_t m, const StereoFeatures& features,
                                 const PointMatches& pair_matches, bool right_camera) const;
  // Its matching: this camera's keypoints as correspondences (stereo pairs with their stereo
  // point in this camera's frame); false when the keypoints have no descriptors.
  bool MatchOneCamera(size_t m, const StereoFeatures& f, const PointMatches& pair_matches,
                      bool right_camera, std::vector<Correspondence>* corr) const;

  // --- Small shared helpers. ---
  // Disparity weight of a pair whose disparity patch alignment measured (RefinePose's weights
  // are relative to 0.5 px of keypoint noise at the base scale).
  double AlignedDisparityWeight() const {
    const double ratio = 0.5 / options.disparity_noise_px;
    return ratio * ratio;
  }
  // 3D agreement of a stereo point with a posed model point: a fixed part plus the depth
  // uncertainty of `agreement_disparity_px` at depth z.
  double AgreementTolerance(double z) const {
    return options.agreement_m +
           options.agreement_disparity_px * z * z / (rectified.f * rectified.baseline_m);
  }
  bool Agrees(const Correspondence& c, const Eigen::Vector3d& point_in_cam) const {
    return point_in_cam.z() > 0 &&
           (point_in_cam - c.point_in_cam).norm() <= AgreementTolerance(c.point_in_cam.z());
  }
  // The rig seen from the rectified right camera: the left camera at -baseline along x.
  StereoPinhole RightCamera() const {
    StereoPinhole cam = pinhole;
    cam.b = -pinhole.b;
    return cam;
  }
};

}  // namespace aerograsp
