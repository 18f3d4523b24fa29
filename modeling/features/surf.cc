#include "modeling/features/surf.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "io/error.h"

namespace aerograsp {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Largest accepted offset of the quadratic fit, in sample steps.
constexpr double kMaxOffset = 1.0;

// Box sums over an int32 integral image (rows+1 x cols+1).
class Integral {
 public:
  explicit Integral(const cv::Mat& gray) : rows_(gray.rows), cols_(gray.cols) {
    cv::integral(gray, sum_, CV_32S);
  }
  int rows() const { return rows_; }
  int cols() const { return cols_; }

  // Sum over [x0, x1) x [y0, y1), no bounds check.
  int Raw(int x0, int y0, int x1, int y1) const {
    const int* a = sum_.ptr<int>(y0);
    const int* b = sum_.ptr<int>(y1);
    return b[x1] - b[x0] - a[x1] + a[x0];
  }
  // Same, clipped to the image (the part outside counts as zero).
  int Clipped(int x0, int y0, int x1, int y1) const {
    x0 = std::clamp(x0, 0, cols_);
    x1 = std::clamp(x1, 0, cols_);
    y0 = std::clamp(y0, 0, rows_);
    y1 = std::clamp(y1, 0, rows_);
    if (x1 <= x0 || y1 <= y0) return 0;
    return Raw(x0, y0, x1, y1);
  }
  // Haar wavelets of side 2r centred at (x, y): right minus left, bottom minus top.
  void Haar(int x, int y, int r, float* dx, float* dy) const {
    if (x - r >= 0 && y - r >= 0 && x + r <= cols_ && y + r <= rows_) {
      *dx = static_cast<float>(Raw(x, y - r, x + r, y + r) - Raw(x - r, y - r, x, y + r));
      *dy = static_cast<float>(Raw(x - r, y, x + r, y + r) - Raw(x - r, y - r, x + r, y));
    } else {
      *dx = static_cast<float>(Clipped(x, y - r, x + r, y + r) - Clipped(x - r, y - r, x, y + r));
      *dy = static_cast<float>(Clipped(x - r, y, x + r, y + r) - Clipped(x - r, y - r, x + r, y));
    }
  }

 private:
  int rows_, cols_;
  cv::Mat sum_;
};

int FilterSize(int octave, int layer) { return 3 * ((1 << (octave + 1)) * (layer + 1) + 1); }

// One layer of the response pyramid: det(H) and trace sign on a grid of `step` pixels.
struct Layer {
  int size = 0;    // Box filter side L.
  int step = 1;    // Sampling step, pixels.
  int border = 0;  // Grid cells at each side without a response (filter would leave the image).
  cv::Mat det;     // CV_32F, rows x cols of the grid.
  cv::Mat trace;   // CV_8S sign of Dxx + Dyy.
};

void ComputeLayer(const Integral& ii, Layer* layer) {
  const int L = layer->size, step = layer->step;
  const int rows = ii.rows() / step, cols = ii.cols() / step;
  layer->det = cv::Mat::zeros(rows, cols, CV_32F);
  layer->trace = cv::Mat::zeros(rows, cols, CV_8S);
  const int lobe = L / 3;          // Odd.
  const int half = (L - 1) / 2;    // Filter spans [-half, half].
  const int mid = (lobe - 1) / 2;  // Middle lobe spans [-mid, mid].
  const int wide = lobe - 1;       // Second-order lobes are 2 lobe - 1 wide.
  layer->border = (half + 1 + step - 1) / step;
  // Area normalisation and intensities scaled to [0, 1], det multiplied by 1e6.
  const double norm = 1.0 / (255.0 * L * L);
  const double scale = 1e6;
  for (int i = layer->border; i < rows - layer->border; ++i) {
    const int y = i * step;
    if (y + half + 1 > ii.rows()) break;
    float* det = layer->det.ptr<float>(i);
    int8_t* tr = layer->trace.ptr<int8_t>(i);
    for (int j = layer->border; j < cols - layer->border; ++j) {
      const int x = j * step;
      if (x + half + 1 > ii.cols()) break;
      const double dyy = (ii.Raw(x - wide, y - half, x + wide + 1, y + half + 1) -
                          3.0 * ii.Raw(x - wide, y - mid, x + wide + 1, y + mid + 1)) *
                         norm;
      const double dxx = (ii.Raw(x - half, y - wide, x + half + 1, y + wide + 1) -
                          3.0 * ii.Raw(x - mid, y - wide, x + mid + 1, y + wide + 1)) *
                         norm;
      const double dxy =
          (static_cast<double>(ii.Raw(x - lobe, y - lobe, x, y)) +
           ii.Raw(x + 1, y + 1, x + lobe + 1, y + lobe + 1) -
           ii.Raw(x + 1, y - lobe, x + lobe + 1, y) - ii.Raw(x - lobe, y + 1, x, y + lobe + 1)) *
          norm;
      det[j] = static_cast<float>((dxx * dyy - 0.81 * dxy * dxy) * scale);
      tr[j] = static_cast<int8_t>(dxx + dyy > 0 ? 1 : -1);
    }
  }
}

bool IsMaximum(const Layer* layers, int l, int i, int j, float v) {
  for (int dl = -1; dl <= 1; ++dl) {
    const cv::Mat& m = layers[l + dl].det;
    for (int di = -1; di <= 1; ++di) {
      const float* row = m.ptr<float>(i + di);
      for (int dj = -1; dj <= 1; ++dj) {
        if (dl == 0 && di == 0 && dj == 0) continue;
        if (row[j + dj] >= v) return false;
      }
    }
  }
  return true;
}

// Quadratic fit of det(H) around a maximum; false when the offset leaves the cell.
bool Interpolate(const Layer* layers, int l, int i, int j, cv::Vec3d* offset) {
  auto at = [&](int dl, int di, int dj) {
    return static_cast<double>(layers[l + dl].det.at<float>(i + di, j + dj));
  };
  const double v = at(0, 0, 0);
  const cv::Vec3d g(0.5 * (at(0, 0, 1) - at(0, 0, -1)), 0.5 * (at(0, 1, 0) - at(0, -1, 0)),
                    0.5 * (at(1, 0, 0) - at(-1, 0, 0)));
  const double hxx = at(0, 0, 1) + at(0, 0, -1) - 2 * v;
  const double hyy = at(0, 1, 0) + at(0, -1, 0) - 2 * v;
  const double hss = at(1, 0, 0) + at(-1, 0, 0) - 2 * v;
  const double hxy = 0.25 * (at(0, 1, 1) - at(0, 1, -1) - at(0, -1, 1) + at(0, -1, -1));
  const double hxs = 0.25 * (at(1, 0, 1) - at(1, 0, -1) - at(-1, 0, 1) + at(-1, 0, -1));
  const double hys = 0.25 * (at(1, 1, 0) - at(1, -1, 0) - at(-1, 1, 0) + at(-1, -1, 0));
  const cv::Matx33d H(hxx, hxy, hxs, hxy, hyy, hys, hxs, hys, hss);
  cv::Vec3d x;
  if (!cv::solve(H, -g, x, cv::DECOMP_LU)) return false;
  if (std::abs(x[0]) >= kMaxOffset || std::abs(x[1]) >= kMaxOffset ||
      std::abs(x[2]) >= kMaxOffset) {
    return false;
  }
  *offset = x;
  return true;
}

void Detect(const Integral& ii, const SurfOptions& o, const cv::Mat& mask,
            std::vector<cv::KeyPoint>* keypoints) {
  keypoints->clear();
  for (int octave = 0; octave < o.octaves; ++octave) {
    const int step = o.initial_step << octave;
    if (FilterSize(octave, o.layers - 1) + 2 * step >= std::min(ii.rows(), ii.cols())) break;
    std::vector<Layer> layers(static_cast<size_t>(o.layers));
    for (int l = 0; l < o.layers; ++l) {
      layers[l].size = FilterSize(octave, l);
      layers[l].step = step;
      ComputeLayer(ii, &layers[l]);
    }
    const int rows = layers[0].det.rows, cols = layers[0].det.cols;
    for (int l = 1; l + 1 < o.layers; ++l) {
      const int border = layers[l + 1].border + 1;
      for (int i = border; i < rows - border; ++i) {
        const float* row = layers[l].det.ptr<float>(i);
        for (int j = border; j < cols - border; ++j) {
          const float v = row[j];
          if (v < o.hessian_threshold || !IsMaximum(layers.data(), l, i, j, v)) continue;
          if (!mask.empty() && !mask.at<uint8_t>(i * step, j * step)) continue;
          cv::Vec3d off;
          if (!Interpolate(layers.data(), l, i, j, &off)) continue;
          const double size = layers[l].size + off[2] * (layers[l + 1].size - layers[l].size);
          const double s = 1.2 * size / 9.0;
          cv::KeyPoint kp(static_cast<float>((j + off[0]) * step),
                          static_cast<float>((i + off[1]) * step), static_cast<float>(2 * s), -1.f,
                          v, octave, layers[l].trace.at<int8_t>(i, j));
          keypoints->push_back(kp);
        }
      }
    }
  }
}

// Dominant orientation (degrees, image coordinates) from Haar responses around the keypoint.
float Orientation(const Integral& ii, const cv::KeyPoint& kp, double s) {
  const int r = std::max(1, static_cast<int>(std::lround(2 * s)));  // Side 4s.
  std::vector<float> ang, rx, ry;
  ang.reserve(120);
  rx.reserve(120);
  ry.reserve(120);
  // Gaussian sigma 2 (in units of s), tabulated by u^2 + v^2.
  static const std::array<float, 36> weight = [] {
    std::array<float, 36> w{};
    for (int d2 = 0; d2 < 36; ++d2) w[d2] = static_cast<float>(std::exp(-d2 / 8.0));
    return w;
  }();
  for (int v = -6; v <= 6; ++v) {
    for (int u = -6; u <= 6; ++u) {
      if (u * u + v * v >= 36) continue;
      float dx, dy;
      ii.Haar(static_cast<int>(std::lround(kp.pt.x + u * s)),
              static_cast<int>(std::lround(kp.pt.y + v * s)), r, &dx, &dy);
      const float w = weight[u * u + v * v];
      dx *= w;
      dy *= w;
      if (dx == 0 && dy == 0) continue;
      rx.push_back(dx);
      ry.push_back(dy);
      ang.push_back(static_cast<float>(std::atan2(dy, dx)));
    }
  }
  double best = -1, best_x = 1, best_y = 0;
  for (int k = 0; k < 72; ++k) {
    const double start = -kPi + k * kPi / 36.0;
    double sx = 0, sy = 0;
    for (size_t n = 0; n < ang.size(); ++n) {
      double d = ang[n] - start;
      if (d < 0) d += 2 * kPi;
      if (d < kPi / 3.0) {
        sx += rx[n];
        sy += ry[n];
      }
    }
    const double len = sx * sx + sy * sy;
    if (len > best) {
      best = len;
      best_x = sx;
      best_y = sy;
    }
  }
  float angle = static_cast<float>(std::atan2(best_y, best_x) * 180.0 / kPi);
  if (angle < 0) angle += 360.f;
  if (angle >= 360.f) angle -= 360.f;
  return angle;
}

void Describe(const Integral& ii, const cv::KeyPoint& kp, double s, bool upright, float* out) {
  const double a = upright ? 0.0 : kp.angle * kPi / 180.0;
  const double c = std::cos(a), sn = std::sin(a);
  const int r = std::max(1, static_cast<int>(std::lround(s)));  // Side 2s.
  // Gaussian sigma 3.3 (in units of s) at the 20 x 20 sample offsets.
  static const std::array<double, 400> weight = [] {
    std::array<double, 400> w{};
    for (int k = 0; k < 400; ++k) {
      const double u = k % 20 - 9.5, v = k / 20 - 9.5;
      w[k] = std::exp(-(u * u + v * v) / (2.0 * 3.3 * 3.3));
    }
    return w;
  }();
  std::fill(out, out + 64, 0.f);
  for (int sy = 0; sy < 20; ++sy) {
    const double v = sy - 9.5;
    for (int sx = 0; sx < 20; ++sx) {
      const double u = sx - 9.5;
      const double px = kp.pt.x + s * (u * c - v * sn);
      const double py = kp.pt.y + s * (u * sn + v * c);
      float dx, dy;
      ii.Haar(static_cast<int>(std::lround(px)), static_cast<int>(std::lround(py)), r, &dx, &dy);
      const double w = weight[sy * 20 + sx];
      const float du = static_cast<float>(w * (dx * c + dy * sn));
      const float dv = static_cast<float>(w * (-dx * sn + dy * c));
      float* bin = out + 4 * ((sy / 5) * 4 + sx / 5);
      bin[0] += du;
      bin[1] += std::abs(du);
      bin[2] += dv;
      bin[3] += std::abs(dv);
    }
  }
  double norm = 0;
  for (int k = 0; k < 64; ++k) norm += double(out[k]) * out[k];
  if (norm > 0) {
    const float f = static_cast<float>(1.0 / std::sqrt(norm));
    for (int k = 0; k < 64; ++k) out[k] *= f;
  }
}

}  // namespace

bool SurfOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (!(hessian_threshold >= 0)) return fail("surf.hessian_threshold must be non-negative");
  if (octaves < 1 || octaves > 6) return fail("surf.octaves must be in [1, 6]");
  if (layers < 3 || layers > 6) return fail("surf.layers must be in [3, 6]");
  if (initial_step < 1 || initial_step > 4) return fail("surf.initial_step must be in [1, 4]");
  return true;
}

Surf::Surf(const SurfOptions& options) : options_(options) {
  std::string error;
  if (!options_.Check(&error)) throw Error("SURF: " + error);
}

cv::Ptr<Surf> Surf::create(const SurfOptions& options) { return cv::makePtr<Surf>(options); }

void Surf::detectAndCompute(cv::InputArray image_in, cv::InputArray mask_in,
                            std::vector<cv::KeyPoint>& keypoints, cv::OutputArray descriptors,
                            bool use_provided) {
  cv::Mat image = image_in.getMat();
  if (image.empty()) throw Error("SURF: empty image");
  if (image.channels() == 3) cv::cvtColor(image, image, cv::COLOR_BGR2GRAY);
  if (image.type() != CV_8UC1) throw Error("SURF: expects an 8-bit grey or BGR image");
  if (static_cast<double>(image.rows) * image.cols * 255.0 > std::numeric_limits<int>::max()) {
    throw Error("SURF: image of " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                " is too large (at most 8.4 megapixels)");
  }
  const cv::Mat mask = mask_in.getMat();
  if (!mask.empty() && (mask.type() != CV_8UC1 || mask.size() != image.size())) {
    throw Error("SURF: the mask must be CV_8UC1 of the image's size");
  }
  const Integral ii(image);
  if (!use_provided) Detect(ii, options_, mask, &keypoints);

  const bool need_descriptors = descriptors.needed();
  if (!options_.upright) {
    for (cv::KeyPoint& kp : keypoints) {
      kp.angle = Orientation(ii, kp, std::max(1.0, kp.size / 2.0));
    }
  } else if (!use_provided) {
    for (cv::KeyPoint& kp : keypoints) kp.angle = 0.f;
  }
  if (!need_descriptors) return;
  descriptors.create(static_cast<int>(keypoints.size()), 64, CV_32F);
  cv::Mat out = descriptors.getMat();
  for (size_t k = 0; k < keypoints.size(); ++k) {
    Describe(ii, keypoints[k], std::max(1.0, keypoints[k].size / 2.0), options_.upright,
             out.ptr<float>(static_cast<int>(k)));
  }
}

}  // namespace aerograsp
