#include "modeling/features/daisy.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "io/error.h"

namespace aerograsp {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Bilinear read of a CV_32F map, clamped to the border.
float Bilinear(const cv::Mat& m, double x, double y) {
  x = std::clamp(x, 0.0, m.cols - 1.0);
  y = std::clamp(y, 0.0, m.rows - 1.0);
  const int x0 = std::min(static_cast<int>(x), m.cols - 2 < 0 ? 0 : m.cols - 2);
  const int y0 = std::min(static_cast<int>(y), m.rows - 2 < 0 ? 0 : m.rows - 2);
  const int x1 = std::min(x0 + 1, m.cols - 1), y1 = std::min(y0 + 1, m.rows - 1);
  const double fx = x - x0, fy = y - y0;
  const float* r0 = m.ptr<float>(y0);
  const float* r1 = m.ptr<float>(y1);
  return static_cast<float>((1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x1]) +
                            fy * ((1 - fx) * r1[x0] + fx * r1[x1]));
}

}  // namespace

bool DaisyOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (!(radius >= 2 && radius <= 100)) return fail("daisy.radius must be in [2, 100] pixels");
  if (rings < 1 || rings > 8) return fail("daisy.rings must be in [1, 8]");
  if (ring_points < 1 || ring_points > 32) return fail("daisy.ring_points must be in [1, 32]");
  if (orientations < 2 || orientations > 32) return fail("daisy.orientations must be in [2, 32]");
  if (!(initial_sigma >= 0)) return fail("daisy.initial_sigma must be non-negative");
  return true;
}

DaisyDescriptor::DaisyDescriptor(const DaisyOptions& options) : options_(options) {
  std::string error;
  if (!options_.Check(&error)) throw Error("DAISY: " + error);
}

cv::Ptr<DaisyDescriptor> DaisyDescriptor::create(const DaisyOptions& options) {
  return cv::makePtr<DaisyDescriptor>(options);
}

void DaisyDescriptor::detectAndCompute(cv::InputArray image_in, cv::InputArray /*mask*/,
                                       std::vector<cv::KeyPoint>& keypoints,
                                       cv::OutputArray descriptors, bool use_provided) {
  if (!use_provided)
    throw Error("DAISY is a descriptor: pair it with a detector (e.g. fast+daisy)");
  cv::Mat image = image_in.getMat();
  if (image.empty()) throw Error("DAISY: empty image");
  if (image.channels() == 3) cv::cvtColor(image, image, cv::COLOR_BGR2GRAY);
  if (image.type() != CV_8UC1) throw Error("DAISY: expects an 8-bit grey or BGR image");
  const DaisyOptions& o = options_;
  const int dim = o.dimension();
  descriptors.create(static_cast<int>(keypoints.size()), dim, CV_32F);
  if (keypoints.empty()) return;

  // Only the part of the image the keypoints' grids reach is processed.
  const double reach = o.radius + 3.0 * o.radius / 2.0 + 2.0;
  float minx = 1e30f, miny = 1e30f, maxx = -1e30f, maxy = -1e30f;
  for (const cv::KeyPoint& kp : keypoints) {
    minx = std::min(minx, kp.pt.x);
    miny = std::min(miny, kp.pt.y);
    maxx = std::max(maxx, kp.pt.x);
    maxy = std::max(maxy, kp.pt.y);
  }
  const cv::Rect full(0, 0, image.cols, image.rows);
  const cv::Rect roi = cv::Rect(cv::Point(static_cast<int>(std::floor(minx - reach)),
                                          static_cast<int>(std::floor(miny - reach))),
                                cv::Point(static_cast<int>(std::ceil(maxx + reach)) + 1,
                                          static_cast<int>(std::ceil(maxy + reach)) + 1)) &
                       full;
  cv::Mat gray;
  image(roi).convertTo(gray, CV_32F, 1.0 / 255.0);
  if (o.initial_sigma > 0) cv::GaussianBlur(gray, gray, cv::Size(), o.initial_sigma);
  cv::Mat gx, gy;
  const cv::Mat kx = (cv::Mat_<float>(1, 3) << -0.5f, 0.f, 0.5f);
  cv::filter2D(gray, gx, CV_32F, kx, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
  cv::filter2D(gray, gy, CV_32F, kx.t(), cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);

  // levels[i][k]: orientation map k convolved to ring i's sigma.
  std::vector<std::vector<cv::Mat>> levels(
      static_cast<size_t>(o.rings), std::vector<cv::Mat>(static_cast<size_t>(o.orientations)));
  for (int k = 0; k < o.orientations; ++k) {
    const double t = 2 * kPi * k / o.orientations;
    cv::Mat g = std::cos(t) * gx + std::sin(t) * gy;
    g = cv::max(g, 0.0);
    double previous = 0;
    for (int i = 0; i < o.rings; ++i) {
      const double sigma = o.radius * (i + 1) / (2.0 * o.rings);
      const double inc = std::sqrt(sigma * sigma - previous * previous);
      cv::GaussianBlur(i == 0 ? g : levels[i - 1][k], levels[i][k], cv::Size(), inc, inc,
                       cv::BORDER_REPLICATE);
      previous = sigma;
    }
  }

  cv::Mat out = descriptors.getMat();
  std::vector<float> raw(static_cast<size_t>(o.orientations));
  for (size_t n = 0; n < keypoints.size(); ++n) {
    const cv::KeyPoint& kp = keypoints[n];
    const double angle = kp.angle >= 0 ? kp.angle * kPi / 180.0 : 0.0;
    // Orientation shift in map units: bin k reads orientation angle + k step.
    const double shift = angle / (2 * kPi) * o.orientations;
    const int shift0 = static_cast<int>(std::floor(shift));
    const float frac = static_cast<float>(shift - shift0);
    const double cx = kp.pt.x - roi.x, cy = kp.pt.y - roi.y;
    float* d = out.ptr<float>(static_cast<int>(n));
    int h = 0;
    auto histogram = [&](int level, double x, double y) {
      for (int k = 0; k < o.orientations; ++k) raw[k] = Bilinear(levels[level][k], x, y);
      float* bins = d + h * o.orientations;
      double norm = 0;
      for (int k = 0; k < o.orientations; ++k) {
        const int a = ((k + shift0) % o.orientations + o.orientations) % o.orientations;
        const int b = (a + 1) % o.orientations;
        bins[k] = (1 - frac) * raw[a] + frac * raw[b];
        norm += double(bins[k]) * bins[k];
      }
      if (norm > 1e-20) {
        const float f = static_cast<float>(1.0 / std::sqrt(norm));
        for (int k = 0; k < o.orientations; ++k) bins[k] *= f;
      }
      ++h;
    };
    histogram(0, cx, cy);
    for (int i = 0; i < o.rings; ++i) {
      const double r = o.radius * (i + 1) / o.rings;
      for (int j = 0; j < o.ring_points; ++j) {
        const double a = angle + 2 * kPi * j / o.ring_points;
        histogram(i, cx + r * std::cos(a), cy + r * std::sin(a));
      }
    }
    double norm = 0;
    for (int k = 0; k < dim; ++k) norm += double(d[k]) * d[k];
    if (norm > 0) {
      const float f = static_cast<float>(1.0 / std::sqrt(norm));
      for (int k = 0; k < dim; ++k) d[k] *= f;
    }
  }
}

}  // namespace aerograsp
