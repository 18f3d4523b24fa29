#include "modeling/features/sift_fast.h"

#include <algorithm>
#include <cfloat>
#include <cmath>

#include <opencv2/core/hal/hal.hpp>
#include <opencv2/imgproc.hpp>

#include "io/error.h"

namespace aerograsp {
namespace {

constexpr int kCells = 4;                               // Spatial cells per side (Lowe's d).
constexpr int kBins = 8;                                // Orientation bins (Lowe's n).
constexpr float kCellFactor = 3.f;                      // Cell width in units of the scale s.
constexpr float kClamp = 0.2f;                          // Clamp of the unit vector's elements.
constexpr float kOutputScale = 512.f;                   // Unit vector to integer levels.
constexpr int kRowStride = (kCells + 2) * (kBins + 2);  // Padded histogram: one cell/bin margin.
constexpr int kCellStride = kBins + 2;
constexpr int kHistLength = (kCells + 2) * kRowStride;
constexpr int kChunk = 64;  // Samples whose weights are computed before they are accumulated.
constexpr int kCopies = 4;  // Copies of the accumulator used in turn (a power of two).
constexpr int kAccBins = kBins + 1;  // Orientation bins of a quad accumulator (bin 8 = bin 0).
constexpr int kAccLength = (kCells + 1) * (kCells + 1) * kAccBins * 4;

// Sample window of one keypoint size: cell width, radius and the Gaussian weight per offset.
struct Window {
  float cell = 0;
  int radius = 0;
  std::vector<float> weight;  // (2 radius + 1)^2, row-major, centre at (radius, radius).
};

// cv::SIFT's sample radius, clipped to the image diagonal.
int WindowRadius(float size, const cv::Size& image) {
  const float cell = kCellFactor * size * 0.5f;
  const int radius = cvRound(cell * 1.4142135623730951f * (kCells + 1) * 0.5f);
  return std::min(radius, static_cast<int>(std::sqrt(double(image.width) * image.width +
                                                     double(image.height) * image.height)));
}

Window MakeWindow(float size, const cv::Size& image) {
  Window w;
  w.cell = kCellFactor * size * 0.5f;
  w.radius = WindowRadius(size, image);
  const int side = 2 * w.radius + 1;
  w.weight.resize(static_cast<size_t>(side) * side);
  // exp(-(x^2 + y^2) / (2 sigma^2)) with x, y in cells and sigma = kCells / 2 cells; rotation
  // keeps the distance, so the weight depends on the pixel offset only.
  const double scale = -1.0 / (kCells * kCells * 0.5 * double(w.cell) * w.cell);
  for (int i = -w.radius; i <= w.radius; ++i) {
    for (int j = -w.radius; j <= w.radius; ++j) {
      w.weight[static_cast<size_t>((i + w.radius) * side + j + w.radius)] =
          static_cast<float>(std::exp((i * i + j * j) * scale));
    }
  }
  return w;
}

// Gradient magnitude and orientation (in bins, [0, kBins]) of the blurred image over a box.
struct Gradients {
  cv::Rect box;  // Image coordinates of the planes' (0, 0).
  cv::Mat magnitude, orientation;
};

// Per-thread buffers kept from one call to the next: fresh megabyte-sized allocations cost more
// in page faults than the blur itself.
struct Scratch {
  std::vector<float> blurred, magnitude, orientation, dx, dy;
};

cv::Mat Plane(std::vector<float>* buffer, const cv::Size& size) {
  const size_t n = static_cast<size_t>(size.area());
  if (buffer->size() < n) buffer->resize(n);
  return cv::Mat(size, CV_32F, buffer->data());
}

// The box of pixels whose gradient some keypoint's window reaches (inside the image's interior).
cv::Rect GradientBox(const std::vector<cv::KeyPoint>& keypoints, const std::vector<int>& radius,
                     const cv::Size& image) {
  int x0 = image.width, y0 = image.height, x1 = -1, y1 = -1;
  for (size_t k = 0; k < keypoints.size(); ++k) {
    const int cx = cvRound(keypoints[k].pt.x), cy = cvRound(keypoints[k].pt.y), r = radius[k];
    x0 = std::min(x0, cx - r);
    y0 = std::min(y0, cy - r);
    x1 = std::max(x1, cx + r);
    y1 = std::max(y1, cy + r);
  }
  x0 = std::max(x0, 1);
  y0 = std::max(y0, 1);
  x1 = std::min(x1, image.width - 2);
  y1 = std::min(y1, image.height - 2);
  if (x1 < x0 || y1 < y0) return cv::Rect();
  return cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1);
}

Gradients ComputeGradients(const cv::Mat& gray, const cv::Rect& box, double sigma,
                           Scratch* scratch) {
  Gradients g;
  g.box = box;
  // Blur the box plus one pixel (for the central differences). The header without a parent
  // makes the filter read real neighbours inside `gray` and reflect at `gray`'s own border, even
  // when `gray` is a view into a larger image, as cv::SIFT's private float copy does.
  const cv::Rect blur_box(box.x - 1, box.y - 1, box.width + 2, box.height + 2);
  const cv::Mat own(gray.rows, gray.cols, gray.type(), gray.data, gray.step);
  const float sig = std::sqrt(std::max(float(sigma * sigma) - 0.25f, 0.01f));
  const int ksize = cvRound(sig * 4 * 2 + 1) | 1;  // cv::GaussianBlur's choice for float images.
  const cv::Mat kernel = cv::getGaussianKernel(ksize, sig, CV_32F);
  cv::Mat blurred = Plane(&scratch->blurred, blur_box.size());
  cv::sepFilter2D(own(blur_box), blurred, CV_32F, kernel, kernel, cv::Point(-1, -1), 0,
                  cv::BORDER_REFLECT_101);

  g.magnitude = Plane(&scratch->magnitude, box.size());
  g.orientation = Plane(&scratch->orientation, box.size());
  scratch->dx.resize(static_cast<size_t>(box.width));
  scratch->dy.resize(static_cast<size_t>(box.width));
  float* dx = scratch->dx.data();
  float* dy = scratch->dy.data();
  const float to_bins = kBins / 360.f;
  for (int y = 0; y < box.height; ++y) {
    const float* up = blurred.ptr<float>(y) + 1;
    const float* mid = blurred.ptr<float>(y + 1) + 1;
    const float* down = blurred.ptr<float>(y + 2) + 1;
    for (int x = 0; x < box.width; ++x) {
      dx[x] = mid[x + 1] - mid[x - 1];
      dy[x] = up[x] - down[x];
    }
    float* ori = g.orientation.ptr<float>(y);
    cv::hal::fastAtan2(dy, dx, ori, box.width, true);
    cv::hal::magnitude32f(dx, dy, g.magnitude.ptr<float>(y), box.width);
    for (int x = 0; x < box.width; ++x) ori[x] *= to_bins;
  }
  return g;
}

// Exact test of one sample's membership of the window (the same float operations as Describe).
inline bool InWindow(int j, float cos_t, float sin_t, float i_sin, float i_cos) {
  const float rbin = (j * sin_t + i_cos) + (kCells / 2 - 0.5f);
  const float cbin = (j * cos_t - i_sin) + (kCells / 2 - 0.5f);
  return rbin > -1 && rbin < kCells && cbin > -1 && cbin < kCells;
}

// Narrows [jmin, jmax] to the j with a * j in (lo, hi), widened by one for rounding; `inverse`
// is 1 / a (0 when a is 0: then every j or none).
void Slab(float inverse, float lo, float hi, int* jmin, int* jmax) {
  if (inverse == 0) {
    if (!(lo < 0 && hi > 0)) *jmax = *jmin - 1;
    return;
  }
  float u = lo * inverse, v = hi * inverse;
  if (u > v) std::swap(u, v);
  u = std::max(u, static_cast<float>(*jmin));
  v = std::min(v, static_cast<float>(*jmax));
  *jmin = std::max(*jmin, cvFloor(u) - 1);
  *jmax = std::min(*jmax, cvCeil(v) + 1);
}

void Describe(const Gradients& g, const cv::Size& image, const cv::KeyPoint& kp, const Window& w,
              float* out) {
  const cv::Point pt(cvRound(kp.pt.x), cvRound(kp.pt.y));
  // cv::SIFT's convention; angles outside [0, 360) are wrapped first.
  const float kp_angle = kp.angle >= 0 && kp.angle < 360
                             ? kp.angle
                             : static_cast<float>(kp.angle - 360.0 * std::floor(kp.angle / 360.0));
  float angle = 360.f - kp_angle;
  if (std::abs(angle - 360.f) < FLT_EPSILON || angle >= 360.f) angle = 0.f;
  const float cos_t = std::cos(angle * static_cast<float>(CV_PI / 180)) / w.cell;
  const float sin_t = std::sin(angle * static_cast<float>(CV_PI / 180)) / w.cell;
  const float angle_bins = angle * (kBins / 360.f);
  const int radius = w.radius, side = 2 * radius + 1;

  // Accumulator per quad of neighbouring cells (the 2 x 2 cells a sample is interpolated into):
  // acc[quad][bin][k], k the cell of the quad; four copies used in turn so that neighbouring
  // samples, which mostly hit the same bins, do not wait for one another's additions.
  alignas(32) float acc[kCopies * kAccLength] = {};
  // Sample rows and columns: the window, inside the image's interior.
  const int i_lo = std::max(-radius, 1 - pt.y), i_hi = std::min(radius, image.height - 2 - pt.y);
  const int j_lo = std::max(-radius, 1 - pt.x), j_hi = std::min(radius, image.width - 2 - pt.x);
  const float half = kCells / 2.f + 0.5f;  // |rotated offset| < 2.5 cells.
  const float inv_sin = std::abs(sin_t) > 1e-9f ? 1.f / sin_t : 0.f;
  const float inv_cos = std::abs(cos_t) > 1e-9f ? 1.f / cos_t : 0.f;
  for (int i = i_lo; i <= i_hi; ++i) {
    const float i_sin = i * sin_t, i_cos = i * cos_t;
    int jmin = j_lo, jmax = j_hi;
    Slab(inv_sin, -half - i_cos, half - i_cos, &jmin, &jmax);
    Slab(inv_cos, -half + i_sin, half + i_sin, &jmin, &jmax);
    while (jmin <= jmax && !InWindow(jmin, cos_t, sin_t, i_sin, i_cos)) ++jmin;
    while (jmin <= jmax && !InWindow(jmax, cos_t, sin_t, i_sin, i_cos)) --jmax;
    if (jmin > jmax) continue;

    const int gy = pt.y + i - g.box.y, gx = pt.x - g.box.x;
    const float* __restrict mag = g.magnitude.ptr<float>(gy) + gx;
    const float* __restrict ori = g.orientation.ptr<float>(gy) + gx;
    const float* __restrict weight =
        w.weight.data() + static_cast<size_t>(i + radius) * side + radius;
    // Chunks of samples: the weights in vectorisable loops, then the accumulation.
    for (int j0 = jmin; j0 <= jmax; j0 += kChunk) {
      const int count = std::min(kChunk, jmax - j0 + 1);
      alignas(32) int index[kChunk];
      alignas(32) float cell_weight[kChunk][4];  // Magnitude x weight x bilinear, per quad cell.
      alignas(32) float upper[kChunk];           // Share of the upper orientation bin.
      for (int t = 0; t < count; ++t) {
        const int j = j0 + t;
        // Histogram coordinates, shifted by one for the padding: in [0, kCells + 1].
        const float rbin = (j * sin_t + i_cos) + (kCells / 2 + 0.5f);
        const float cbin = (j * cos_t - i_sin) + (kCells / 2 + 0.5f);
        const float obin = ori[j] - angle_bins + kBins;  // In (0, 2 kBins].
        const int r0 = std::min(static_cast<int>(rbin), kCells);
        const int c0 = std::min(static_cast<int>(cbin), kCells);
        const int o0 = static_cast<int>(obin);
        const float fr = rbin - r0, fc = cbin - c0;
        const float m = mag[j] * weight[j];
        const float v_r1 = m * fr, v_r0 = m - v_r1;
        cell_weight[t][3] = v_r1 * fc;
        cell_weight[t][2] = v_r1 - cell_weight[t][3];
        cell_weight[t][1] = v_r0 * fc;
        cell_weight[t][0] = v_r0 - cell_weight[t][1];
        upper[t] = obin - o0;
        index[t] = ((r0 * (kCells + 1) + c0) * kAccBins + (o0 & (kBins - 1))) * 4;
      }
      // Sample t goes to copy t % kCopies.
      const auto add = [&](float* a, int t) {
        const float fo = upper[t];
        for (int k = 0; k < 4; ++k) {
          const float hi = cell_weight[t][k] * fo;
          a[k] += cell_weight[t][k] - hi;
          a[4 + k] += hi;
        }
      };
      int t = 0;
      for (; t + kCopies <= count; t += kCopies) {
        for (int c = 0; c < kCopies; ++c) add(acc + c * kAccLength + index[t + c], t + c);
      }
      for (int c = 0; t < count; ++t, ++c) add(acc + c * kAccLength + index[t], t);
    }
  }

  for (int c = 1; c < kCopies; ++c) {
    for (int k = 0; k < kAccLength; ++k) acc[k] += acc[c * kAccLength + k];
  }
  // Spread the quads onto the padded histogram.
  float hist[kHistLength] = {};
  for (int r = 0; r <= kCells; ++r) {
    for (int c = 0; c <= kCells; ++c) {
      const float* a = acc + (r * (kCells + 1) + c) * kAccBins * 4;
      float* h = hist + r * kRowStride + c * kCellStride;
      for (int o = 0; o < kAccBins; ++o) {
        h[o] += a[o * 4];
        h[kCellStride + o] += a[o * 4 + 1];
        h[kRowStride + o] += a[o * 4 + 2];
        h[kRowStride + kCellStride + o] += a[o * 4 + 3];
      }
    }
  }
  // Orientation bins are circular: fold the margin bin back; drop the spatial margin.
  float raw[kCells * kCells * kBins];
  for (int r = 0; r < kCells; ++r) {
    for (int c = 0; c < kCells; ++c) {
      float* h = hist + (r + 1) * kRowStride + (c + 1) * kCellStride;
      h[0] += h[kBins];
      h[1] += h[kBins + 1];
      std::copy(h, h + kBins, raw + (r * kCells + c) * kBins);
    }
  }
  constexpr int n = kCells * kCells * kBins;
  float norm2 = 0;
  for (int k = 0; k < n; ++k) norm2 += raw[k] * raw[k];
  const float threshold = std::sqrt(norm2) * kClamp;
  norm2 = 0;
  for (int k = 0; k < n; ++k) {
    raw[k] = std::min(raw[k], threshold);
    norm2 += raw[k] * raw[k];
  }
  const float scale = kOutputScale / std::max(std::sqrt(norm2), FLT_EPSILON);
  for (int k = 0; k < n; ++k) out[k] = cv::saturate_cast<uchar>(raw[k] * scale);
}

}  // namespace

bool SiftFastOptions::Check(std::string* error) const {
  if (!(sigma > 0.5 && sigma < 10)) {
    if (error) *error = "sift_fast.sigma must be in (0.5, 10) pixels";
    return false;
  }
  return true;
}

SiftFastDescriptor::SiftFastDescriptor(const SiftFastOptions& options) : options_(options) {
  std::string error;
  if (!options_.Check(&error)) throw Error("SIFT: " + error);
}

cv::Ptr<SiftFastDescriptor> SiftFastDescriptor::create(const SiftFastOptions& options) {
  return cv::makePtr<SiftFastDescriptor>(options);
}

void SiftFastDescriptor::detectAndCompute(cv::InputArray image_in, cv::InputArray mask,
                                          std::vector<cv::KeyPoint>& keypoints,
                                          cv::OutputArray descriptors, bool use_provided) {
  if (!use_provided) {
    throw Error(
        "the fast SIFT descriptor describes given keypoints: pair it with a detector "
        "(e.g. fast+sift)");
  }
  cv::Mat gray = image_in.getMat();
  if (gray.empty()) throw Error("SIFT: empty image");
  if (gray.channels() == 3) cv::cvtColor(gray, gray, cv::COLOR_BGR2GRAY);
  if (gray.channels() == 4) cv::cvtColor(gray, gray, cv::COLOR_BGRA2GRAY);
  if (gray.type() != CV_8UC1) throw Error("SIFT: the image must be 8-bit grey or colour");
  if (!mask.empty()) cv::KeyPointsFilter::runByPixelsMask(keypoints, mask.getMat());
  for (const cv::KeyPoint& kp : keypoints) {
    if ((kp.octave & 0xffff) != 0) {
      throw Error("SIFT: keypoint octave " + std::to_string(kp.octave) +
                  ": the fast descriptor describes single-scale keypoints (octave 0) only");
    }
    if (!(kp.size > 0)) throw Error("SIFT: keypoint size must be positive");
  }
  descriptors.create(static_cast<int>(keypoints.size()), descriptorSize(), CV_32F);
  if (keypoints.empty()) return;
  cv::Mat out = descriptors.getMat();

  // The gradient box covers every keypoint's window.
  std::vector<int> radius(keypoints.size());
  for (size_t k = 0; k < keypoints.size(); ++k) {
    radius[k] = WindowRadius(keypoints[k].size, gray.size());
  }
  const cv::Rect box = GradientBox(keypoints, radius, gray.size());
  if (box.empty()) {
    out.setTo(0);
    return;
  }
  thread_local Scratch scratch;
  const Gradients g = ComputeGradients(gray, box, options_.sigma, &scratch);

  // Keypoints grouped by size, one weight table per group (a single-scale detector: one group).
  std::vector<int> order(keypoints.size());
  for (size_t k = 0; k < order.size(); ++k) order[k] = static_cast<int>(k);
  // By size, then in bands of 32 rows from left to right: neighbouring windows overlap and are
  // still in the cache.
  const auto band = [&](int k) { return cvRound(keypoints[k].pt.y) >> 5; };
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    if (keypoints[a].size != keypoints[b].size) return keypoints[a].size < keypoints[b].size;
    if (band(a) != band(b)) return band(a) < band(b);
    return keypoints[a].pt.x < keypoints[b].pt.x;
  });
  for (size_t begin = 0; begin < order.size();) {
    size_t end = begin + 1;
    while (end < order.size() && keypoints[order[end]].size == keypoints[order[begin]].size) ++end;
    const Window w = MakeWindow(keypoints[order[begin]].size, gray.size());
    const auto describe = [&](const cv::Range& range) {
      for (int k = range.start; k < range.end; ++k) {
        const int index = order[begin + k];
        Describe(g, gray.size(), keypoints[index], w, out.ptr<float>(index));
      }
    };
    const cv::Range range(0, static_cast<int>(end - begin));
    if (options_.parallel) {
      cv::parallel_for_(range, describe);
    } else {
      describe(range);
    }
    begin = end;
  }
}

}  // namespace aerograsp
