#include "modeling/segmentation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <tuple>
#include <unordered_map>

#include <Eigen/Eigenvalues>
#include <opencv2/core.hpp>

#include "io/error.h"
#include "io/options.h"

namespace aerograsp {
namespace {

bool ParseCropBox(const std::string& text, Eigen::Vector3d* lo, Eigen::Vector3d* hi) {
  std::stringstream s(text);
  double v[6];
  char comma;
  for (int i = 0; i < 6; ++i) {
    if (!(s >> v[i])) return false;
    if (i < 5 && !(s >> comma && comma == ',')) return false;
  }
  *lo = Eigen::Vector3d(v[0], v[1], v[2]);
  *hi = Eigen::Vector3d(v[3], v[4], v[5]);
  return (lo->array() < hi->array()).all();
}

// Euclidean clusters on a hash grid; returns a cluster label per point (-1 for skipped points).
std::vector<int> Cluster(const std::vector<Eigen::Vector3d>& pts, const std::vector<char>& use,
                         double radius, int* num_clusters) {
  auto key = [&](const Eigen::Vector3d& p) {
    const long x = static_cast<long>(std::floor(p.x() / radius));
    const long y = static_cast<long>(std::floor(p.y() / radius));
    const long z = static_cast<long>(std::floor(p.z() / radius));
    return std::make_tuple(x, y, z);
  };
  struct Hash {
    size_t operator()(const std::tuple<long, long, long>& k) const {
      return static_cast<size_t>(std::get<0>(k) * 73856093L ^ std::get<1>(k) * 19349663L ^
                                 std::get<2>(k) * 83492791L);
    }
  };
  std::unordered_map<std::tuple<long, long, long>, std::vector<int>, Hash> grid;
  for (size_t i = 0; i < pts.size(); ++i) {
    if (use[i]) grid[key(pts[i])].push_back(static_cast<int>(i));
  }
  std::vector<int> label(pts.size(), -1);
  int next = 0;
  for (size_t seed = 0; seed < pts.size(); ++seed) {
    if (!use[seed] || label[seed] >= 0) continue;
    std::vector<int> stack = {static_cast<int>(seed)};
    label[seed] = next;
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      const auto [kx, ky, kz] = key(pts[static_cast<size_t>(i)]);
      for (long dx = -1; dx <= 1; ++dx)
        for (long dy = -1; dy <= 1; ++dy)
          for (long dz = -1; dz <= 1; ++dz) {
            auto it = grid.find(std::make_tuple(kx + dx, ky + dy, kz + dz));
            if (it == grid.end()) continue;
            for (int j : it->second) {
              if (label[static_cast<size_t>(j)] >= 0) continue;
              if ((pts[static_cast<size_t>(j)] - pts[static_cast<size_t>(i)]).norm() > radius)
                continue;
              label[static_cast<size_t>(j)] = next;
              stack.push_back(j);
            }
          }
    }
    ++next;
  }
  *num_clusters = next;
  return label;
}

// For each point, how many others lie within `radius` (hash grid).
std::vector<int> NeighbourCounts(const std::vector<Eigen::Vector3d>& pts, double radius) {
  auto cell = [&](const Eigen::Vector3d& p, int axis) {
    return static_cast<long>(std::floor(p[axis] / radius));
  };
  std::map<std::tuple<long, long, long>, std::vector<int>> grid;
  for (size_t i = 0; i < pts.size(); ++i) {
    grid[{cell(pts[i], 0), cell(pts[i], 1), cell(pts[i], 2)}].push_back(static_cast<int>(i));
  }
  std::vector<int> count(pts.size(), 0);
  for (size_t i = 0; i < pts.size(); ++i) {
    const long x = cell(pts[i], 0), y = cell(pts[i], 1), z = cell(pts[i], 2);
    for (long dx = -1; dx <= 1; ++dx)
      for (long dy = -1; dy <= 1; ++dy)
        for (long dz = -1; dz <= 1; ++dz) {
          const auto it = grid.find({x + dx, y + dy, z + dz});
          if (it == grid.end()) continue;
          for (int j : it->second) {
            count[i] +=
                j != static_cast<int>(i) && (pts[static_cast<size_t>(j)] - pts[i]).norm() <= radius;
          }
        }
  }
  return count;
}

// Direction (radians from the first axis) of the long side of the smallest rectangle holding the
// footprint between its 1st and 99th percentiles along both sides: like the minimum-area
// rectangle, but a few stray points do not turn it.
double FootprintAngle(const std::vector<cv::Point2f>& footprint) {
  std::vector<double> u(footprint.size()), v(footprint.size());
  auto spread = [](std::vector<double>& w) {
    const size_t lo = w.size() / 100, hi = w.size() - 1 - w.size() / 100;
    std::nth_element(w.begin(), w.begin() + static_cast<long>(lo), w.end());
    const double a = w[lo];
    std::nth_element(w.begin(), w.begin() + static_cast<long>(hi), w.end());
    return w[hi] - a;
  };
  auto sides = [&](double angle, double* along, double* across) {
    const double c = std::cos(angle), s = std::sin(angle);
    for (size_t i = 0; i < footprint.size(); ++i) {
      u[i] = c * footprint[i].x + s * footprint[i].y;
      v[i] = -s * footprint[i].x + c * footprint[i].y;
    }
    *along = spread(u);
    *across = spread(v);
  };
  double best_angle = 0, best_area = std::numeric_limits<double>::max();
  auto scan = [&](double from, double to, double step) {
    for (double angle = from; angle < to; angle += step) {
      double along, across;
      sides(angle, &along, &across);
      if (along * across < best_area) {
        best_area = along * across;
        best_angle = along >= across ? angle : angle + M_PI / 2;
      }
    }
  };
  const double degree = M_PI / 180;
  scan(0, 90 * degree, 1 * degree);
  const double coarse = std::fmod(best_angle, M_PI / 2);
  scan(coarse - degree, coarse + degree, 0.05 * degree);
  return best_angle;
}

// What a support plane must be: normal within `max_tilt_deg` of `up`, the cameras above it when
// `cameras_above`, and few points more than three thresholds below it (at most 3 % of all and a
// quarter of those on it: a plane through the object leaves a whole part of it below).
struct SupportRules {
  Eigen::Vector3d up;
  double max_tilt_deg;
  bool cameras_above;
  Eigen::Vector3d mean_camera;
  double threshold;
};

struct PlaneFit {
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ();  // n . p = d on the plane, n towards `up`.
  double d = 0;
  int inliers = 0;
};

// Points within the threshold of the plane through a, b, c as a support plane; -1 when it breaks a
// rule. The plane's normal is returned facing up.
int SupportInliers(const std::vector<Eigen::Vector3d>& pts, const Eigen::Vector3d& a,
                   const Eigen::Vector3d& b, const Eigen::Vector3d& c, const SupportRules& r,
                   PlaneFit* plane) {
  Eigen::Vector3d nrm = (b - a).cross(c - a);
  if (nrm.norm() < 1e-9) return -1;
  nrm.normalize();
  if (nrm.dot(r.up) < 0) nrm = -nrm;
  if (nrm.dot(r.up) < std::cos(r.max_tilt_deg * M_PI / 180.0)) return -1;
  const double d = nrm.dot(a);
  // The cameras look down on a support plane (not at the back of the object's front face).
  if (r.cameras_above && nrm.dot(r.mean_camera) - d < 0) return -1;
  int count = 0, below = 0;
  for (const auto& p : pts) {
    const double h = nrm.dot(p) - d;
    count += std::abs(h) < r.threshold ? 1 : 0;
    below += h < -3 * r.threshold ? 1 : 0;
  }
  // A support plane has (almost) everything above it; this rejects the object's own top.
  if (below > static_cast<int>(0.03 * static_cast<double>(pts.size())) || 4 * below > count)
    return -1;
  plane->n = nrm;
  plane->d = d;
  return count;
}

// RANSAC over planes through three points drawn from `sample`; keeps the best in `best`.
void SampleSupport(const std::vector<Eigen::Vector3d>& pts, const std::vector<size_t>& sample,
                   int iterations, const SupportRules& rules, std::mt19937* rng, PlaneFit* best) {
  if (sample.size() < 3) return;
  std::uniform_int_distribution<size_t> pick(0, sample.size() - 1);
  for (int it = 0; it < iterations; ++it) {
    const Eigen::Vector3d& a = pts[sample[pick(*rng)]];
    const Eigen::Vector3d& b = pts[sample[pick(*rng)]];
    const Eigen::Vector3d& c = pts[sample[pick(*rng)]];
    PlaneFit p;
    p.inliers = SupportInliers(pts, a, b, c, rules, &p);
    if (p.inliers > best->inliers) *best = p;
  }
}

// Normal of the plane holding the most points (any orientation).
Eigen::Vector3d LargestPlaneNormal(const std::vector<Eigen::Vector3d>& pts, double threshold,
                                   std::mt19937* rng) {
  Eigen::Vector3d best_n = Eigen::Vector3d::UnitZ();
  if (pts.size() < 3) return best_n;
  std::uniform_int_distribution<size_t> pick(0, pts.size() - 1);
  int best = 0;
  for (int it = 0; it < 300; ++it) {
    const Eigen::Vector3d& a = pts[pick(*rng)];
    Eigen::Vector3d nrm = (pts[pick(*rng)] - a).cross(pts[pick(*rng)] - a);
    if (nrm.norm() < 1e-9) continue;
    nrm.normalize();
    const double d = nrm.dot(a);
    int count = 0;
    for (const auto& p : pts) count += std::abs(nrm.dot(p) - d) < threshold ? 1 : 0;
    if (count > best) {
      best = count;
      best_n = nrm;
    }
  }
  return best_n;
}

// Indices of the lowest layer of points along `u`: the first `width`-thick slab from the bottom
// (past the lowest 1 %, which may be stray points) that holds `min_count` points, with one more
// width on either side for the tilt of `u` against the true plane.
std::vector<size_t> LowestLayer(const std::vector<Eigen::Vector3d>& pts, const Eigen::Vector3d& u,
                                size_t min_count, double width) {
  std::vector<std::pair<double, size_t>> h(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) h[i] = {u.dot(pts[i]), i};
  std::sort(h.begin(), h.end());
  std::vector<size_t> layer;
  for (size_t j = h.size() / 100, k = j; j < h.size(); ++j) {
    while (k < h.size() && h[k].first <= h[j].first + width) ++k;
    if (k - j < min_count) continue;
    for (const auto& [height, i] : h) {
      if (height >= h[j].first - width && height <= h[j].first + 2 * width) layer.push_back(i);
    }
    break;
  }
  return layer;
}

}  // namespace

bool SegmentOptions::Check(std::string* error) const {
  if (!CheckRegistered(*this, error)) return false;
  auto fail = [error](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  Eigen::Vector3d lo, hi;
  if (!crop_box.empty() && !ParseCropBox(crop_box, &lo, &hi)) {
    return fail("segment.crop_box: expected xmin,ymin,zmin,xmax,ymax,zmax with min < max, got '" +
                crop_box + "'");
  }
  if (mode == SegmentMode::kCrop && crop_box.empty()) {
    return fail("segment.mode crop needs segment.crop_box");
  }
  return true;
}

void SegmentOptions::Register(OptionRegistry* r) {
  r->AddChoice("segment.mode", &mode,
               "Object segmentation: support plane + largest central cluster, plane only, crop box "
               "only, or none");
  r->Add("segment.plane_threshold_m", &plane_threshold_m, "Support plane inlier distance, m")
      .Range(1e-4, 0.1);
  r->Add("segment.min_plane_fraction", &min_plane_fraction,
         "Fewest points (fraction) on the support plane")
      .Range(0, 1);
  r->Add("segment.min_plane_fraction_moving", &min_plane_fraction_moving,
         "... when the views do not orbit (moving-object captures)")
      .Range(0, 1);
  r->Add("segment.cluster_radius_m", &cluster_radius_m, "Cluster linking distance, m")
      .Range(1e-3, 0.5);
  r->Add("segment.max_axis_distance_fraction", &max_axis_distance_fraction,
         "Background beyond this fraction of the orbit radius from its axis")
      .Range(0.05, 10);
  r->Add("segment.crop_box", &crop_box,
         "Crop box in the object frame: xmin,ymin,zmin,xmax,ymax,zmax (m)");
}

SegmentationResult SegmentObject(const std::vector<Eigen::Vector3d>& pts,
                                 const std::vector<Rigid3>& left_rect_from_world,
                                 const SegmentOptions& o, bool cameras_orbit) {
  SegmentationResult out;
  const size_t n = pts.size();
  out.keep.assign(n, 1);
  if (n == 0 || left_rect_from_world.empty()) return out;

  // Camera centres and viewing directions in the world frame.
  std::vector<Eigen::Vector3d> centres, axes;
  for (const auto& T : left_rect_from_world) {
    const Rigid3 world_from_cam = T.inverse();
    centres.push_back(world_from_cam.translation());
    axes.push_back(world_from_cam.linear().col(2));
  }
  // Point nearest to all optical axes (the orbit's centre of attention).
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (size_t k = 0; k < centres.size(); ++k) {
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - axes[k] * axes[k].transpose();
    A += P;
    b += P * centres[k];
  }
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& p : pts) centre += p;
  centre /= static_cast<double>(n);
  if (std::abs(A.determinant()) > 1e-9) centre = A.ldlt().solve(b);

  // Up from the orbit: normal of the plane through the camera centres, pointing to the cameras.
  Eigen::Vector3d mean_c = Eigen::Vector3d::Zero();
  for (const auto& c : centres) mean_c += c;
  mean_c /= static_cast<double>(centres.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& c : centres) cov += (c - mean_c) * (c - mean_c).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  Eigen::Vector3d up = eig.eigenvalues()(1) > 1e-6 ? Eigen::Vector3d(eig.eigenvectors().col(0))
                                                   : Eigen::Vector3d(-axes[0]);
  Eigen::Vector3d mean_axis = Eigen::Vector3d::Zero();
  for (const auto& a : axes) mean_axis += a;
  if (up.dot(mean_axis) > 0) up = -up;
  out.up_source = "camera orbit";
  // Views that do not orbit (the object turned before a still rig, a short arc): no orbit axis;
  // the rig is taken to be upright, and the support plane may be tilted up to 75 deg from the
  // images' mean up direction, with the cameras above it.
  double max_plane_tilt_deg = 25;
  if (!cameras_orbit) {
    Eigen::Vector3d image_down = Eigen::Vector3d::Zero();
    for (const auto& T : left_rect_from_world) image_down += T.inverse().linear().col(1);
    up = -image_down.normalized();
    out.up_source = "image up";
    max_plane_tilt_deg = 75;
  }
  double orbit_radius = 0;
  for (const auto& c : centres) {
    const Eigen::Vector3d d = c - centre;
    orbit_radius += (d - d.dot(up) * up).norm();
  }
  orbit_radius /= static_cast<double>(centres.size());

  // Support plane: RANSAC over all points, then over the lowest layer of points along the up
  // direction and along the normal of the largest plane (an object's top is parallel to what it
  // stands on), which finds a support that holds only a few percent of the points.
  double plane_d = 0;  // up . p = plane_d on the plane.
  if (o.mode == SegmentMode::kAuto || o.mode == SegmentMode::kPlane) {
    std::mt19937 rng(12345);
    const SupportRules rules{up, max_plane_tilt_deg, !cameras_orbit, mean_c, o.plane_threshold_m};
    std::vector<size_t> all(n);
    for (size_t i = 0; i < n; ++i) all[i] = i;
    PlaneFit fit;
    SampleSupport(pts, all, 500, rules, &rng, &fit);
    const double min_fraction = cameras_orbit ? o.min_plane_fraction : o.min_plane_fraction_moving;
    const size_t min_count =
        std::max<size_t>(12, static_cast<size_t>(min_fraction * static_cast<double>(n)));
    for (const Eigen::Vector3d& dir : {up, LargestPlaneNormal(pts, o.plane_threshold_m, &rng)}) {
      Eigen::Vector3d u = dir;
      if (u.dot(mean_c - centre) < 0) u = -u;
      SampleSupport(pts, LowestLayer(pts, u, min_count, 4 * o.plane_threshold_m), 200, rules, &rng,
                    &fit);
    }
    const int best = fit.inliers;
    const Eigen::Vector3d best_n = fit.n;
    const double best_d = fit.d;
    if (best >= static_cast<int>(min_count)) {
      // Refine with a least-squares fit to the inliers.
      Eigen::Vector3d m = Eigen::Vector3d::Zero();
      std::vector<Eigen::Vector3d> in;
      for (const auto& p : pts) {
        if (std::abs(best_n.dot(p) - best_d) < o.plane_threshold_m) in.push_back(p);
      }
      for (const auto& p : in) m += p;
      m /= static_cast<double>(in.size());
      Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
      for (const auto& p : in) c += (p - m) * (p - m).transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> pe(c);
      Eigen::Vector3d nrm = pe.eigenvectors().col(0);
      if (nrm.dot(up) < 0) nrm = -nrm;
      up = nrm;
      plane_d = nrm.dot(m);
      out.plane_found = true;
      out.plane_inliers = static_cast<int>(in.size());
      out.up_source = "support plane";
      for (size_t i = 0; i < n; ++i) {
        if (up.dot(pts[i]) - plane_d < o.plane_threshold_m * 1.5) out.keep[i] = 0;
      }
    }
  }

  if (o.mode == SegmentMode::kAuto) {
    if (cameras_orbit) {
      for (size_t i = 0; i < n; ++i) {
        const Eigen::Vector3d d = pts[i] - centre;
        if ((d - d.dot(up) * up).norm() > o.max_axis_distance_fraction * orbit_radius)
          out.keep[i] = 0;
      }
    }
    int num_clusters = 0;
    const std::vector<int> label = Cluster(pts, out.keep, o.cluster_radius_m, &num_clusters);
    std::vector<int> size(static_cast<size_t>(num_clusters), 0);
    for (int l : label) {
      if (l >= 0) ++size[static_cast<size_t>(l)];
    }
    const int chosen =
        num_clusters ? static_cast<int>(std::max_element(size.begin(), size.end()) - size.begin())
                     : -1;
    for (size_t i = 0; i < n; ++i) {
      if (label[i] != chosen) out.keep[i] = 0;
    }
  }

  // Frame axes: z = up, x from the footprint's minimum-area rectangle.
  Eigen::Vector3d ex = Eigen::Vector3d::UnitX();
  if (std::abs(ex.dot(up)) > 0.9) ex = Eigen::Vector3d::UnitY();
  ex = (ex - ex.dot(up) * up).normalized();
  const Eigen::Vector3d ey = up.cross(ex);
  std::vector<cv::Point2f> footprint;
  std::vector<double> heights;
  for (size_t i = 0; i < n; ++i) {
    if (!out.keep[i]) continue;
    footprint.emplace_back(static_cast<float>(ex.dot(pts[i])), static_cast<float>(ey.dot(pts[i])));
    heights.push_back(up.dot(pts[i]));
  }
  if (footprint.size() < 3) {
    out.num_kept = static_cast<int>(footprint.size());
    return out;
  }
  // Robust extremes: a few stray points must not move the base or the footprint's centre.
  auto percentile = [](std::vector<double> v, double q) {
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())))];
  };
  if (!out.plane_found) plane_d = percentile(heights, 0.003);
  const double angle = FootprintAngle(footprint);
  const Eigen::Vector3d x_axis = std::cos(angle) * ex + std::sin(angle) * ey;
  const Eigen::Vector3d y_axis = up.cross(x_axis);
  std::vector<double> xs, ys;
  for (size_t i = 0; i < n; ++i) {
    if (!out.keep[i]) continue;
    xs.push_back(x_axis.dot(pts[i]));
    ys.push_back(y_axis.dot(pts[i]));
  }
  const double cx = 0.5 * (percentile(xs, 0.01) + percentile(xs, 0.99));
  const double cy = 0.5 * (percentile(ys, 0.01) + percentile(ys, 0.99));
  const Eigen::Vector3d origin = cx * x_axis + cy * y_axis + plane_d * up;
  Eigen::Matrix3d world_R_object;
  world_R_object.col(0) = x_axis;
  world_R_object.col(1) = up.cross(x_axis);
  world_R_object.col(2) = up;
  Rigid3 world_from_object = Rigid3::Identity();
  world_from_object.linear() = world_R_object;
  world_from_object.translation() = origin;
  out.object_from_world = world_from_object.inverse();

  Eigen::Vector3d lo, hi;
  const bool crop = !o.crop_box.empty() && ParseCropBox(o.crop_box, &lo, &hi);
  std::vector<Eigen::Vector3d> kept_in_object;
  for (size_t i = 0; i < n; ++i) {
    if (o.mode == SegmentMode::kNone) out.keep[i] = 1;
    if (!out.keep[i] && o.mode != SegmentMode::kCrop) continue;
    const Eigen::Vector3d p = out.object_from_world * pts[i];
    if (crop) {
      out.keep[i] = (p.array() >= lo.array()).all() && (p.array() <= hi.array()).all();
    }
    if (out.keep[i]) kept_in_object.push_back(p);
  }
  out.num_kept = static_cast<int>(kept_in_object.size());
  ObjectExtent(kept_in_object, o, &out.bbox_min_in_object, &out.bbox_max_in_object);
  return out;
}

template <typename Vec>
void ObjectExtent(const std::vector<Vec>& points_in_object, const SegmentOptions& o,
                  Eigen::Vector3d* lo, Eigen::Vector3d* hi) {
  *lo = Eigen::Vector3d::Constant(1e9);
  *hi = Eigen::Vector3d::Constant(-1e9);
  std::vector<Eigen::Vector3d> pts;
  for (const auto& p : points_in_object) pts.push_back(p.template cast<double>());
  // A lone point (no other within a cluster radius, as when the points that linked it to the
  // object were dropped for their error) does not stretch an object's extent.
  std::vector<char> use(pts.size(), 1);
  if (o.mode == SegmentMode::kAuto) {
    const std::vector<int> neighbours = NeighbourCounts(pts, o.cluster_radius_m);
    size_t lone = 0;
    for (size_t i = 0; i < pts.size(); ++i) {
      use[i] = neighbours[i] > 0;
      lone += !use[i];
    }
    if (lone == pts.size()) use.assign(pts.size(), 1);
  }
  for (size_t i = 0; i < pts.size(); ++i) {
    if (!use[i]) continue;
    *lo = lo->cwiseMin(pts[i]);
    *hi = hi->cwiseMax(pts[i]);
  }
  if (pts.empty()) {
    *lo = *hi = Eigen::Vector3d::Zero();
    return;
  }
  lo->z() = std::min(0.0, lo->z());
}

template void ObjectExtent(const std::vector<Eigen::Vector3d>&, const SegmentOptions&,
                           Eigen::Vector3d*, Eigen::Vector3d*);
template void ObjectExtent(const std::vector<Eigen::Vector3f>&, const SegmentOptions&,
                           Eigen::Vector3d*, Eigen::Vector3d*);

}  // namespace aerograsp
