// Stereo rectification: maps computed once per capture, applied to every pair.
//
// After rectification both images share one pinhole camera (focal length `f`, principal point
// (cx, cy)), rows correspond, and a point at depth Z in the rectified left camera appears at
// x_left - x_right = f * baseline_m / Z. The rectified left camera is rotated from the original
// left camera by `left_rect_from_left_R`; poses estimated in rectified coordinates are brought
// back to the calibration's (unrectified) left camera with `LeftFromLeftRect()`.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "io/calibration.h"

namespace aerograsp {

class Capture;
class OptionRegistry;
class Progress;

struct RectifiedStereo {
  int width = 0, height = 0;
  double f = 0, cx = 0, cy = 0;  // Shared rectified pinhole.
  double baseline_m = 0;         // Distance between the rectified camera centres.
  cv::Matx33d left_rect_from_left_R = cv::Matx33d::eye();
  cv::Matx33d right_rect_from_right_R = cv::Matx33d::eye();
  cv::Mat map_left_x, map_left_y, map_right_x, map_right_y;  // For cv::remap (CV_16SC2 + CV_16UC1).

  // Computes rectification with cv::stereoRectify (CALIB_ZERO_DISPARITY, alpha as given: 0 keeps
  // only valid pixels) and the remap tables; the rectified images keep the calibration's size.
  // Throws Error for an invalid calibration or a vertical rig (rows could not correspond).
  static RectifiedStereo Compute(const StereoCalibration& calibration, double alpha = 0.0);

  cv::Matx33d K() const { return {f, 0, cx, 0, f, cy, 0, 0, 1}; }
  // 4x4 rigid transform taking rectified-left coordinates to original-left coordinates.
  cv::Matx44d LeftFromLeftRect() const;

  // Bilinear remap. Throw Error when the image's size is not the calibration's.
  void RectifyLeft(const cv::Mat& image, cv::Mat* rectified) const;
  void RectifyRight(const cv::Mat& image, cv::Mat* rectified) const;
  void Rectify(const cv::Mat& left, const cv::Mat& right, cv::Mat* left_rect,
               cv::Mat* right_rect) const {
    RectifyLeft(left, left_rect);
    RectifyRight(right, right_rect);
  }
  // Rows [y0, y1) of the rectified image of camera 0 (left) or 1 (right), into the same rows of
  // `*rectified` (allocated full size, zero, when it is not already): each pixel as the whole
  // remap gives it, for searches that read only a band of rows.
  void RectifyRows(int camera, const cv::Mat& image, int y0, int y1, cv::Mat* rectified) const;
};

// Rectification check: how well rows correspond after rectification on real images.
struct RectificationCheckOptions {
  int num_pairs = 3;          // Frames measured (the first ones of the capture).
  int max_features = 2000;    // SIFT features per image.
  double ratio = 0.75;        // Lowe ratio test for a match to count.
  double max_abs_dy_px = 20;  // Matches farther off a row are mismatches, not measured.

  bool Check(std::string* error) const;
  void Register(OptionRegistry* registry);
};

struct RectificationCheck {
  size_t num_pairs = 0;         // Frames measured.
  size_t num_matches = 0;       // Mutual, ratio-tested SIFT matches with |dy| <= max_abs_dy_px.
  double median_abs_dy_px = 0;  // Median |y_left - y_right| of those matches (NaN without any).
  double p90_abs_dy_px = 0;     // 90th percentile.
};

// |y_left - y_right| of SIFT features matched between two rectified images (appended to `abs_dy`).
// Matching uses descriptors only (no epipolar constraint) so that a bad rectification shows.
void MeasureRowDifferences(const cv::Mat& left_rect, const cv::Mat& right_rect,
                           const RectificationCheckOptions& options, std::vector<double>* abs_dy);

// Rectifies the first `options.num_pairs` frames of `capture` and summarises the row differences.
RectificationCheck CheckRectification(
    const Capture& capture, const RectifiedStereo& rectified,
    const RectificationCheckOptions& options = RectificationCheckOptions(),
    Progress* progress = nullptr);

}  // namespace aerograsp
