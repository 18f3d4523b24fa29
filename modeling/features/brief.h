// BRIEF: Binary Robust Independent Elementary Features (Calonder, Lepetit, Strecha, Fua, ECCV
// 2010), written for aerograsp as a descriptor-only cv::Feature2D.
//
// The image is smoothed once (Gaussian, `smoothing_kernel` x `smoothing_kernel`, sigma
// `smoothing_sigma`; the paper's 9x9, sigma 2). Around each keypoint (position rounded to the
// pixel) a square patch of side S = `patch_size` is compared at 8 * `bytes` fixed point pairs
// (x_i, y_i): bit i is 1 when smoothed(p + x_i) < smoothed(p + y_i). The pairs are the paper's
// "G II" pattern: both points drawn i.i.d. from an isotropic Gaussian around the centre with
// sigma^2 = S^2 / 25, redrawn when outside the patch, from a cv::RNG with a fixed seed, so the
// pattern (and therefore every descriptor) is identical across runs, builds and machines.
//
// BRIEF describes a patch as it lies in the image: it uses neither the keypoint's orientation nor
// its size. That is the point of the comparison with rBRIEF (ORB): BRIEF fails under in-plane
// rotation and scale change. Keypoints closer than S/2 pixels to the image border are removed
// by `compute` (patch fully inside; as with any OpenCV descriptor, the keypoint vector is filtered
// in place). Descriptors are CV_8U rows of `bytes` bytes, matched with cv::NORM_HAMMING.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

namespace aerograsp {

struct BriefOptions {
  // Side of the square patch the test points lie in, pixels (S).
  int patch_size = 48;
  // Descriptor length in bytes (16, 32 or 64: 128, 256 or 512 tests).
  int bytes = 32;
  // Gaussian pre-smoothing: odd kernel size and sigma, pixels.
  int smoothing_kernel = 9;
  double smoothing_sigma = 2.0;
  // Seed of the test-pair pattern.
  uint64_t seed = 0x42524945u;

  bool Check(std::string* error) const;
};

class BriefDescriptor : public cv::Feature2D {
 public:
  // Throws Error when the options do not Check.
  explicit BriefDescriptor(const BriefOptions& options = BriefOptions());
  static cv::Ptr<BriefDescriptor> create(const BriefOptions& options = BriefOptions());

  // Descriptor only: `useProvidedKeypoints` must be true (compute()); detect() throws Error.
  void detectAndCompute(cv::InputArray image, cv::InputArray mask,
                        std::vector<cv::KeyPoint>& keypoints, cv::OutputArray descriptors,
                        bool useProvidedKeypoints = false) override;

  int descriptorSize() const override { return options_.bytes; }
  int descriptorType() const override { return CV_8U; }
  int defaultNorm() const override { return cv::NORM_HAMMING; }
  cv::String getDefaultName() const override { return "aerograsp.BRIEF"; }

  const BriefOptions& options() const { return options_; }
  // The test pairs, offsets from the patch centre: pairs()[2i] and pairs()[2i+1] form test i.
  const std::vector<cv::Point>& pairs() const { return pairs_; }

 private:
  BriefOptions options_;
  std::vector<cv::Point> pairs_;
};

}  // namespace aerograsp
