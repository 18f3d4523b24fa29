// Stereo-filtered features: the "stable" features of one rectified stereo frame (paper §3.1).
//
// Features are detected and described in both rectified images; a left/right pair is kept only
// when it fits the stereo geometry: the same row within `max_row_diff_px`, a disparity inside the
// range given by the near/far depth limits, Lowe's ratio test among the candidates of that band,
// and mutual best match. Kept pairs are triangulated in the rectified left camera frame
// (`point_in_cam`). The same filter serves the modeling stage and the online detector.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "io/rectify.h"
#include "modeling/features/features.h"

namespace aerograsp {

class OptionRegistry;

struct StereoMatchOptions {
  // Largest |y_left - y_right| after rectification, px.
  double max_row_diff_px = 2.0;
  // Depth range that stereo pairs may have, metres (sets the disparity range).
  double min_depth_m = 0.15;
  double max_depth_m = 3.0;
  // Lowe ratio: best distance must be below ratio * second best within the band.
  double ratio = 0.8;
  // Largest descriptor distance accepted: Hamming bits for binary descriptors, as a fraction of
  // the descriptor norm (L2 on unit-normalised vectors) otherwise.
  double max_hamming = 80;
  double max_l2 = 0.7;
  // Keep only mutual best matches.
  bool mutual = true;
  // Refine the pixels of the kept pairs of detectors without sub-pixel positions (FAST, ORB,
  // GFTT, BRISK) with cv::cornerSubPix after matching (pairs that then break the row/disparity
  // limits are dropped); `left_keypoints` keep their detected positions.
  bool subpixel = true;

  bool Check(std::string* error) const;
  void Register(OptionRegistry* registry);
};

// The stable features of one frame. All vectors have one entry per kept stereo pair.
struct StereoFeatures {
  std::vector<cv::Point2f> left_px;           // Rectified left pixel.
  std::vector<cv::Point2f> right_px;          // Rectified right pixel.
  std::vector<float> size;                    // Keypoint size (left).
  std::vector<Eigen::Vector3d> point_in_cam;  // Triangulated, rectified left camera frame.
  cv::Mat descriptors;                        // Left descriptors, one row per pair.
  cv::Mat right_descriptors;                  // Right descriptors, one row per pair.
  int num_left = 0;                           // Keypoints detected in each image before the filter.
  int num_right = 0;
  std::vector<cv::KeyPoint> left_keypoints;   // All left keypoints, kept or not.
  cv::Mat left_keypoint_descriptors;          // Their descriptors, one row per left keypoint.
  std::vector<int> left_index;                // Per pair: its row in left_keypoints.
  std::vector<cv::KeyPoint> right_keypoints;  // The same for the right image.
  cv::Mat right_keypoint_descriptors;
  std::vector<int> right_index;
  // Sub-pixel refinement left for later (ComputeStereoFeatures with `defer_subpixel`): one flag
  // per pair, 1 once RefineStereoPairs refined it, 2 when its disparity was also aligned
  // (`refine_disparity`). Empty when nothing is pending.
  std::vector<uint8_t> refined;

  size_t size_pairs() const { return left_px.size(); }
};

struct StereoTimings {
  double features_ms = 0;  // Detection + description, both images.
  double matching_ms = 0;  // Stereo matching and filtering.
};

// Matches already extracted left/right features under the stereo constraints.
StereoFeatures MatchStereo(const std::vector<cv::KeyPoint>& left_kp, const cv::Mat& left_desc,
                           const std::vector<cv::KeyPoint>& right_kp, const cv::Mat& right_desc,
                           const RectifiedStereo& rectified, const StereoMatchOptions& options,
                           int norm_type);

// Extracts features in both rectified grey images (ExtractBoth; inside `roi` of the left image,
// the right search region widened left by the largest disparity) and matches them.
// With `defer_subpixel` the sub-pixel refinement (options.subpixel, integer detectors) is not
// done here: `refined` flags every pair as pending, and RefineStereoPairs refines the pairs a
// caller actually uses (the detector: those matched to the model, a fraction of all pairs).
StereoFeatures ComputeStereoFeatures(const cv::Mat& left_rect_gray, const cv::Mat& right_rect_gray,
                                     const RectifiedStereo& rectified,
                                     const FeatureExtractor& extractor,
                                     const StereoMatchOptions& options, const cv::Rect& roi = {},
                                     StereoTimings* timings = nullptr, bool defer_subpixel = false);

// Refines the pending pairs among `indices` in place (both pixels with cv::cornerSubPix, then
// triangulated again); a pair the refinement would move out of the row or disparity limits keeps
// its detected pixels. Pairs already refined, or nothing pending, are left as they are.
// With `refine_disparity` the disparity is then refined to sub-pixel precision by matching the
// image patches along the row (1D Lucas-Kanade, 7x7); the left pixel becomes the mean of the two
// corners' positions in the left image and the right one is placed at that disparity. Each
// corner is located independently to about a third of a pixel, so their difference, the
// disparity, is far noisier than the patch alignment (measured on rendered views: the pairs'
// distance to the true surface, median 3.5 mm without, 0.8 mm with).
void RefineStereoPairs(const cv::Mat& left_rect_gray, const cv::Mat& right_rect_gray,
                       const RectifiedStereo& rectified, const StereoMatchOptions& options,
                       const std::vector<int>& indices, StereoFeatures* features,
                       bool refine_disparity = false);

// Extracts the features of both images at once (one worker per image on OpenCV's thread pool;
// the same keypoints and descriptors as two calls in a row).
void ExtractBoth(const FeatureExtractor& extractor, const cv::Mat& left, const cv::Rect& left_roi,
                 const cv::Mat& right, const cv::Rect& right_roi,
                 std::vector<cv::KeyPoint>* left_keypoints, cv::Mat* left_descriptors,
                 std::vector<cv::KeyPoint>* right_keypoints, cv::Mat* right_descriptors);

// Descriptor distance in the units of StereoMatchOptions (bits, or L2).
double DescriptorDistance(const cv::Mat& a, const cv::Mat& b, int norm_type);

// Hamming distance of two binary descriptors of `bytes` bytes (hardware popcount where the CPU
// has one; the same bits as cv::norm(NORM_HAMMING), without its per-call cost). Defined with the
// detector's brute-force matcher in hamming.cc.
int HammingDistance(const uint8_t* a, const uint8_t* b, int bytes);

}  // namespace aerograsp
