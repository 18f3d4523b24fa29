// Exchangeable feature detectors and descriptors.
//
// A feature type is written "DETECTOR+DESCRIPTOR" (e.g. "fast+sift", "orb+orb"); a single name
// ("sift") means the same detector and descriptor. Both halves come from one factory table that is
// open for more: OpenCV's FAST, ORB, SIFT, AKAZE, BRISK and GFTT detectors and ORB (rBRIEF), SIFT,
// AKAZE and BRISK descriptors are registered here; the project's own BRIEF, SURF and DAISY register
// through `RegisterDetector` / `RegisterDescriptor`. The "sift" descriptor is OpenCV's with the
// SIFT detector and the project's single-scale SIFT descriptor (sift_fast.h, the same
// descriptors, several times cheaper) with every other detector.
//
// `FeatureExtractor::Extract` detects inside an optional region of interest, keeps at most
// `max_features` keypoints with a spatially even selection (strongest per grid cell first), fills
// in a keypoint orientation where the detector has none (intensity centroid, as ORB does) and
// computes descriptors. Any detector works with any descriptor: keypoints are normalised
// (octave/class id) before a descriptor of another family computes on them.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include "io/model.h"

namespace aerograsp {

class OptionRegistry;

struct FeatureOptions {
  // Feature type, "DETECTOR+DESCRIPTOR".
  std::string type = "orb+orb";
  // Most keypoints kept per image (spatially even selection).
  int max_features = 2000;
  // Grid used for the even selection (cells across the image width; rows follow the aspect).
  int grid_cells = 8;
  // FAST / ORB / BRISK corner threshold (intensity levels).
  int fast_threshold = 20;
  // ORB / SURF pyramid: levels and scale factor.
  int pyramid_levels = 8;
  double pyramid_scale = 1.2;
  // SIFT contrast threshold.
  double sift_contrast = 0.03;
  // AKAZE detector response threshold.
  double akaze_threshold = 0.0008;
  // SURF Hessian threshold (when built with SURF).
  double surf_hessian = 300;

  bool Check(std::string* error) const;
  void Register(OptionRegistry* registry);

  std::string detector() const;    // Part before '+'.
  std::string descriptor() const;  // Part after '+' (or the whole name).

  // The model file's record of this configuration, and back.
  FeatureConfig ToConfig() const;
  static FeatureOptions FromConfig(const FeatureConfig& config);
};

using FeatureFactory = std::function<cv::Ptr<cv::Feature2D>(const FeatureOptions&)>;
// Adds a detector/descriptor to the factory table (replaces one of the same name).
void RegisterDetector(const std::string& name, FeatureFactory factory);
void RegisterDescriptor(const std::string& name, FeatureFactory factory);
std::vector<std::string> DetectorNames();
std::vector<std::string> DescriptorNames();

class FeatureExtractor {
 public:
  // Throws Error for unknown names or invalid options.
  explicit FeatureExtractor(const FeatureOptions& options);

  const FeatureOptions& options() const { return options_; }
  bool binary() const { return norm_type_ == cv::NORM_HAMMING; }
  int norm_type() const { return norm_type_; }  // cv::NORM_HAMMING or cv::NORM_L2.

  // Detects and describes in `gray` (CV_8UC1) inside `roi` (empty = whole image). Keypoints are in
  // full-image coordinates. Thread-safe.
  void Extract(const cv::Mat& gray, const cv::Rect& roi, std::vector<cv::KeyPoint>* keypoints,
               cv::Mat* descriptors) const;

 private:
  FeatureOptions options_;
  cv::Ptr<cv::Feature2D> detector_;
  cv::Ptr<cv::Feature2D> descriptor_;
  bool same_family_ = false;
  bool needs_orientation_ = false;
  int norm_type_ = cv::NORM_HAMMING;
};

// Keeps at most `max_count` keypoints, spread over a grid of `cells` columns: each cell's strongest
// first, then the strongest of the rest. Stable and deterministic.
void SelectEvenly(std::vector<cv::KeyPoint>* keypoints, const cv::Size& image_size, int cells,
                  int max_count);

}  // namespace aerograsp
