// SURF: Speeded-Up Robust Features (Bay, Tuytelaars, Van Gool, ECCV 2006), written for aerograsp
// as a cv::Feature2D detector and descriptor.
//
// NOTE: SURF is patent-encumbered in some places. It is compiled only with the CMake option
// AEROGRASP_WITH_SURF (ON by default), which defines AEROGRASP_WITH_SURF for users of this
// library; turn it off where the patent applies and the "surf" feature names disappear.
//
// Detector. All filters work on one integral image of the 8-bit grey image (int32 sums, so
// images are limited to 8.4 megapixels). The Hessian is approximated by box filters of size
// L = 3 (2^(o+1) (l+1) + 1) for octave o and layer l (9, 15, 21, 27; 15, 27, 39, 51; ...),
// evaluated every `initial_step` * 2^o pixels. Responses are normalised by the filter area L^2
// and the blob response is det(H) = Dxx Dyy - (0.9 Dxy)^2 on intensities scaled to [0, 1],
// multiplied by 1e6 so that `hessian_threshold` reads like the usual values (100 .. 1000).
// Local maxima above the threshold in a 3x3x3 neighbourhood (x, y, layer) of the interior
// layers are refined by fitting a 3-D quadratic (position and scale), and rejected when the
// fitted offset is a whole sample step or more in any of the three. The box size L corresponds to a
// Gaussian of scale s = 1.2 L / 9; keypoints carry `size` = 2 s (the same measure as SIFT's
// keypoint size: twice the blob's sigma; on a Gaussian blob of sigma g the box filters peak at s =
// 0.7 g, a constant factor, so sizes stay proportional to the blob's), `response` = det(H),
// `octave` = o and `class_id` = the sign of the Laplacian (+1 when trace(H) > 0, a dark blob on a
// brighter surround, else -1).
//
// Orientation (unless `upright`): Haar wavelet responses of side 4s at the points of a grid of
// step s inside a circle of radius 6s, weighted by a Gaussian of sigma 2s; a window of 60 degrees
// slides round the circle in 5-degree steps and the longest summed (dx, dy) vector gives the
// angle, in degrees in image coordinates (x right, y down) like every OpenCV keypoint. Upright
// SURF (U-SURF) sets angle 0.
//
// Descriptor: a square of side 20s around the keypoint, rotated to its angle, split into 4x4
// subregions of 5x5 samples (spacing s); at each sample Haar responses of side 2s, turned into the
// keypoint's frame and weighted by a Gaussian of sigma 3.3s, add to the subregion's
// (sum dx, sum |dx|, sum dy, sum |dy|). The 64 values are normalised to unit length (CV_32F,
// cv::NORM_L2). On keypoints of another detector the scale is s = size / 2 (at least 1) and the
// orientation is SURF's own (recomputed), except in the upright variant. Box filters that reach
// over the image border sum only the part inside.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

namespace aerograsp {

struct SurfOptions {
  // Smallest det(H) (units above) for a keypoint.
  double hessian_threshold = 300;
  // Octaves (filter sizes double per octave).
  int octaves = 4;
  // Layers (filter sizes) per octave; maxima are searched in the interior layers.
  int layers = 4;
  // Sampling step of the first octave, pixels (doubles per octave).
  int initial_step = 1;
  // U-SURF: no orientation assignment, descriptor in image axes.
  bool upright = false;

  bool Check(std::string* error) const;
};

class Surf : public cv::Feature2D {
 public:
  // Throws Error when the options do not Check.
  explicit Surf(const SurfOptions& options = SurfOptions());
  static cv::Ptr<Surf> create(const SurfOptions& options = SurfOptions());

  // Detects (unless `useProvidedKeypoints`) and describes (when `descriptors` is not noArray()).
  // `mask` (CV_8U, non-zero = allowed) limits detection. Throws Error for an empty, non-8-bit or
  // too large image.
  void detectAndCompute(cv::InputArray image, cv::InputArray mask,
                        std::vector<cv::KeyPoint>& keypoints, cv::OutputArray descriptors,
                        bool useProvidedKeypoints = false) override;

  int descriptorSize() const override { return 64; }
  int descriptorType() const override { return CV_32F; }
  int defaultNorm() const override { return cv::NORM_L2; }
  cv::String getDefaultName() const override { return "aerograsp.SURF"; }

  const SurfOptions& options() const { return options_; }

 private:
  SurfOptions options_;
};

}  // namespace aerograsp
