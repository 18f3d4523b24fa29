// Pose solvers of the online detector (internal to aerograsp_runtime; not installed).
//
// Every pose here is `cam_from_object`, written R, t: a model point maps to the camera as
// point_in_cam = R * point_in_object + t. "cam" is the rectified camera the correspondences'
// `left_px` are in: the rectified left camera (left_rect in detector.h) for the detector's stereo
// search, the rectified right one for the right-camera fallback (StereoPinhole with a negative
// baseline). The solvers:
//   RefinePose      Gauss-Newton (Huber-weighted) on the reprojection errors in both images,
//   RigidFromPairs  least-squares rigid fit of 3D-3D pairs (Kabsch without scale),
//   StereoRansac    3D-3D RANSAC on the stereo-triangulated points,
//   PnpRansac       cv::solvePnPRansac on the left pixels, its inliers as indices,
// and the small conversions between OpenCV's and Eigen's poses they need.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "modeling/runtime/detector_options.h"

#include "io/matrix.h"

namespace aerograsp {

// The rectified stereo pinhole: focal length f and principal point (cx, cy) of both images, the
// "left" camera at the origin and the "right" camera at +b along x (b = baseline, m; negative for
// the rig seen from the right camera).
struct StereoPinhole {
  double f = 0, cx = 0, cy = 0, b = 0;
  Eigen::Vector2d Left(const Eigen::Vector3d& p) const {
    return {f * p.x() / p.z() + cx, f * p.y() / p.z() + cy};
  }
  Eigen::Vector2d Right(const Eigen::Vector3d& p) const {
    return {f * (p.x() - b) / p.z() + cx, f * p.y() / p.z() + cy};
  }
};

// One scene-to-model correspondence.
struct Correspondence {
  Eigen::Vector3d point_in_object;
  Eigen::Vector3d point_in_cam;  // Stereo-triangulated, in the (rectified) cam frame.
  Eigen::Vector2d left_px, right_px;
  uint32_t point = 0;  // Model point.
  int scene = -1;      // Scene stereo feature.
  double weight = 1;   // Of its residuals in the refinement: 1 / (keypoint scale)^2.
  bool stereo = true;  // False: a keypoint without a partner in the other image (left_px only).
  // Weight of the disparity residual (stereo pairs): weight / 2 when the disparity is the
  // difference of the two corners, more when patch alignment measured it.
  double disparity_weight = 0.5;
};

// Huber threshold of RefinePose, in pixels of 0.5 px keypoint noise at the base scale.
constexpr double kHuberPx = 1.0;

// Gauss-Newton with Huber weights on the reprojection errors of the correspondences `use` of `c`,
// ten iterations at most, starting from and updating cam_from_object = (R, t); the update is
// left-multiplied (cam_from_object <- exp(delta) * cam_from_object). A correspondence without a
// stereo partner contributes its left pixel. A stereo pair contributes what the two images
// measure: the midpoint of its two pixels and its row (weight 2 * weight: two corners), and its
// disparity (disparity_weight). For corners located independently in each image this is the same
// cost as both reprojection errors; a disparity measured by patch alignment is far more precise
// than the corners' positions, and weighting it as such lets the depths fix the out-of-plane
// rotation of a far or one-face view. `information` (optional): the Gauss-Newton matrix J^T W J
// of the last iteration (translation first, then rotation). R is re-orthonormalised at the end.
void RefinePose(const std::vector<Correspondence>& c, const std::vector<int>& use,
                const StereoPinhole& cam, Eigen::Matrix3d* R, Eigen::Vector3d* t,
                Eigen::Matrix<double, 6, 6>* information = nullptr);

// Least-squares rigid transform (Kabsch/Umeyama without scale) of the correspondences `use`:
// point_in_cam ~ R * point_in_object + t. False for fewer than three or a non-finite result.
bool RigidFromPairs(const std::vector<Correspondence>& c, const std::vector<int>& use,
                    Eigen::Matrix3d* R, Eigen::Vector3d* t);

// 3D-3D RANSAC on the stereo points of `c` (all stereo pairs): minimal samples of three
// correspondences whose pairwise distances agree in the object and the camera (drawn along that
// consistency graph), a rigid fit, and as inliers the correspondences whose posed point lies
// within `tolerance[i]` (m) of point_in_cam and reprojects within `reprojection_px` in both
// images. The iterations adapt to the inlier ratio (at `confidence`, at most `max_iterations`);
// deterministic (the seed depends only on the number of correspondences). Returns the best inlier
// set, refitted by least squares (empty when no sample fits), and its cam_from_object in R_best,
// t_best (untouched when empty).
std::vector<int> StereoRansac(const std::vector<Correspondence>& c,
                              const std::vector<double>& tolerance, const StereoPinhole& cam,
                              double reprojection_px, int max_iterations, double confidence,
                              Eigen::Matrix3d* R_best, Eigen::Vector3d* t_best);

// OpenCV's flag of a PnP method (SOLVEPNP_* or USAC_*).
int PnpFlags(PnpMethod method);

// cv::solvePnPRansac (`flags`: PnpFlags) on the model points and left pixels of the
// correspondences `subset` of `c`, with the camera matrix K of the image left_px is in; the
// inliers as indices into `c`. On success cam_from_object in R, t. False when it fails or throws
// (degenerate samples, e.g. collinear points).
bool PnpRansac(const std::vector<Correspondence>& c, const std::vector<int>& subset,
               const cv::Matx33d& K, int iterations, double reprojection_px, double confidence,
               int flags, Eigen::Matrix3d* R, Eigen::Vector3d* t, std::vector<int>* inliers);

// The model points and left pixels of the correspondences `subset` of `c`, appended, as OpenCV's
// PnP solvers take them.
void ToCvPoints(const std::vector<Correspondence>& c, const std::vector<int>& subset,
                std::vector<cv::Point3f>* object_points, std::vector<cv::Point2f>* image_points);

// cam_from_object from OpenCV's rotation (Rodrigues) and translation vectors (CV_64F).
void PoseFromCv(const cv::Mat& rvec, const cv::Mat& tvec, Eigen::Matrix3d* R, Eigen::Vector3d* t);

// The 4x4 transform of R, t (SkewMatrix and ToEigen, for cv::Matx44d, are in io/matrix.h).
Eigen::Matrix4d PoseMatrix(const Eigen::Matrix3d& R, const Eigen::Vector3d& t);

}  // namespace aerograsp
