// Stereo rectification: maps computed once per capture, applied to every pair.
//
// After rectification both images share one pinhole camera (focal length `f`, principal point
// (cx, cy)), rows correspond, and a point at depth Z in the rectified left camera appears at
// x_left - x_right = f * baseline_m / Z. The rectified left camera is rotated from the original
// left camera by `left_rect_from_left_R`; poses estimated in rectified coordinates are brought
// back to the calibration's (unrectified) left camera with `LeftFromLeftRect()`.
#pragma once

#include <opencv2/core.hpp>

#include "io/calibration.h"

namespace aerograsp {

struct RectifiedStereo {
  int width = 0, height = 0;
  double f = 0, cx = 0, cy = 0;  // Shared rectified pinhole.
  double baseline_m = 0;         // Distance between the rectified camera centres.
  cv::Matx33d left_rect_from_left_R = cv::Matx33d::eye();
  cv::Matx33d right_rect_from_right_R = cv::Matx33d::eye();
  cv::Mat map_left_x, map_left_y, map_right_x, map_right_y;  // For cv::remap (CV_16SC2 + CV_16UC1).

  // Computes rectification with cv::stereoRectify (zero disparity, alpha as given: 0 keeps only
  // valid pixels) and the remap tables.
  static RectifiedStereo Compute(const StereoCalibration& calibration, double alpha = 0.0);

  cv::Matx33d K() const { return {f, 0, cx, 0, f, cy, 0, 0, 1}; }
  // 4x4 rigid transform taking rectified-left coordinates to original-left coordinates.
  cv::Matx44d LeftFromLeftRect() const;

  void RectifyLeft(const cv::Mat& image, cv::Mat* rectified) const;
  void RectifyRight(const cv::Mat& image, cv::Mat* rectified) const;
  void Rectify(const cv::Mat& left, const cv::Mat& right, cv::Mat* left_rect,
               cv::Mat* right_rect) const {
    RectifyLeft(left, left_rect);
    RectifyRight(right, right_rect);
  }
};

}  // namespace aerograsp
