// DAISY (Tola, Lepetit, Fua, CVPR 2008 / PAMI 2010), written for aerograsp as a descriptor-only
// cv::Feature2D.
//
// Per image: the grey image (scaled to [0, 1]) is smoothed with a Gaussian of `initial_sigma`,
// its gradient taken by central differences, and split into `orientations` (8) oriented
// gradient maps G_o = max(0, cos(theta_o) dI/dx + sin(theta_o) dI/dy), theta_o = 2 pi o / 8. Each
// map is convolved with Gaussians of increasing sigma, one level per ring (3 levels): ring i
// (i = 1..rings) lies at radius R i / rings and uses sigma R i / (2 rings) (2.5, 5, 7.5 for
// R = 15), each level obtained from the previous one by the incremental Gaussian.
//
// Per keypoint: 1 + rings * ring_points = 25 histograms of 8 values (200 dimensions): the centre,
// read from the first level, and `ring_points` (8) points equally spaced on every ring, read from
// that ring's level by bilinear interpolation (clamped at the image border). The grid and the
// histograms are rotated to the keypoint's orientation (`angle`, degrees, image coordinates; a
// negative angle means 0): point j of a ring lies at angle + j 360 / ring_points, and histogram bin
// k holds the gradient energy at orientation angle + k 360 / orientations, interpolated linearly
// between the two nearest maps. Each histogram is normalised to unit length (the paper's partial
// normalisation; an empty histogram stays zero) and the whole vector is scaled to unit length.
// DAISY as published is a dense, fixed-scale descriptor: R is in pixels and does not follow the
// keypoint's size. Descriptors are CV_32F rows matched with cv::NORM_L2.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

namespace aerograsp {

struct DaisyOptions {
  // Radius of the outermost ring R, pixels.
  double radius = 15;
  // Rings (and Gaussian levels), points per ring, and gradient orientations.
  int rings = 3;
  int ring_points = 8;
  int orientations = 8;
  // Gaussian applied to the image before the gradient, pixels.
  double initial_sigma = 0.5;

  bool Check(std::string* error) const;
  int dimension() const { return (1 + rings * ring_points) * orientations; }
};

class DaisyDescriptor : public cv::Feature2D {
 public:
  // Throws Error when the options do not Check.
  explicit DaisyDescriptor(const DaisyOptions& options = DaisyOptions());
  static cv::Ptr<DaisyDescriptor> create(const DaisyOptions& options = DaisyOptions());

  // Descriptor only: `useProvidedKeypoints` must be true (compute()); detect() throws Error.
  // Keeps every keypoint.
  void detectAndCompute(cv::InputArray image, cv::InputArray mask,
                        std::vector<cv::KeyPoint>& keypoints, cv::OutputArray descriptors,
                        bool useProvidedKeypoints = false) override;

  int descriptorSize() const override { return options_.dimension(); }
  int descriptorType() const override { return CV_32F; }
  int defaultNorm() const override { return cv::NORM_L2; }
  cv::String getDefaultName() const override { return "aerograsp.DAISY"; }

  const DaisyOptions& options() const { return options_; }

 private:
  DaisyOptions options_;
};

}  // namespace aerograsp
