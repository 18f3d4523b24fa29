// A fast SIFT descriptor for the keypoints of a single-scale detector (FAST, GFTT, ...), written
// for aerograsp as a descriptor-only cv::Feature2D. Its descriptors are interchangeable with those
// of cv::SIFT::compute on the same keypoints (octave 0): a model built with one can be matched
// with the other. It is what the factory's "sift" descriptor is when the detector is not SIFT
// itself ("fast+sift", "gftt+sift", "orb+sift"; "sift+sift" keeps OpenCV's detectAndCompute).
//
// The descriptor is Lowe's (IJCV 2004, section 6): around the keypoint, a square window rotated
// to the keypoint's orientation is divided into 4 x 4 cells; every image sample in it adds its
// gradient magnitude, weighted by a Gaussian of sigma half the window width, to an 8-bin
// histogram of gradient orientations (relative to the keypoint's) by trilinear interpolation
// between the neighbouring cells and orientation bins. The 128 values are normalised to unit
// length, clamped at 0.2 and normalised again.
//
// Conventions, all those of OpenCV 4's SIFT, so that the numbers agree with cv::SIFT::compute:
// - Image: the grey image (8-bit; colour is converted to grey) blurred to SIFT's base scale
//   `sigma` (1.6) on the assumption that it already carries 0.5 px of blur, i.e. by a Gaussian of
//   sigma sqrt(1.6^2 - 0.5^2) = 1.52 (13 taps, reflect-101 border at the image border): this is
//   level 0 of octave 0 of cv::SIFT's pyramid, the level its octave-0 keypoints are described in.
//   Only the pixels the patches reach are blurred (the bounding box of the patches), and no
//   other pyramid level is built.
// - Gradient: central differences with y pointing up, dx = I(x+1, y) - I(x-1, y),
//   dy = I(x, y-1) - I(x, y+1); magnitude sqrt(dx^2 + dy^2) and orientation cv::fastAtan2(dy, dx)
//   in degrees. Computed once per pixel of the bounding box, not once per sample and keypoint.
//   Pixels on the outermost image row or column have no gradient and contribute nothing.
// - Geometry: the keypoint position is rounded to the nearest pixel; with s = size / 2, a cell is
//   3 s pixels wide and the samples are the pixels within round(3 s sqrt(2) (4 + 1) / 2) of the
//   centre (size 7: cells of 10.5 px, radius 37 px) that fall inside the rotated 4 x 4 window
//   (one cell of margin for the interpolation). The Gaussian weight depends on the sample's
//   offset only, so it is tabulated once per keypoint size.
// - Orientation: `angle` in degrees in image coordinates (y down), as cv::KeyPoint and OpenCV's
//   detectors report it; cv::SIFT describes at 360 - angle in its y-up gradient frame, as here.
// - Layout: element (row * 4 + column) * 8 + bin, rows and columns of the rotated window, bin b
//   covering gradient orientations b * 45 degrees relative to the keypoint's.
// - Output: CV_32F rows of 128 values, the unit vector scaled by 512, rounded and saturated to
//   [0, 255] (the integers cv::SIFT stores as floats; their norm is about 512). NORM_L2.
// Every keypoint is kept (as cv::SIFT::compute does); keypoints must have octave 0 (the detector
// of a single-scale image: FeatureExtractor sets it), otherwise compute throws Error, because
// cv::SIFT would describe them in another pyramid level.
//
// What differs from cv::SIFT::compute is only the order (and, for the weight table, the
// precision) of the floating-point operations, so a few elements may round to a neighbouring
// integer: sift_fast_test measures the cosine similarity to OpenCV's descriptors on photographs
// (mean 0.99999999, 99.998% identical elements) and the matching score of both.
//
// Speed: per sample, one table weight, a rotation and the trilinear accumulation, in vectorised
// chunks (`aerograsp bench features CAPTURE --sift-descriptor` compares it with OpenCV's).
// compute() is thread-safe; each thread keeps its image buffers (three float planes of the
// bounding box, about 11 MB at 1280x720) from one call to the next, which saves the page faults
// of fresh allocations on every frame.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

namespace aerograsp {

struct SiftFastOptions {
  // Scale of the level the descriptor is computed in (cv::SIFT's `sigma`); the input is assumed to
  // carry 0.5 px of blur already.
  double sigma = 1.6;
  // Describes the keypoints in parallel (cv::parallel_for_). Off by default: the stereo pipeline
  // already describes the left and right images in parallel.
  bool parallel = false;

  bool Check(std::string* error) const;
};

class SiftFastDescriptor : public cv::Feature2D {
 public:
  // Throws Error when the options do not Check.
  explicit SiftFastDescriptor(const SiftFastOptions& options = SiftFastOptions());
  static cv::Ptr<SiftFastDescriptor> create(const SiftFastOptions& options = SiftFastOptions());

  // Descriptor only: `useProvidedKeypoints` must be true (compute()); detect() throws Error.
  // A non-empty mask removes the keypoints outside it (as cv::SIFT does).
  void detectAndCompute(cv::InputArray image, cv::InputArray mask,
                        std::vector<cv::KeyPoint>& keypoints, cv::OutputArray descriptors,
                        bool useProvidedKeypoints = false) override;

  int descriptorSize() const override { return 128; }
  int descriptorType() const override { return CV_32F; }
  int defaultNorm() const override { return cv::NORM_L2; }
  cv::String getDefaultName() const override { return "aerograsp.SIFT_FAST"; }

  const SiftFastOptions& options() const { return options_; }

 private:
  SiftFastOptions options_;
};

}  // namespace aerograsp
