#include "modeling/synth/synth.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <random>
#include <sstream>

#include <unistd.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "io/error.h"
#include "io/matrix.h"
#include "io/options.h"
#include "io/progress.h"

#ifndef AEROGRASP_SYNTH_SOURCE_DIR
#define AEROGRASP_SYNTH_SOURCE_DIR ""
#endif

namespace aerograsp {
namespace {

namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();
double Rad(double deg) { return deg * kPi / 180.0; }

// ---------------------------------------------------------------------------------------------
// Random numbers that do not depend on the standard library's distributions (same bytes on every
// platform for a seed).

uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

uint64_t StreamSeed(int seed, uint64_t stream, uint64_t index) {
  return SplitMix64(SplitMix64(SplitMix64(static_cast<uint64_t>(seed)) ^ stream) ^ index);
}

class Rng {
 public:
  explicit Rng(uint64_t seed) : engine_(seed) {}
  double Uniform() { return static_cast<double>(engine_() >> 11) * (1.0 / 9007199254740992.0); }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  double Normal() {
    const double u1 = std::max(Uniform(), 1e-300), u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
  }
  int Index(int n) { return std::min(n - 1, static_cast<int>(Uniform() * n)); }

 private:
  std::mt19937_64 engine_;
};

enum Stream : uint64_t { kStreamScene = 1, kStreamPose = 2, kStreamNoise = 3, kStreamPick = 4 };

// ---------------------------------------------------------------------------------------------
// Textures: a mip-map pyramid of a photograph (linear [0, 1] BGR floats).

enum class Wrap { kClamp, kRepeat, kMirror };

struct Texture {
  std::vector<cv::Mat> levels;  // CV_32FC3, level 0 full size, each next one half.
  int width() const { return levels[0].cols; }
  int height() const { return levels[0].rows; }
};

// Bilinear sample of one level at (u, v) in [0, 1] (repeat: u, v in [0, 1) and indices wrap;
// otherwise indices clamp at the border).
cv::Vec3f Bilinear(const cv::Mat& level, double u, double v, bool repeat) {
  const double x = u * level.cols - 0.5, y = v * level.rows - 0.5;
  const double xf = std::floor(x), yf = std::floor(y);
  const float ax = static_cast<float>(x - xf), ay = static_cast<float>(y - yf);
  int x0 = static_cast<int>(xf), y0 = static_cast<int>(yf), x1 = x0 + 1, y1 = y0 + 1;
  const int w = level.cols, h = level.rows;
  if (repeat) {
    if (x0 < 0) x0 += w;
    if (x1 >= w) x1 -= w;
    if (y0 < 0) y0 += h;
    if (y1 >= h) y1 -= h;
  }
  x0 = std::clamp(x0, 0, w - 1), x1 = std::clamp(x1, 0, w - 1);
  y0 = std::clamp(y0, 0, h - 1), y1 = std::clamp(y1, 0, h - 1);
  const cv::Vec3f* r0 = level.ptr<cv::Vec3f>(y0);
  const cv::Vec3f* r1 = level.ptr<cv::Vec3f>(y1);
  const cv::Vec3f top = r0[x0] * (1 - ax) + r0[x1] * ax;
  const cv::Vec3f bottom = r1[x0] * (1 - ax) + r1[x1] * ax;
  return top * (1 - ay) + bottom * ay;
}

// Brings a texture coordinate into [0, 1] for the wrap mode (mirror: reflected every period, so
// clamping the indices at the border then gives the mirrored texel).
double WrapCoordinate(double u, Wrap wrap) {
  switch (wrap) {
    case Wrap::kClamp:
      return std::clamp(u, 0.0, 1.0);
    case Wrap::kRepeat:
      return u - std::floor(u);
    case Wrap::kMirror: {
      const double m = u - 2.0 * std::floor(0.5 * u);
      return m > 1.0 ? 2.0 - m : m;
    }
  }
  return u;
}

// Trilinear sample; `lod` is log2 of the footprint in level-0 texels.
cv::Vec3f SampleTexture(const Texture& t, double u, double v, double lod, Wrap wrap) {
  u = WrapCoordinate(u, wrap);
  v = WrapCoordinate(v, wrap);
  const bool repeat = wrap == Wrap::kRepeat;
  const int last = static_cast<int>(t.levels.size()) - 1;
  if (!(lod > 0)) return Bilinear(t.levels[0], u, v, repeat);
  if (lod >= last) return Bilinear(t.levels[last], u, v, repeat);
  const int l0 = static_cast<int>(lod);
  const float a = static_cast<float>(lod - l0);
  return Bilinear(t.levels[l0], u, v, repeat) * (1 - a) +
         Bilinear(t.levels[l0 + 1], u, v, repeat) * a;
}

// Which photograph, which part of it, how it is tinted and stretched.
struct TextureSpec {
  const char* file;
  double x0, y0, x1, y1;  // Crop, as fractions of the image.
  cv::Vec3f tint;         // BGR multipliers (grey photographs become coloured).
  double aspect;          // Width / height of the surface it covers (0: keep the crop's).
  bool rotate90;
  double contrast = 1.0;  // Blend towards the mean colour (1: unchanged).
};

const char* const kAstronaut = "scikit-image_astronaut.png";
const char* const kBrick = "scikit-image_brick.png";
const char* const kGrass = "scikit-image_grass.png";
const char* const kGravel = "scikit-image_gravel.png";
const char* const kCanLabel = "realtime_pose_estimate_cylinder_side.png";

// Texture indices.
enum : int {
  kTexBoxPosX = 0,  // Box faces in the order +x, -x, +y, -y, +z, -z.
  kTexFloor = 6,
  kTexDistractor0 = 7,
  kNumDistractorTextures = 4,
  kTexOccluder = 11,
  kTexCanLabel = 12,
  kTexDisc = 13,   // Turntable disc top.
  kTexMover = 14,  // Turntable "hand".
  kNumTextures = 15,
};

constexpr int kNumLabels = 7;  // SynthLabel values.

std::vector<TextureSpec> TextureSpecs(const SynthObject& box) {
  const double sx = box.size_m.x(), sy = box.size_m.y(), sz = box.size_m.z();
  const cv::Vec3f none(1, 1, 1);
  std::vector<TextureSpec> s(kNumTextures, TextureSpec{nullptr, 0, 0, 1, 1, none, 0, false});
  s[0] = {kGrass, 0.0, 0.0, 0.7, 0.49, {0.45f, 0.85f, 0.6f}, sy / sz, false};   // +x end
  s[1] = {kGravel, 0.0, 0.0, 0.7, 0.49, {0.55f, 0.8f, 1.0f}, sy / sz, false};   // -x end
  s[2] = {kAstronaut, 0.0, 0.62, 1.0, 1.0, none, sx / sz, false};               // +y side
  s[3] = {kBrick, 0.0, 0.0, 1.0, 0.44, {0.55f, 0.65f, 0.95f}, sx / sz, false};  // -y side
  s[4] = {kAstronaut, 0.0, 0.0, 1.0, 0.62, none, sx / sy, false};               // top
  s[5] = {kBrick, 0.0, 0.5, 1.0, 1.0, none, sx / sy, false};                    // bottom
  s[6] = {kGravel, 0.0, 0.0, 1.0, 1.0, {0.8f, 0.85f, 0.9f}, 1.0, false, 0.55};  // floor tile
  s[7] = {kBrick, 0.0, 0.45, 1.0, 1.0, {0.95f, 0.7f, 0.5f}, 0, true};           // distractors
  s[8] = {kGrass, 0.3, 0.5, 1.0, 1.0, {0.4f, 0.9f, 0.95f}, 0, false};
  s[9] = {kGravel, 0.3, 0.5, 1.0, 1.0, {0.9f, 0.5f, 0.8f}, 0, false};
  s[10] = {kGrass, 0.7, 0.0, 1.0, 0.5, {0.85f, 0.75f, 0.7f}, 0, true};
  s[11] = {kBrick, 0.0, 0.0, 1.0, 1.0, {0.6f, 0.75f, 0.7f}, 1.0, false};         // occluder
  s[12] = {kCanLabel, 0.0, 0.0, 1.0, 1.0, none, 2 * kPi * 0.033 / 0.12, false};  // can label
  s[13] = {kBrick, 0.1, 0.1, 0.9, 0.9, {0.32f, 0.52f, 0.82f}, 1.0, true};        // disc (wood)
  s[14] = {kGrass, 0.0, 0.5, 0.3, 1.0, {0.62f, 0.78f, 1.0f}, 0, false, 0.8};     // hand (skin)
  return s;
}

std::vector<std::string> TextureFolders(const SynthOptions& options, bool label) {
  if (!options.textures.empty()) return {options.textures};
  std::vector<std::string> roots;
  if (const char* env = std::getenv("AEROGRASP_SOURCE_DIR")) roots.push_back(env);
  roots.push_back(".");
  if (!std::string(AEROGRASP_SYNTH_SOURCE_DIR).empty()) roots.push_back(AEROGRASP_SYNTH_SOURCE_DIR);
  std::vector<std::string> folders;
  for (const auto& r : roots) folders.push_back(r + "/samples/textures");
  if (label) {
    for (const auto& r : roots) folders.push_back(r + "/../shared/data/textures");
  }
  return folders;
}

Texture LoadTexture(const TextureSpec& spec, const SynthOptions& options) {
  const bool label = std::string(spec.file) == kCanLabel;
  const std::vector<std::string> folders = TextureFolders(options, label);
  std::string path;
  for (const auto& f : folders) {
    if (fs::is_regular_file(f + "/" + spec.file)) {
      path = f + "/" + spec.file;
      break;
    }
  }
  if (path.empty()) {
    std::string where;
    for (const auto& f : folders) where += (where.empty() ? "" : ", ") + f;
    throw Error(std::string("synth: texture ") + spec.file + " not found (looked in " + where +
                "; set synth.textures to the folder that holds it)");
  }
  cv::Mat image = cv::imread(path, cv::IMREAD_COLOR);
  if (image.empty()) throw Error("synth: cannot read texture " + path);
  const cv::Rect crop(
      cv::Point(static_cast<int>(spec.x0 * image.cols), static_cast<int>(spec.y0 * image.rows)),
      cv::Point(static_cast<int>(spec.x1 * image.cols), static_cast<int>(spec.y1 * image.rows)));
  cv::Mat part = image(crop & cv::Rect(0, 0, image.cols, image.rows)).clone();
  if (spec.rotate90) cv::rotate(part, part, cv::ROTATE_90_CLOCKWISE);
  if (spec.aspect > 0) {
    // Stretch the crop (never shrink) so that texels are square on the surface it covers.
    const double aspect = static_cast<double>(part.cols) / part.rows;
    cv::Size size = part.size();
    if (aspect < spec.aspect) size.width = static_cast<int>(std::lround(part.rows * spec.aspect));
    if (aspect > spec.aspect) size.height = static_cast<int>(std::lround(part.cols / spec.aspect));
    if (size != part.size()) cv::resize(part, part, size, 0, 0, cv::INTER_CUBIC);
  }
  Texture t;
  cv::Mat level;
  part.convertTo(level, CV_32FC3, 1.0 / 255.0);
  cv::multiply(level, cv::Scalar(spec.tint[0], spec.tint[1], spec.tint[2]), level);
  if (spec.contrast != 1.0) {
    const cv::Scalar mean = cv::mean(level);
    level = level * spec.contrast + mean * (1.0 - spec.contrast);
  }
  t.levels.push_back(level);
  while (level.cols > 1 || level.rows > 1) {
    cv::Mat next;
    cv::resize(level, next, cv::Size(std::max(1, level.cols / 2), std::max(1, level.rows / 2)), 0,
               0, cv::INTER_AREA);
    t.levels.push_back(next);
    level = next;
  }
  return t;
}

// ---------------------------------------------------------------------------------------------
// Geometry of one frame as seen from one camera.

// A box transformed for one camera: ray origins are constant per camera, directions rotate.
struct ViewBox {
  Eigen::Matrix3d box_from_room;
  Eigen::Vector3d origin_in_box;  // Camera centre in the box frame.
  Eigen::Vector3d half;
  int textures[6];
  bool tiled_faces = false;  // The object box keeps one texture per face, others share one.
  uint8_t label;
  cv::Rect rect;  // Pixels whose rays may hit it.
};

// A vertical cylinder (the can, the turntable disc) in its own frame: base centre at the origin,
// z up the axis.
struct ViewCylinder {
  bool present = false;
  Eigen::Matrix3d cyl_from_room = Eigen::Matrix3d::Identity();
  Eigen::Vector3d origin_in_cyl = Eigen::Vector3d::Zero();  // Camera centre in the cylinder frame.
  double radius = 0, height = 0;
  cv::Rect rect;  // Pixels whose rays may hit it.
};

// Rays are traced in the room frame (the object frame for every kind but turntable).
struct View {
  Eigen::Vector3d centre;  // Camera centre in the room frame.
  Eigen::Matrix3d room_from_cam;
  bool textured_floor = false;
  ViewCylinder can;   // The object when it is the can.
  ViewCylinder disc;  // The turntable disc.
  std::vector<ViewBox> boxes;
};

struct Hit {
  double t = kInf;
  uint8_t label = kSynthBackground;
};

bool IntersectBox(const ViewBox& b, const Eigen::Vector3d& d_room, double* t_hit, int* face,
                  Eigen::Vector3d* d_box) {
  const Eigen::Vector3d d = b.box_from_room * d_room;
  const Eigen::Vector3d& o = b.origin_in_box;
  double tn = -kInf, tf = kInf;
  int axis = -1;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-15) {
      if (std::abs(o[a]) > b.half[a]) return false;
      continue;
    }
    const double inv = 1.0 / d[a];
    double t1 = (-b.half[a] - o[a]) * inv, t2 = (b.half[a] - o[a]) * inv;
    if (t1 > t2) std::swap(t1, t2);
    if (t1 > tn) {
      tn = t1;
      axis = a;
    }
    tf = std::min(tf, t2);
    if (tn > tf) return false;
  }
  if (axis < 0 || tn <= 1e-9) return false;
  *t_hit = tn;
  *face = 2 * axis + (d[axis] < 0 ? 0 : 1);
  *d_box = d;
  return true;
}

// Side or top of a cylinder standing on its base (the base lies on a support and is never seen
// from above), all in its own frame.
bool IntersectCylinder(double r, double h, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                       double* t_hit, bool* top) {
  double best = kInf;
  const double a = d.x() * d.x() + d.y() * d.y();
  if (a > 1e-18) {
    const double b = o.x() * d.x() + o.y() * d.y();
    const double c = o.x() * o.x() + o.y() * o.y() - r * r;
    const double disc = b * b - a * c;
    if (disc >= 0) {
      const double t = (-b - std::sqrt(disc)) / a;
      const double z = o.z() + t * d.z();
      if (t > 1e-9 && z >= 0 && z <= h) {
        best = t;
        *top = false;
      }
    }
  }
  if (std::abs(d.z()) > 1e-15) {
    const double t = (h - o.z()) / d.z();
    if (t > 1e-9 && t < best) {
      const double x = o.x() + t * d.x(), y = o.y() + t * d.y();
      if (x * x + y * y <= r * r) {
        best = t;
        *top = true;
      }
    }
  }
  if (best == kInf) return false;
  *t_hit = best;
  return true;
}

// Face frames of a box: outward normal axis, texture u and v directions (v points "down" on the
// sides so photographs stand upright; u = n x v so they are not mirrored seen from outside).
struct FaceFrame {
  Eigen::Vector3d n, u, v;
};
const std::array<FaceFrame, 6>& BoxFaces() {
  static const std::array<FaceFrame, 6> faces = [] {
    std::array<FaceFrame, 6> f;
    const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), y = Eigen::Vector3d::UnitY(),
                          z = Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d n[6] = {x, -x, y, -y, z, -z};
    const Eigen::Vector3d v[6] = {-z, -z, -z, -z, -y, y};
    for (int i = 0; i < 6; ++i) f[i] = {n[i], n[i].cross(v[i]), v[i]};
    return f;
  }();
  return faces;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

int SynthOptions::FrameCount() const {
  if (frames > 0) return frames;
  if (kind == SynthKind::kRandom) return 40;
  if (kind == SynthKind::kApproach) return 30;
  return 48;
}

bool SynthOptions::Check(std::string* error) const {
  if (!CheckRegistered(*this, error)) return false;
  auto fail = [error](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (!(max_distance_m > min_distance_m)) {
    return fail("synth.min_distance_m must be below synth.max_distance_m");
  }
  if (occluded_ratio + absent_ratio > 1) {
    return fail("synth.occluded_ratio and synth.absent_ratio must sum to at most 1");
  }
  if (turntable_room_dominates && kind != SynthKind::kTurntable) {
    return fail("synth.turntable_room_dominates applies to kind turntable only");
  }
  return true;
}

void SynthOptions::Register(OptionRegistry* r) {
  r->AddChoice("synth.kind", &kind,
               "model (orbit, plain table) | random | approach | turntable (fixed rig, the object "
               "turns on a disc in a textured room, a hand moves through)");
  r->AddChoice("synth.object", &object, "The object rendered");
  r->Add("synth.frames", &frames,
         "Number of stereo frames (0: 48 for model and turntable, 40 for random, 30 for approach)")
      .Range(0, 100000);
  r->Add("synth.width", &width, "Image width of both cameras, px").Range(32, 8192);
  r->Add("synth.height", &height, "Image height of both cameras, px").Range(32, 8192);
  r->Add("synth.seed", &seed, "Seed of scene, poses, exposure and noise");
  r->Add("synth.focal_px", &focal_px, "Left focal length at 1280 px width (scales with width), px")
      .Min(1);
  r->Add("synth.baseline_m", &baseline_m, "Stereo baseline, m").Min(0.001);
  r->Add("synth.rig_rotation_deg", &rig_rotation_deg, "Rotation between the two cameras, deg")
      .Range(0, 10);
  r->Add("synth.distortion_k1", &distortion_k1, "Radial distortion k1 of the left camera")
      .Range(-0.3, 0.3);
  r->Add("synth.orbit_radius_m", &orbit_radius_m,
         "model/turntable: camera distance to the object centre, m")
      .Min(0.2);
  r->Add("synth.elevation_deg", &elevation_deg,
         "model/turntable: camera elevation above the floor, deg")
      .Range(5, 85);
  r->Add("synth.orbit_span_deg", &orbit_span_deg,
         "model: azimuth covered by the orbit; turntable: angle the object turns, deg")
      .Range(1, 360);
  r->Add("synth.min_distance_m", &min_distance_m, "random/approach: nearest camera distance, m")
      .Min(0.2);
  r->Add("synth.max_distance_m", &max_distance_m, "random/approach: farthest camera distance, m")
      .Min(0.2);
  r->Add("synth.occluded_ratio", &occluded_ratio, "random: fraction of frames with an occluder")
      .Range(0, 1);
  r->Add("synth.absent_ratio", &absent_ratio, "random: fraction of frames without the object")
      .Range(0, 1);
  r->Add("synth.distractors", &distractors,
         "random/approach/turntable: distractor boxes on the floor")
      .Range(0, 12);
  r->Add(
      "synth.turntable_room_dominates", &turntable_room_dominates,
      "turntable: rig 2.4x farther away, twice the distractors: the static room fills the image");
  r->Add("synth.samples_per_axis", &samples_per_axis, "Anti-aliasing rays per pixel = this squared")
      .Range(1, 4);
  r->Add("synth.noise_sigma", &noise_sigma, "Gaussian sensor noise, grey levels").Range(0, 50);
  r->Add("synth.exposure_jitter", &exposure_jitter, "Std. dev. of the per-frame log exposure")
      .Range(0, 1);
  r->Add("synth.light_elevation_deg", &light_elevation_deg, "Directional light elevation, deg")
      .Range(1, 90);
  r->Add("synth.light_azimuth_deg", &light_azimuth_deg, "Directional light azimuth, deg");
  r->Add("synth.ambient", &ambient, "Ambient light level (the directional light adds 0.75)")
      .Range(0, 1);
  r->Add("synth.textures", &textures,
         "Folder with the texture photographs (empty: samples/textures)");
  r->AddChoice("synth.format", &format, "Image file format");
  r->Add("synth.jpeg_quality", &jpeg_quality, "JPEG quality for format jpg").Range(1, 100);
}

double SynthObject::BoundingRadius() const {
  if (IsBox()) return 0.5 * size_m.norm();
  return std::hypot(radius_m, 0.5 * height_m);
}

SynthObject MakeSynthObject(SynthObjectKind kind) {
  SynthObject o;
  o.kind = kind;
  return o;
}

double DistanceToObjectSurface(const SynthObject& object, const Eigen::Vector3d& p) {
  if (object.IsBox()) {
    const Eigen::Vector3d q = (p - object.Centre()).cwiseAbs() - 0.5 * object.size_m;
    if ((q.array() > 0).any()) return q.cwiseMax(0.0).norm();
    return -q.maxCoeff();
  }
  const double dr = std::hypot(p.x(), p.y()) - object.radius_m;
  const double dz = std::abs(p.z() - 0.5 * object.height_m) - 0.5 * object.height_m;
  if (dr > 0 || dz > 0) return std::hypot(std::max(dr, 0.0), std::max(dz, 0.0));
  return std::min(-dr, -dz);
}

std::vector<Eigen::Vector3d> ObjectCorners(const SynthObject& object) {
  std::vector<Eigen::Vector3d> c;
  if (object.IsBox()) {
    const double x = 0.5 * object.size_m.x(), y = 0.5 * object.size_m.y(), z = object.size_m.z();
    for (double h : {0.0, z}) {
      c.emplace_back(-x, -y, h);
      c.emplace_back(x, -y, h);
      c.emplace_back(x, y, h);
      c.emplace_back(-x, y, h);
    }
    return c;
  }
  for (double h : {0.0, object.height_m}) {
    for (int i = 0; i < 8; ++i) {
      const double a = i * kPi / 4;
      c.emplace_back(object.radius_m * std::cos(a), object.radius_m * std::sin(a), h);
    }
  }
  return c;
}

StereoCalibration MakeSynthCalibration(const SynthOptions& o) {
  const double s = o.width / 1280.0;
  StereoCalibration c;
  c.left.width = c.right.width = o.width;
  c.left.height = c.right.height = o.height;
  c.left.fx = o.focal_px * s;
  c.left.fy = c.left.fx * 1.0007;
  c.left.cx = 0.5 * (o.width - 1) + 3.1 * s;
  c.left.cy = 0.5 * (o.height - 1) - 2.4 * s;
  c.left.distortion = {o.distortion_k1, 0.027, 3e-4, -2e-4, 0.0};
  c.right.fx = c.left.fx * 1.003;
  c.right.fy = c.right.fx * 1.0009;
  c.right.cx = 0.5 * (o.width - 1) - 2.2 * s;
  c.right.cy = 0.5 * (o.height - 1) + 1.7 * s;
  c.right.distortion = {o.distortion_k1 * 1.04, 0.024, -2e-4, 3e-4, 0.0};
  const cv::Vec3d axis = cv::normalize(cv::Vec3d(0.35, -0.8, 0.5));
  cv::Mat R;
  cv::Rodrigues(axis * Rad(o.rig_rotation_deg), R);
  c.right_from_left_R = cv::Matx33d(R);
  c.right_from_left_t = cv::Vec3d(-o.baseline_m, 3e-4, -5e-4);
  c.source = "synth";
  return c;
}

// ---------------------------------------------------------------------------------------------

struct SynthRenderer::Impl {
  std::vector<Texture> textures;  // Indexed as kTex*; unused entries are empty.
  // Per camera: undistorted normalised image coordinates (x, y) of every ray, pixel-major
  // (all samples of pixel 0, then of pixel 1, ...), and the ray's angular spacing.
  std::vector<float> rays[2];
  double ray_angle[2] = {0, 0};
  double max_radius[2] = {0, 0};  // Largest normalised radius inside the image (for culling).
  int samples = 1;                // Rays per pixel.
  Eigen::Vector3d light_dir;      // Towards the light, object frame.
  cv::Vec3f plain_floor{0.52f, 0.60f, 0.66f};
  cv::Vec3f sky{0.85f, 0.78f, 0.72f};
  cv::Vec3f white{0.86f, 0.86f, 0.84f};
  cv::Vec3f can_top{0.68f, 0.70f, 0.72f};
  cv::Vec3f disc_side{0.16f, 0.25f, 0.36f};
  double floor_tile_m = 0.8;
  std::array<cv::Vec3d, 2> gains{cv::Vec3d(1, 1, 1), cv::Vec3d(1.02, 1.01, 0.99)};

  const SynthRenderer* owner = nullptr;

  Eigen::Isometry3d CamFromObject(const SynthFrameTruth& f, int cam) const;
  // with_scene: the distractors and the turntable disc; with_occluders: the occluder card and
  // the mover.
  View MakeView(const SynthFrameTruth& f, int cam, bool with_scene, bool with_occluders,
                bool with_object) const;
  cv::Rect ProjectedRect(const std::vector<Eigen::Vector3d>& points_in_object,
                         const Eigen::Isometry3d& cam_from_object, int cam) const;
  Hit Trace(const View& v, const Eigen::Vector3d& d, double angle, int px, int py,
            cv::Vec3f* colour) const;
  // Left/right pixels (every `stride`-th, first ray of each) where the object is the visible
  // surface; only the object's projected rectangle is traced.
  int CountObjectPixels(const View& v, int cam, int stride) const;
  void RenderCamera(const SynthFrameTruth& f, int cam, cv::Mat* image, cv::Mat* labels) const;
};

namespace {

std::vector<Eigen::Vector3d> BoxEdgePoints(const Eigen::Isometry3d& object_from_box,
                                           const Eigen::Vector3d& size) {
  std::vector<Eigen::Vector3d> pts;
  const Eigen::Vector3d h = 0.5 * size;
  for (int a = 0; a < 3; ++a) {
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    for (double sb : {-1.0, 1.0}) {
      for (double sc : {-1.0, 1.0}) {
        for (int k = 0; k <= 8; ++k) {
          Eigen::Vector3d p;
          p[a] = h[a] * (-1.0 + k / 4.0);
          p[b] = sb * h[b];
          p[c] = sc * h[c];
          pts.push_back(object_from_box * p);
        }
      }
    }
  }
  return pts;
}

// Rim points of a cylinder (its frame: base centre, z up), optionally mapped by `to`.
std::vector<Eigen::Vector3d> CylinderEdgePoints(double radius, double height,
                                                const Eigen::Isometry3d& to) {
  std::vector<Eigen::Vector3d> pts;
  for (double h : {0.0, height}) {
    for (int i = 0; i < 64; ++i) {
      const double a = 2 * kPi * i / 64;
      // Slightly outside the rim so chords between samples still bound the circle.
      const double r = radius / std::cos(kPi / 64);
      pts.push_back(to * Eigen::Vector3d(r * std::cos(a), r * std::sin(a), h));
    }
  }
  return pts;
}

Eigen::Isometry3d LookAt(const Eigen::Vector3d& centre, const Eigen::Vector3d& target,
                         double roll) {
  const Eigen::Vector3d z = (target - centre).normalized();
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ());
  if (x.norm() < 1e-9) x = Eigen::Vector3d::UnitX();
  x.normalize();
  Eigen::Vector3d y = z.cross(x);
  const Eigen::Vector3d xr = std::cos(roll) * x + std::sin(roll) * y;
  const Eigen::Vector3d yr = z.cross(xr);
  Eigen::Matrix3d cam_from_object;
  cam_from_object.row(0) = xr.transpose();
  cam_from_object.row(1) = yr.transpose();
  cam_from_object.row(2) = z.transpose();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = cam_from_object;
  T.translation() = -cam_from_object * centre;
  return T;
}

Eigen::Isometry3d IsometryOf(const cv::Matx33d& R, const cv::Vec3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = ToEigen(R);
  T.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
  return T;
}

// OpenCV's distortion model (k1 k2 p1 p2 k3) for one normalised point.
cv::Point2d Distort(const CameraIntrinsics& c, double x, double y) {
  const double k1 = c.distortion[0], k2 = c.distortion[1], p1 = c.distortion[2],
               p2 = c.distortion[3], k3 = c.distortion[4];
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
  const double yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
  return {c.fx * xd + c.cx, c.fy * yd + c.cy};
}

// The inverse of Distort(): the normalised coordinates of pixel (u, v), by Newton's method on
// the distortion polynomial (converges to machine precision in a few steps for lens-like models).
// `guess` (normalised coordinates) starts the iteration, e.g. the neighbouring pixel's result.
cv::Point2d Undistort(const CameraIntrinsics& c, double u, double v, const cv::Point2d* guess) {
  const double k1 = c.distortion[0], k2 = c.distortion[1], p1 = c.distortion[2],
               p2 = c.distortion[3], k3 = c.distortion[4];
  const double xd = (u - c.cx) / c.fx, yd = (v - c.cy) / c.fy;
  double x = guess ? guess->x : xd, y = guess ? guess->y : yd;
  for (int it = 0; it < 12; ++it) {
    const double r2 = x * x + y * y;
    const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double dradial = k1 + r2 * (2 * k2 + 3 * k3 * r2);  // d radial / d r2
    const double fx = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x) - xd;
    const double fy = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y - yd;
    const double a = radial + 2 * x * x * dradial + 2 * p1 * y + 6 * p2 * x;
    const double b = 2 * x * y * dradial + 2 * p1 * x + 2 * p2 * y;
    const double d = radial + 2 * y * y * dradial + 6 * p1 * y + 2 * p2 * x;
    const double det = a * d - b * b;
    const double dx = (d * fx - b * fy) / det, dy = (a * fy - b * fx) / det;
    x -= dx;
    y -= dy;
    if (dx * dx + dy * dy < 1e-26) break;
  }
  return {x, y};
}

std::vector<cv::Point2f> SampleOffsets(int s) {
  if (s == 1) return {{0.f, 0.f}};
  if (s == 2) return {{-0.125f, -0.375f}, {0.375f, -0.125f}, {0.125f, 0.375f}, {-0.375f, 0.125f}};
  std::vector<cv::Point2f> o;
  Rng rng(0x5eed);
  for (int j = 0; j < s; ++j) {
    for (int i = 0; i < s; ++i) {
      const double jx = rng.Uniform(-0.3, 0.3), jy = rng.Uniform(-0.3, 0.3);
      o.emplace_back(static_cast<float>((i + 0.5 + jx) / s - 0.5),
                     static_cast<float>((j + 0.5 + jy) / s - 0.5));
    }
  }
  return o;
}

}  // namespace

Eigen::Isometry3d SynthRenderer::Impl::CamFromObject(const SynthFrameTruth& f, int cam) const {
  if (cam == 0) return f.left_from_object;
  const StereoCalibration& c = owner->calibration_;
  return IsometryOf(c.right_from_left_R, c.right_from_left_t) * f.left_from_object;
}

cv::Rect SynthRenderer::Impl::ProjectedRect(const std::vector<Eigen::Vector3d>& points,
                                            const Eigen::Isometry3d& cam_from_object,
                                            int cam) const {
  const CameraIntrinsics& intr = cam == 0 ? owner->calibration_.left : owner->calibration_.right;
  const cv::Rect full(0, 0, intr.width, intr.height);
  double u0 = kInf, v0 = kInf, u1 = -kInf, v1 = -kInf;
  const double limit = 1.25 * max_radius[cam];
  for (const auto& p : points) {
    const Eigen::Vector3d q = cam_from_object * p;
    if (q.z() < 1e-3) return full;
    const double x = q.x() / q.z(), y = q.y() / q.z();
    // Beyond the field of view the polynomial distortion model folds back: do not cull.
    if (x * x + y * y > limit * limit) return full;
    const cv::Point2d uv = Distort(intr, x, y);
    u0 = std::min(u0, uv.x), u1 = std::max(u1, uv.x);
    v0 = std::min(v0, uv.y), v1 = std::max(v1, uv.y);
  }
  const int margin = 3;
  const cv::Rect r(cv::Point(static_cast<int>(std::floor(u0)) - margin,
                             static_cast<int>(std::floor(v0)) - margin),
                   cv::Point(static_cast<int>(std::ceil(u1)) + margin + 1,
                             static_cast<int>(std::ceil(v1)) + margin + 1));
  return r & full;
}

View SynthRenderer::Impl::MakeView(const SynthFrameTruth& f, int cam, bool with_scene,
                                   bool with_occluders, bool with_object) const {
  const Eigen::Isometry3d cam_from_object = CamFromObject(f, cam);
  const Eigen::Isometry3d cam_from_room = cam_from_object * f.room_from_object.inverse();
  View v;
  v.room_from_cam = cam_from_room.linear().transpose();
  v.centre = -v.room_from_cam * cam_from_room.translation();
  v.textured_floor = owner->options_.kind != SynthKind::kModel;
  const SynthObject& obj = owner->object_;
  auto add_box = [&](const SynthBox& box, uint8_t label, bool per_face) {
    ViewBox b;
    const Eigen::Isometry3d box_from_room = box.object_from_box.inverse();
    b.box_from_room = box_from_room.linear();
    b.origin_in_box = box_from_room * v.centre;
    b.half = 0.5 * box.size_m;
    for (int i = 0; i < 6; ++i) {
      b.textures[i] = per_face && box.texture >= 0 ? box.texture + i : box.texture;
    }
    b.tiled_faces = !per_face;
    b.label = label;
    b.rect = ProjectedRect(BoxEdgePoints(box.object_from_box, box.size_m), cam_from_room, cam);
    if (!b.rect.empty()) v.boxes.push_back(b);
  };
  // A vertical cylinder posed in the object frame (its own frame: base centre, z up).
  auto cylinder = [&](double radius, double height, const Eigen::Isometry3d& object_from_cyl) {
    ViewCylinder c;
    const Eigen::Isometry3d room_from_cyl = f.room_from_object * object_from_cyl;
    c.present = true;
    c.cyl_from_room = room_from_cyl.linear().transpose();
    c.origin_in_cyl = room_from_cyl.inverse() * v.centre;
    c.radius = radius;
    c.height = height;
    c.rect =
        ProjectedRect(CylinderEdgePoints(radius, height, object_from_cyl), cam_from_object, cam);
    return c;
  };
  if (with_object && f.object_present) {
    if (obj.IsBox()) {
      SynthBox box;
      box.object_from_box = f.room_from_object * Eigen::Translation3d(obj.Centre());
      box.size_m = obj.size_m;
      box.texture = obj.kind == SynthObjectKind::kBox ? kTexBoxPosX : -1;
      add_box(box, kSynthObject, true);
    } else {
      v.can = cylinder(obj.radius_m, obj.height_m, Eigen::Isometry3d::Identity());
    }
  }
  if (with_scene) {
    for (const SynthBox& d : owner->distractors_) add_box(d, kSynthDistractor, false);
    if (owner->moving_object()) {
      v.disc = cylinder(kSynthDiscRadiusM, kSynthDiscThicknessM,
                        Eigen::Isometry3d(Eigen::Translation3d(0, 0, -kSynthDiscThicknessM)));
    }
  }
  if (with_occluders && f.occluded) add_box(f.occluder, kSynthOccluder, false);
  if (with_occluders && f.mover_present) add_box(f.mover, kSynthMover, false);
  return v;
}

Hit SynthRenderer::Impl::Trace(const View& v, const Eigen::Vector3d& d, double angle, int px,
                               int py, cv::Vec3f* colour) const {
  Hit hit;
  enum { kNone, kFloor, kBox, kCylinder } what = kNone;
  if (d.z() < -1e-12) {
    hit.t = -v.centre.z() / d.z();
    hit.label = kSynthFloor;
    what = kFloor;
  }
  int box_index = -1, face = 0;
  Eigen::Vector3d d_box = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < v.boxes.size(); ++i) {
    const ViewBox& b = v.boxes[i];
    if (!b.rect.contains(cv::Point(px, py))) continue;
    double t;
    int f;
    Eigen::Vector3d db;
    if (IntersectBox(b, d, &t, &f, &db) && t < hit.t) {
      hit.t = t;
      hit.label = b.label;
      what = kBox;
      box_index = static_cast<int>(i);
      face = f;
      d_box = db;
    }
  }
  const ViewCylinder* cylinder = nullptr;
  bool cylinder_top = false;
  Eigen::Vector3d d_cyl = Eigen::Vector3d::Zero();
  for (const ViewCylinder* c : {&v.can, &v.disc}) {
    if (!c->present || !c->rect.contains(cv::Point(px, py))) continue;
    const Eigen::Vector3d dc = c->cyl_from_room * d;
    double t;
    bool top;
    if (IntersectCylinder(c->radius, c->height, c->origin_in_cyl, dc, &t, &top) && t < hit.t) {
      hit.t = t;
      hit.label = c == &v.can ? kSynthObject : kSynthSupport;
      what = kCylinder;
      cylinder = c;
      cylinder_top = top;
      d_cyl = dc;
    }
  }
  if (!colour) return hit;
  if (what == kNone) {
    *colour = sky;
    return hit;
  }
  // Footprint of the ray on the surface (geometric mean of the two axes of its ellipse).
  Eigen::Vector3d normal;
  cv::Vec3f albedo;
  const Eigen::Vector3d p = v.centre + hit.t * d;
  auto lod_for = [&](double texels_per_m) {
    const double cosine = std::max(std::abs(normal.dot(d)), 0.02);
    return std::log2(std::max(hit.t * angle / std::sqrt(cosine) * texels_per_m, 1e-9));
  };
  if (what == kFloor) {
    normal = Eigen::Vector3d::UnitZ();
    if (v.textured_floor) {
      const Texture& t = textures[kTexFloor];
      const double u = p.x() / floor_tile_m, w = -p.y() / floor_tile_m;
      albedo = SampleTexture(t, u, w, lod_for(t.width() / floor_tile_m), Wrap::kMirror);
    } else {
      albedo = plain_floor;
    }
  } else if (what == kBox) {
    const ViewBox& b = v.boxes[box_index];
    const FaceFrame& ff = BoxFaces()[face];
    const Eigen::Vector3d pb = b.origin_in_box + hit.t * d_box;
    normal = b.box_from_room.transpose() * ff.n;
    const double half_u = std::abs(ff.u.dot(b.half)), half_v = std::abs(ff.v.dot(b.half));
    const double u = 0.5 + 0.5 * ff.u.dot(pb) / half_u, w = 0.5 + 0.5 * ff.v.dot(pb) / half_v;
    const int tex = b.textures[face];
    if (tex < 0) {
      albedo = white;
    } else {
      const Texture& t = textures[tex];
      const double density = std::max(t.width() / (2 * half_u), t.height() / (2 * half_v));
      albedo = SampleTexture(t, u, w, lod_for(density), Wrap::kClamp);
    }
  } else if (cylinder == &v.can) {
    const SynthObject& can = owner->object_;
    const Eigen::Vector3d pc = cylinder->origin_in_cyl + hit.t * d_cyl;
    if (cylinder_top) {
      normal = cylinder->cyl_from_room.transpose() * Eigen::Vector3d::UnitZ();
      albedo = this->can_top;
    } else {
      normal =
          cylinder->cyl_from_room.transpose() * Eigen::Vector3d(pc.x(), pc.y(), 0).normalized();
      double phi = std::atan2(pc.y(), pc.x());
      if (phi < 0) phi += 2 * kPi;
      const Texture& t = textures[kTexCanLabel];
      const double density = t.height() / can.height_m;
      albedo = SampleTexture(t, phi / (2 * kPi), (can.height_m - pc.z()) / can.height_m,
                             lod_for(density), Wrap::kRepeat);
    }
  } else {
    // The turntable disc: the wood photograph on top (turning with it), plain dark rim.
    const Eigen::Vector3d pc = cylinder->origin_in_cyl + hit.t * d_cyl;
    if (cylinder_top) {
      normal = cylinder->cyl_from_room.transpose() * Eigen::Vector3d::UnitZ();
      const Texture& t = textures[kTexDisc];
      const double size = 2 * cylinder->radius;
      albedo = SampleTexture(t, 0.5 + pc.x() / size, 0.5 - pc.y() / size, lod_for(t.width() / size),
                             Wrap::kClamp);
    } else {
      normal =
          cylinder->cyl_from_room.transpose() * Eigen::Vector3d(pc.x(), pc.y(), 0).normalized();
      albedo = disc_side;
    }
  }
  const double shade = owner->options_.ambient + 0.75 * std::max(0.0, normal.dot(light_dir));
  *colour = albedo * static_cast<float>(shade);
  return hit;
}

int SynthRenderer::Impl::CountObjectPixels(const View& v, int cam, int stride) const {
  const CameraIntrinsics& intr = cam == 0 ? owner->calibration_.left : owner->calibration_.right;
  cv::Rect rect = v.can.present ? v.can.rect : cv::Rect();
  for (const ViewBox& b : v.boxes) {
    if (b.label == kSynthObject) rect = b.rect;
  }
  int count = 0;
  for (int y = rect.y + (stride - rect.y % stride) % stride; y < rect.br().y; y += stride) {
    for (int x = rect.x + (stride - rect.x % stride) % stride; x < rect.br().x; x += stride) {
      const float* r = &rays[cam][2 * (static_cast<size_t>(y) * intr.width + x) * samples];
      const Eigen::Vector3d d = v.room_from_cam * Eigen::Vector3d(r[0], r[1], 1).normalized();
      if (Trace(v, d, 0, x, y, nullptr).label == kSynthObject) ++count;
    }
  }
  return count;
}

void SynthRenderer::Impl::RenderCamera(const SynthFrameTruth& f, int cam, cv::Mat* image,
                                       cv::Mat* labels) const {
  const CameraIntrinsics& intr = cam == 0 ? owner->calibration_.left : owner->calibration_.right;
  const View v = MakeView(f, cam, true, true, true);
  const int w = intr.width, h = intr.height, n = samples;
  cv::Mat radiance(h, w, CV_32FC3);
  labels->create(h, w, CV_8UC1);
  const double angle = ray_angle[cam];
  cv::parallel_for_(
      cv::Range(0, h),
      [&](const cv::Range& range) {
        for (int y = range.start; y < range.end; ++y) {
          cv::Vec3f* out = radiance.ptr<cv::Vec3f>(y);
          uint8_t* lab = labels->ptr<uint8_t>(y);
          for (int x = 0; x < w; ++x) {
            const float* r = &rays[cam][2 * (static_cast<size_t>(y) * w + x) * n];
            cv::Vec3f sum(0, 0, 0);
            int counts[kNumLabels] = {};
            for (int k = 0; k < n; ++k) {
              const Eigen::Vector3d d =
                  v.room_from_cam * Eigen::Vector3d(r[2 * k], r[2 * k + 1], 1).normalized();
              cv::Vec3f c;
              ++counts[Trace(v, d, angle, x, y, &c).label];
              sum += c;
            }
            out[x] = sum * (1.0f / n);
            int best = 0;
            for (int l = 1; l < kNumLabels; ++l) {
              if (counts[l] > counts[best]) best = l;
            }
            lab[x] = static_cast<uint8_t>(best);
          }
        }
      },
      std::max(1, h / 16));
  const cv::Vec3d g = gains[cam] * (255.0 * f.exposure);
  cv::multiply(radiance, cv::Scalar(g[0], g[1], g[2]), radiance);
  if (owner->options_.noise_sigma > 0) {
    cv::Mat noise(h, w, CV_32FC3);
    cv::RNG rng(
        StreamSeed(owner->options_.seed, kStreamNoise, 2 * static_cast<uint64_t>(f.index) + cam));
    rng.fill(noise, cv::RNG::NORMAL, 0.0, owner->options_.noise_sigma);
    radiance += noise;
  }
  radiance.convertTo(*image, CV_8UC3);
}

// ---------------------------------------------------------------------------------------------

SynthRenderer::SynthRenderer(const SynthOptions& options)
    : options_(options), impl_(std::make_unique<Impl>()) {
  std::string error;
  if (!options_.Check(&error)) throw Error(error);
  impl_->owner = this;
  calibration_ = MakeSynthCalibration(options_);
  object_ = MakeSynthObject(options_.object);
  const bool scene = options_.kind != SynthKind::kModel;
  const bool turntable = moving_object();
  const double le = Rad(options_.light_elevation_deg), la = Rad(options_.light_azimuth_deg);
  impl_->light_dir =
      Eigen::Vector3d(std::cos(le) * std::cos(la), std::cos(le) * std::sin(la), std::sin(le));

  // Textures (only those the scene shows).
  const std::vector<TextureSpec> specs = TextureSpecs(MakeSynthObject(SynthObjectKind::kBox));
  impl_->textures.resize(kNumTextures);
  std::vector<int> needed;
  if (object_.kind == SynthObjectKind::kBox) {
    for (int i = 0; i < 6; ++i) needed.push_back(kTexBoxPosX + i);
  }
  if (object_.kind == SynthObjectKind::kCan) needed.push_back(kTexCanLabel);
  if (scene) {
    needed.push_back(kTexFloor);
    for (int i = 0; i < kNumDistractorTextures; ++i) needed.push_back(kTexDistractor0 + i);
    needed.push_back(kTexOccluder);
  }
  if (turntable) {
    needed.push_back(kTexDisc);
    needed.push_back(kTexMover);
  }
  for (int i : needed) impl_->textures[i] = LoadTexture(specs[i], options_);

  // Rays: the exact inverse of the distortion model at every sample position.
  const std::vector<cv::Point2f> offsets = SampleOffsets(options_.samples_per_axis);
  impl_->samples = static_cast<int>(offsets.size());
  for (int cam = 0; cam < 2; ++cam) {
    const CameraIntrinsics& intr = cam == 0 ? calibration_.left : calibration_.right;
    const int w = intr.width, h = intr.height, n = impl_->samples;
    impl_->rays[cam].resize(2 * static_cast<size_t>(w) * h * n);
    std::vector<double> row_max(h, 0.0);
    cv::parallel_for_(cv::Range(0, h), [&](const cv::Range& range) {
      for (int y = range.start; y < range.end; ++y) {
        std::vector<cv::Point2d> previous(n);
        for (int x = 0; x < w; ++x) {
          for (int k = 0; k < n; ++k) {
            const cv::Point2d guess = previous[k] + cv::Point2d(1.0 / intr.fx, 0);
            const cv::Point2d p =
                Undistort(intr, x + offsets[k].x, y + offsets[k].y, x > 0 ? &guess : nullptr);
            previous[k] = p;
            float* out = &impl_->rays[cam][2 * ((static_cast<size_t>(y) * w + x) * n + k)];
            out[0] = static_cast<float>(p.x);
            out[1] = static_cast<float>(p.y);
            row_max[y] = std::max(row_max[y], p.x * p.x + p.y * p.y);
          }
        }
      }
    });
    const double max_r2 = *std::max_element(row_max.begin(), row_max.end());
    impl_->max_radius[cam] = std::sqrt(max_r2);
    impl_->ray_angle[cam] = 1.0 / (intr.fx * options_.samples_per_axis);
  }

  // turntable: the fixed rig looks at the object's centre from the room's -y side.
  const double rig_distance =
      options_.orbit_radius_m * (options_.turntable_room_dominates ? 2.4 : 1.0);
  const Eigen::Vector3d room_target(0, 0, kSynthDiscThicknessM + object_.Centre().z());
  if (turntable) {
    const double el = Rad(options_.elevation_deg);
    left_from_room_ =
        LookAt(room_target + rig_distance * Eigen::Vector3d(0, -std::cos(el), std::sin(el)),
               room_target, 0);
  }

  // Distractor boxes around the object (approach: none in the corridor the camera comes down).
  Rng scene_rng(StreamSeed(options_.seed, kStreamScene, 0));
  const double approach_azimuth = scene_rng.Uniform(0, 2 * kPi);
  auto draw_size = [&] {
    return Eigen::Vector3d(scene_rng.Uniform(0.06, 0.14), scene_rng.Uniform(0.05, 0.12),
                           scene_rng.Uniform(0.04, 0.12));
  };
  // A box of footprint radius `radius` at `c` keeps 2 cm from every distractor placed so far.
  auto clear_of_distractors = [&](const Eigen::Vector3d& c, double radius) {
    for (const SynthBox& o : distractors_) {
      if ((o.object_from_box.translation() - c).head<2>().norm() <=
          radius + 0.5 * o.size_m.head<2>().norm() + 0.02)
        return false;
    }
    return true;
  };
  if (turntable) {
    // Around the disc, each inside the left image and never between the rig and the object.
    const int count = options_.turntable_room_dominates ? std::min(12, 2 * options_.distractors)
                                                        : options_.distractors;
    const double ring_max = std::max(0.45, 0.9 * rig_distance);
    const CameraIntrinsics& L = calibration_.left;
    const double reach = object_.IsBox() ? 0.5 * object_.size_m.head<2>().norm() : object_.radius_m;
    const cv::Rect object_rect = impl_->ProjectedRect(
        CylinderEdgePoints(reach, object_.Height(),
                           Eigen::Isometry3d(Eigen::Translation3d(0, 0, kSynthDiscThicknessM))),
        left_from_room_, 0);
    const double object_far = (left_from_room_ * room_target).norm() + reach;
    for (int i = 0, attempts = 0; i < count && attempts < 4000; ++attempts) {
      SynthBox b;
      b.size_m = draw_size();
      const double ring = scene_rng.Uniform(kSynthDiscRadiusM + 0.06, ring_max);
      const double az = scene_rng.Uniform(0, 2 * kPi), yaw = scene_rng.Uniform(0, kPi);
      const Eigen::Vector3d c(ring * std::cos(az), ring * std::sin(az), 0.5 * b.size_m.z());
      const double radius = 0.5 * b.size_m.head<2>().norm();
      if (ring <= kSynthDiscRadiusM + radius + 0.03 || !clear_of_distractors(c, radius)) continue;
      b.object_from_box.linear() =
          Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      b.object_from_box.translation() = c;
      const Eigen::Vector3d q = left_from_room_ * c;
      if (q.z() < 0.1) continue;
      const double x = q.x() / q.z(), y = q.y() / q.z();
      if (x * x + y * y > 0.8 * impl_->max_radius[0] * impl_->max_radius[0]) continue;
      const cv::Point2d uv = Distort(L, x, y);
      const double mx = 0.06 * L.width, my = 0.06 * L.height;
      if (uv.x < mx || uv.y < my || uv.x > L.width - mx || uv.y > L.height - my) continue;
      const cv::Rect r =
          impl_->ProjectedRect(BoxEdgePoints(b.object_from_box, b.size_m), left_from_room_, 0);
      if ((r & object_rect).area() > 0 && q.norm() - 0.5 * b.size_m.norm() < object_far) continue;
      b.texture = kTexDistractor0 + i % kNumDistractorTextures;
      distractors_.push_back(b);
      ++i;
    }
  } else if (scene) {
    for (int i = 0, attempts = 0; i < options_.distractors && attempts < 1000; ++attempts) {
      SynthBox b;
      b.size_m = draw_size();
      const double ring = scene_rng.Uniform(0.2, 0.45), az = scene_rng.Uniform(0, 2 * kPi);
      const double yaw = scene_rng.Uniform(0, kPi);
      if (options_.kind == SynthKind::kApproach) {
        const double diff = std::remainder(az - approach_azimuth, 2 * kPi);
        if (std::abs(diff) < Rad(60)) continue;
      }
      const Eigen::Vector3d c(ring * std::cos(az), ring * std::sin(az), 0.5 * b.size_m.z());
      const double radius = 0.5 * b.size_m.head<2>().norm();
      if (c.head<2>().norm() <= radius + 0.5 * object_.size_m.head<2>().norm() + 0.03 ||
          !clear_of_distractors(c, radius))
        continue;
      b.object_from_box.linear() =
          Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      b.object_from_box.translation() = c;
      b.texture = kTexDistractor0 + i % kNumDistractorTextures;
      distractors_.push_back(b);
      ++i;
    }
  }

  // turntable: the "hand" comes in from one side (seeded), nears the disc's rim and leaves
  // towards the back, on a quadratic curve through the three points, in frames [mover_first,
  // mover_last].
  const int n = options_.FrameCount();
  const int mover_first = static_cast<int>(std::lround(0.30 * (n - 1)));
  const int mover_last = static_cast<int>(std::lround(0.65 * (n - 1)));
  std::array<Eigen::Vector3d, 3> mover_curve;
  if (turntable) {
    const double side = scene_rng.Uniform() < 0.5 ? -1.0 : 1.0;
    const double k = rig_distance / 0.5;  // Start and end outside the view.
    const Eigen::Vector3d start(side * 0.62 * k, -0.10 * k, 0.20);
    const Eigen::Vector3d nearest(side * 0.20, -0.05, 0.13 + scene_rng.Uniform(0.0, 0.02));
    const Eigen::Vector3d end(side * 0.55 * k, 0.35 * k, 0.22);
    mover_curve = {start, 2 * nearest - 0.5 * (start + end), end};
  }

  // Frames.
  const std::string ext = "." + ChoiceName(options_.format);
  std::vector<int> role(n, 0);  // 0 plain, 1 occluded, 2 absent.
  if (options_.kind == SynthKind::kRandom) {
    std::vector<int> order(n);
    for (int i = 0; i < n; ++i) order[i] = i;
    Rng pick(StreamSeed(options_.seed, kStreamPick, 0));
    for (int i = n - 1; i > 0; --i) std::swap(order[i], order[pick.Index(i + 1)]);
    const int occluded = static_cast<int>(std::lround(options_.occluded_ratio * n));
    const int absent =
        std::min(n - occluded, static_cast<int>(std::lround(options_.absent_ratio * n)));
    for (int i = 0; i < occluded; ++i) role[order[i]] = 1;
    for (int i = occluded; i < occluded + absent; ++i) role[order[i]] = 2;
  }
  const Eigen::Vector3d centre = object_.Centre();
  const std::vector<Eigen::Vector3d> corners = ObjectCorners(object_);
  const CameraIntrinsics& L = calibration_.left;
  auto in_view = [&](const Eigen::Isometry3d& left_from_object) {
    const Eigen::Isometry3d right_from_object =
        IsometryOf(calibration_.right_from_left_R, calibration_.right_from_left_t) *
        left_from_object;
    for (const Eigen::Isometry3d* T : {&left_from_object, &right_from_object}) {
      for (const auto& c : corners) {
        const Eigen::Vector3d q = *T * c;
        if (q.z() < 0.1) return false;
        const double x = q.x() / q.z(), y = q.y() / q.z();
        if (x * x + y * y > 0.8 * impl_->max_radius[0] * impl_->max_radius[0]) return false;
        const cv::Point2d uv = Distort(L, x, y);
        const double mx = 0.04 * L.width, my = 0.04 * L.height;
        if (uv.x < mx || uv.y < my || uv.x > L.width - mx || uv.y > L.height - my) return false;
      }
    }
    return true;
  };
  const int probe = std::max(2, L.width / 160);  // Stride of the label counts used for choices.
  for (int i = 0; i < n; ++i) {
    SynthFrameTruth f;
    f.index = i;
    char name[32];
    std::snprintf(name, sizeof(name), "%06d", i);
    f.name = name + ext;
    Rng rng(StreamSeed(options_.seed, kStreamPose, static_cast<uint64_t>(i)));
    f.exposure = std::clamp(std::exp(options_.exposure_jitter * rng.Normal()), 0.7, 1.4);
    f.object_present = role[i] != 2;
    if (options_.kind == SynthKind::kModel) {
      const double az = Rad(options_.orbit_span_deg) * i / n, el = Rad(options_.elevation_deg);
      const Eigen::Vector3d c =
          centre + options_.orbit_radius_m * Eigen::Vector3d(std::cos(el) * std::cos(az),
                                                             std::cos(el) * std::sin(az),
                                                             std::sin(el));
      f.left_from_object = LookAt(c, centre, 0);
    } else if (options_.kind == SynthKind::kApproach) {
      const double s = n > 1 ? static_cast<double>(i) / (n - 1) : 0.0;
      const double smooth = s * s * (3 - 2 * s);
      const double dist =
          options_.max_distance_m + (options_.min_distance_m - options_.max_distance_m) * smooth;
      const double el = Rad(35 + 25 * smooth);
      const double az = approach_azimuth + Rad(8) * std::sin(2 * kPi * 1.5 * s);
      const Eigen::Vector3d c =
          centre + dist * Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                                          std::sin(el));
      const Eigen::Vector3d aim = centre + Eigen::Vector3d(0, 0, 0.01 * std::sin(2 * kPi * s));
      f.left_from_object = LookAt(c, aim, Rad(3) * std::sin(2 * kPi * 0.8 * s));
    } else if (turntable) {
      const double theta = -0.5 * kPi - Rad(options_.orbit_span_deg) * i / n;
      f.room_from_object = Eigen::Translation3d(0, 0, kSynthDiscThicknessM) *
                           Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ());
      f.left_from_object = left_from_room_ * f.room_from_object;
      if (n >= 4 && i >= mover_first && i <= mover_last) {
        const double s = static_cast<double>(i - mover_first) / (mover_last - mover_first);
        const Eigen::Vector3d p = (1 - s) * (1 - s) * mover_curve[0] +
                                  2 * s * (1 - s) * mover_curve[1] + s * s * mover_curve[2];
        f.mover_present = true;
        f.mover.size_m = Eigen::Vector3d(0.16, 0.08, 0.035);
        f.mover.texture = kTexMover;
        // Long axis towards the turntable's axis, tipped down a little, wobbling.
        f.mover.object_from_box.linear() =
            (Eigen::AngleAxisd(std::atan2(-p.y(), -p.x()), Eigen::Vector3d::UnitZ()) *
             Eigen::AngleAxisd(Rad(15), Eigen::Vector3d::UnitY()) *
             Eigen::AngleAxisd(Rad(10) * std::sin(2 * kPi * s), Eigen::Vector3d::UnitX()))
                .toRotationMatrix();
        f.mover.object_from_box.translation() = p;
      }
    } else {
      // Independent views; keep the object inside both images and mostly clear of distractors.
      SynthFrameTruth probe_frame = f;
      probe_frame.object_present = true;
      bool found = false;
      Eigen::Isometry3d fallback = Eigen::Isometry3d::Identity();
      bool have_fallback = false;
      for (int attempt = 0; attempt < 300 && !found; ++attempt) {
        const double dist = rng.Uniform(options_.min_distance_m, options_.max_distance_m);
        const double el = Rad(rng.Uniform(25, 70)), az = rng.Uniform(0, 2 * kPi);
        const Eigen::Vector3d c =
            centre + dist * Eigen::Vector3d(std::cos(el) * std::cos(az),
                                            std::cos(el) * std::sin(az), std::sin(el));
        const double spread = 0.25 * dist;
        const Eigen::Vector3d aim =
            centre + Eigen::Vector3d(rng.Uniform(-spread, spread), rng.Uniform(-spread, spread),
                                     rng.Uniform(-0.3, 0.3) * spread);
        probe_frame.left_from_object = LookAt(c, aim, Rad(rng.Uniform(-12, 12)));
        if (!in_view(probe_frame.left_from_object)) continue;
        bool inside_distractor = false;
        for (const SynthBox& d : distractors_) {
          inside_distractor |= (d.object_from_box.inverse() * c).cwiseAbs().maxCoeff() <
                               0.5 * d.size_m.maxCoeff() + 0.05;
        }
        if (inside_distractor) continue;
        if (!have_fallback) fallback = probe_frame.left_from_object, have_fallback = true;
        const int alone =
            impl_->CountObjectPixels(impl_->MakeView(probe_frame, 0, false, false, true), 0, probe);
        const int seen =
            impl_->CountObjectPixels(impl_->MakeView(probe_frame, 0, true, false, true), 0, probe);
        found = alone > 0 && seen >= 0.97 * alone;
      }
      f.left_from_object = found ? probe_frame.left_from_object : fallback;
      if (role[i] == 1) {
        // An occluder card facing the camera halfway to the object, shifted sideways until it
        // hides the drawn fraction of the object.
        const double target = rng.Uniform(0.2, 0.4);
        const double s = rng.Uniform(0.4, 0.6), theta = rng.Uniform(0, 2 * kPi);
        const Eigen::Isometry3d object_from_left = f.left_from_object.inverse();
        const Eigen::Vector3d c = object_from_left.translation();
        const Eigen::Vector3d x = object_from_left.linear().col(0),
                              y = object_from_left.linear().col(1);
        const double reach = object_.BoundingRadius() * s;
        SynthFrameTruth t = f;
        t.occluded = true;
        t.occluder.object_from_box.linear() = object_from_left.linear();
        t.occluder.size_m = Eigen::Vector3d(2.2 * reach, 2.2 * reach, 0.003);
        t.occluder.texture = kTexOccluder;
        const int alone =
            impl_->CountObjectPixels(impl_->MakeView(t, 0, false, false, true), 0, probe);
        auto fraction_at = [&](double offset) {
          t.occluder.object_from_box.translation() =
              c + s * (centre - c) + offset * (std::cos(theta) * x + std::sin(theta) * y);
          const int seen =
              impl_->CountObjectPixels(impl_->MakeView(t, 0, false, true, true), 0, probe);
          return alone > 0 ? 1.0 - static_cast<double>(seen) / alone : 0.0;
        };
        double lo = 0, hi = 2.5 * reach;  // fraction(lo) ~ 1, fraction(hi) = 0
        for (int it = 0; it < 14; ++it) {
          const double mid = 0.5 * (lo + hi);
          (fraction_at(mid) > target ? lo : hi) = mid;
        }
        fraction_at(0.5 * (lo + hi));
        f.occluded = true;
        f.occluder = t.occluder;
      }
    }
    frames_.push_back(f);
  }

  // Measured truth per frame: what the left image shows (pixel-centre-ish rays, every pixel).
  cv::parallel_for_(cv::Range(0, n), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      SynthFrameTruth& f = frames_[i];
      if (!f.object_present) continue;
      const int alone = impl_->CountObjectPixels(impl_->MakeView(f, 0, false, false, true), 0, 1);
      f.object_pixels = impl_->CountObjectPixels(impl_->MakeView(f, 0, true, true, true), 0, 1);
      f.occluded_fraction = alone > 0 ? 1.0 - static_cast<double>(f.object_pixels) / alone : 0.0;
    }
  });
}

SynthRenderer::~SynthRenderer() = default;

SynthStereoImages SynthRenderer::Render(const SynthFrameTruth& frame) const {
  SynthStereoImages out;
  impl_->RenderCamera(frame, 0, &out.left, &out.left_labels);
  impl_->RenderCamera(frame, 1, &out.right, &out.right_labels);
  return out;
}

namespace {

// `room`: the box is posed in the room frame of a turntable capture (not the object frame).
nlohmann::json BoxJson(const SynthBox& b, bool room = false) {
  return {
      {room ? "T_room_from_box" : "T_object_from_box", MatrixToJson(b.object_from_box.matrix())},
      {"size_m", {b.size_m.x(), b.size_m.y(), b.size_m.z()}}};
}

// gt.json text: one line per top-level field and per frame (readable, diff-friendly).
std::string GroundTruthText(const nlohmann::json& j) {
  std::string text = "{\n";
  bool first = true;
  for (auto it = j.begin(); it != j.end(); ++it) {
    text += first ? "" : ",\n";
    first = false;
    text += " " + nlohmann::json(it.key()).dump() + ": ";
    if (it.key() == "frames" || it.key() == "distractors") {
      text += "[";
      for (size_t i = 0; i < it.value().size(); ++i) {
        text += (i ? ",\n  " : "\n  ") + it.value()[i].dump();
      }
      text += it.value().empty() ? "]" : "\n ]";
    } else {
      text += it.value().dump();
    }
  }
  return text + "\n}\n";
}

}  // namespace

nlohmann::json SynthRenderer::GroundTruthJson() const {
  nlohmann::json j;
  const bool moving = moving_object();
  j["kind"] = ChoiceName(options_.kind);
  j["seed"] = options_.seed;
  j["scene"] = moving ? "moving-object" : "static-object";
  nlohmann::json obj = {{"kind", ChoiceName(object_.kind)}};
  if (object_.IsBox()) {
    obj["size_m"] = {object_.size_m.x(), object_.size_m.y(), object_.size_m.z()};
  } else {
    obj["radius_m"] = object_.radius_m;
    obj["height_m"] = object_.height_m;
  }
  j["object"] = obj;
  j["image_size"] = {options_.width, options_.height};
  j["frame_convention"] =
      "T_left_from_object maps point_in_object to the unrectified left camera (x right, y down, z "
      "forward), metres; object origin at the base centre on the floor z=0, z up, x along the "
      "longest side";
  if (moving) {
    j["room_convention"] =
        "turntable: the object turns in the room; T_left_from_room (constant) maps room points to "
        "the left camera, room origin on the floor at the turntable axis, z up; per frame "
        "T_left_from_object = T_left_from_room * T_room_from_object, the object's base (origin) "
        "on the disc's top; distractors and the mover are posed in the room (T_room_from_box)";
    j["T_left_from_room"] = MatrixToJson(left_from_room_.matrix());
    j["turntable"] = {{"radius_m", kSynthDiscRadiusM}, {"thickness_m", kSynthDiscThicknessM}};
  }
  OptionRegistry registry;
  SynthOptions copy = options_;
  copy.Register(&registry);
  j["options"] = registry.ToJson()["synth"];
  j["distractors"] = nlohmann::json::array();
  for (const SynthBox& d : distractors_) j["distractors"].push_back(BoxJson(d, moving));
  nlohmann::json frames = nlohmann::json::array();
  for (const SynthFrameTruth& f : frames_) {
    nlohmann::json fj = {{"name", f.name},
                         {"T_left_from_object", MatrixToJson(f.left_from_object.matrix())},
                         {"object_present", f.object_present},
                         {"occluded", f.occluded},
                         {"occluded_fraction", f.occluded_fraction},
                         {"object_pixels", f.object_pixels},
                         {"exposure", f.exposure}};
    if (f.occluded) fj["occluder"] = BoxJson(f.occluder);
    if (moving) {
      fj["T_room_from_object"] = MatrixToJson(f.room_from_object.matrix());
      fj["mover_present"] = f.mover_present;
      if (f.mover_present) fj["mover"] = BoxJson(f.mover, true);
    }
    frames.push_back(fj);
  }
  j["frames"] = frames;
  return j;
}

SynthCaptureSummary RenderSynthCapture(const SynthOptions& options, const std::string& out_dir,
                                       bool overwrite, Progress* progress) {
  Stopwatch watch;
  if (out_dir.empty()) throw Error("synth: no output folder given");
  std::error_code ec;
  const fs::path out = fs::path(out_dir).lexically_normal();
  if (fs::exists(out, ec)) {
    if (!fs::is_directory(out, ec))
      throw Error("synth: output " + out_dir + " exists and is not a folder");
    if (!fs::is_empty(out, ec) && !overwrite) {
      throw Error("synth: output folder " + out_dir +
                  " exists and is not empty (use --force to replace it)");
    }
  }
  BeginStage(progress, "prepare", 0);
  SynthRenderer renderer(options);
  CheckCancelled(progress);

  const fs::path parent = out.has_parent_path() ? out.parent_path() : fs::path(".");
  fs::create_directories(parent, ec);
  const fs::path tmp = parent / (out.filename().string() + ".tmp-" + std::to_string(::getpid()));
  fs::remove_all(tmp, ec);
  if (!fs::create_directories(tmp / "left", ec) || !fs::create_directories(tmp / "right", ec)) {
    throw Error("synth: cannot create " + tmp.string() + ": " + ec.message());
  }
  SynthCaptureSummary summary;
  try {
    WriteCalibrationYaml(renderer.calibration(), (tmp / "calibration.yaml").string());
    std::vector<int> params;
    if (options.format == ImageFormat::kJpg)
      params = {cv::IMWRITE_JPEG_QUALITY, options.jpeg_quality};
    BeginStage(progress, "render", renderer.size());
    for (size_t i = 0; i < renderer.size(); ++i) {
      CheckCancelled(progress);
      const SynthFrameTruth& f = renderer.frame(i);
      const SynthStereoImages images = renderer.RenderFrame(i);
      for (const auto& [side, image] :
           {std::pair<const char*, const cv::Mat*>{"left", &images.left},
            {"right", &images.right}}) {
        const std::string path = (tmp / side / f.name).string();
        if (!cv::imwrite(path, *image, params)) throw Error("synth: cannot write " + path);
      }
      summary.frames_with_object += f.object_present ? 1 : 0;
      summary.frames_occluded += f.occluded ? 1 : 0;
      Advance(progress, i + 1);
    }
    WriteFileAtomic((tmp / "gt.json").string(), GroundTruthText(renderer.GroundTruthJson()));
    CheckCancelled(progress);
    if (fs::exists(out, ec)) fs::remove_all(out, ec);
    fs::rename(tmp, out, ec);
    if (ec)
      throw Error("synth: cannot rename " + tmp.string() + " to " + out.string() + ": " +
                  ec.message());
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  summary.path = out.string();
  summary.frames = static_cast<int>(renderer.size());
  summary.seconds = watch.ElapsedSeconds();
  summary.seconds_per_frame = summary.frames > 0 ? summary.seconds / summary.frames : 0;
  return summary;
}

}  // namespace aerograsp
