#include "modeling/runtime/test_model_fixture.h"

#include <cmath>
#include <map>
#include <memory>
#include <tuple>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "io/options.h"
#include "io/rectify.h"
#include "modeling/features/features.h"
#include "modeling/runtime/stereo_features.h"
#include "modeling/synth/synth.h"

namespace aerograsp {
namespace {

bool InsideObject(const SynthObject& object, const Eigen::Vector3d& p) {
  if (object.IsBox()) {
    return ((p - object.Centre()).cwiseAbs() - 0.5 * object.size_m).maxCoeff() <= 0;
  }
  return std::hypot(p.x(), p.y()) <= object.radius_m && p.z() >= 0 && p.z() <= object.height_m;
}

// Where the ray from `origin` through `p` first enters the object, searched within `reach` of p
// along the ray; false when it does not enter there.
bool EntryPoint(const SynthObject& object, const Eigen::Vector3d& origin, const Eigen::Vector3d& p,
                double reach, Eigen::Vector3d* entry) {
  const Eigen::Vector3d dir = (p - origin).normalized();
  const double s0 = (p - origin).norm();
  constexpr double kStep = 0.0005;
  double outside = s0 - reach;
  if (InsideObject(object, origin + outside * dir)) return false;
  for (double s = outside + kStep; s <= s0 + reach; s += kStep) {
    if (!InsideObject(object, origin + s * dir)) {
      outside = s;
      continue;
    }
    double inside = s;
    for (int i = 0; i < 30; ++i) {
      const double mid = 0.5 * (outside + inside);
      (InsideObject(object, origin + mid * dir) ? inside : outside) = mid;
    }
    *entry = origin + inside * dir;
    return true;
  }
  return false;
}

// Up to `keep` descriptors of one point: the medoid, then repeatedly the one farthest from those
// chosen while that distance exceeds `far` (the modeling stage's rule, modeling/build.h).
std::vector<int> Representatives(const std::vector<cv::Mat>& rows, const std::vector<int>& ids,
                                 int norm_type, int keep, double far) {
  const size_t n = ids.size();
  std::vector<double> dist(n * n, 0);
  for (size_t a = 0; a < n; ++a) {
    for (size_t b = a + 1; b < n; ++b) {
      dist[a * n + b] = dist[b * n + a] = DescriptorDistance(rows[ids[a]], rows[ids[b]], norm_type);
    }
  }
  size_t medoid = 0;
  double best = 1e300;
  for (size_t a = 0; a < n; ++a) {
    double sum = 0;
    for (size_t b = 0; b < n; ++b) sum += dist[a * n + b];
    if (sum < best) best = sum, medoid = a;
  }
  std::vector<size_t> chosen = {medoid};
  while (static_cast<int>(chosen.size()) < keep) {
    size_t pick = n;
    double pick_distance = far;
    for (size_t a = 0; a < n; ++a) {
      double nearest = 1e300;
      for (size_t c : chosen) nearest = std::min(nearest, dist[a * n + c]);
      if (nearest > pick_distance) pick_distance = nearest, pick = a;
    }
    if (pick == n) break;
    chosen.push_back(pick);
  }
  std::vector<int> out;
  for (size_t c : chosen) out.push_back(ids[c]);
  return out;
}

// One renderer per orbit of `o`, each with the next seed.
std::vector<std::unique_ptr<SynthRenderer>> MakeOrbits(const TruthModelOptions& o) {
  SynthOptions so;
  so.kind = SynthKind::kModel;
  so.object = o.object;
  so.frames = o.frames;
  so.width = o.width;
  so.height = o.height;
  so.seed = o.seed;
  std::vector<std::unique_ptr<SynthRenderer>> renderers;
  for (const auto& [radius, elevation] : o.orbits) {
    so.orbit_radius_m = radius;
    so.elevation_deg = elevation;
    renderers.push_back(std::make_unique<SynthRenderer>(so));
    ++so.seed;
  }
  return renderers;
}

// The points merged so far (sum and count of the features merged into each), and a grid of
// `cell`-sized cells holding their ids by where each was first seen.
struct MergedPoints {
  double cell = 0;
  std::vector<Eigen::Vector3d> sums;
  std::vector<int> counts;
  std::map<std::tuple<int, int, int>, std::vector<int>> grid;

  // The id of a point within `radius` of `p` (searched in the neighbouring cells), else of a new
  // one; `p` is added to it.
  int Add(const Eigen::Vector3d& p, double radius) {
    const auto key = std::make_tuple(static_cast<int>(std::floor(p.x() / cell)),
                                     static_cast<int>(std::floor(p.y() / cell)),
                                     static_cast<int>(std::floor(p.z() / cell)));
    int found = -1;
    for (int dx = -1; dx <= 1 && found < 0; ++dx) {
      for (int dy = -1; dy <= 1 && found < 0; ++dy) {
        for (int dz = -1; dz <= 1 && found < 0; ++dz) {
          auto it =
              grid.find({std::get<0>(key) + dx, std::get<1>(key) + dy, std::get<2>(key) + dz});
          if (it == grid.end()) continue;
          for (int id : it->second) {
            if ((sums[id] / counts[id] - p).norm() < radius) {
              found = id;
              break;
            }
          }
        }
      }
    }
    if (found < 0) {
      found = static_cast<int>(sums.size());
      sums.push_back(Eigen::Vector3d::Zero());
      counts.push_back(0);
      grid[key].push_back(found);
    }
    sums[found] += p;
    counts[found] += 1;
    return found;
  }
};

// Every frame of one orbit: its stereo features, in the object frame by the true pose, kept
// near the true surface (snapped onto it if asked), merged into `points`; each kept feature's
// descriptor row goes to `rows` and its point to `model->descriptor_point`.
void AddOrbitFeatures(const SynthRenderer& renderer, const RectifiedStereo& rect,
                      const Eigen::Matrix4d& left_from_left_rect, const FeatureExtractor& extractor,
                      const TruthModelOptions& o, MergedPoints* points, std::vector<cv::Mat>* rows,
                      Model* model) {
  StereoMatchOptions stereo;
  for (size_t i = 0; i < renderer.size(); ++i) {
    const SynthStereoImages images = renderer.RenderFrame(i);
    cv::Mat lg, rg, lr_img, rr_img;
    cv::cvtColor(images.left, lg, cv::COLOR_BGR2GRAY);
    cv::cvtColor(images.right, rg, cv::COLOR_BGR2GRAY);
    rect.Rectify(lg, rg, &lr_img, &rr_img);
    const StereoFeatures f = ComputeStereoFeatures(lr_img, rr_img, rect, extractor, stereo);
    const Eigen::Matrix4d object_from_left_rect =
        renderer.frame(i).left_from_object.inverse().matrix() * left_from_left_rect;
    const Eigen::Vector3d camera_in_object = object_from_left_rect.block<3, 1>(0, 3);
    for (size_t k = 0; k < f.size_pairs(); ++k) {
      Eigen::Vector3d p = object_from_left_rect.block<3, 3>(0, 0) * f.point_in_cam[k] +
                          object_from_left_rect.block<3, 1>(0, 3);
      if (DistanceToObjectSurface(renderer.object(), p) > o.max_surface_distance_m) continue;
      if (o.snap_to_surface &&
          !EntryPoint(renderer.object(), camera_in_object, p, o.max_depth_difference_m, &p)) {
        continue;
      }
      const int found = points->Add(p, o.merge_radius_m);
      rows->push_back(f.descriptors.row(static_cast<int>(k)));
      model->descriptor_point.push_back(static_cast<uint32_t>(found));
    }
  }
}

// At most max_descriptors_per_point rows per point, as a built model keeps: the model's
// descriptors and descriptor_point (on entry, the point of each of `rows`).
void KeepDescriptors(const std::vector<cv::Mat>& rows, size_t num_points,
                     const FeatureExtractor& extractor, const TruthModelOptions& o, Model* model) {
  std::vector<std::vector<int>> per_point(num_points);
  for (size_t r = 0; r < rows.size(); ++r) per_point[model->descriptor_point[r]].push_back(int(r));
  model->descriptor_point.clear();
  std::vector<cv::Mat> kept;
  const double far = extractor.binary() ? o.distinct_descriptors * rows.front().cols * 8
                                        : 2 * o.distinct_descriptors;
  for (size_t point = 0; point < per_point.size(); ++point) {
    const std::vector<int> ids =
        o.max_descriptors_per_point > 0
            ? Representatives(rows, per_point[point], extractor.norm_type(),
                              o.max_descriptors_per_point, far)
            : per_point[point];
    for (int r : ids) {
      kept.push_back(rows[r]);
      model->descriptor_point.push_back(static_cast<uint32_t>(point));
    }
  }
  cv::vconcat(kept, model->descriptors);
}

// The merged points (their means) with grey colours and counts, and their bounding box.
void SetPoints(const MergedPoints& points, Model* model) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
  for (size_t i = 0; i < points.sums.size(); ++i) {
    const Eigen::Vector3d p = points.sums[i] / points.counts[i];
    model->points_in_object.push_back(p.cast<float>());
    model->colors.push_back({200, 200, 200});
    model->observation_counts.push_back(static_cast<uint32_t>(points.counts[i]));
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  model->bbox_min_in_object = lo;
  model->bbox_max_in_object = hi;
}

// The grasp "top": from above, at the centre of the object's top.
Grasp TopGrasp(const SynthObject& object) {
  Grasp top;
  top.name = "top";
  top.position_in_object = Eigen::Vector3d(0, 0, object.Height());
  top.approach_in_object = Eigen::Vector3d(0, 0, -1);
  top.closing_in_object = Eigen::Vector3d(0, 1, 0);
  return top;
}

}  // namespace

Model BuildTruthModel(const TruthModelOptions& o) {
  const std::vector<std::unique_ptr<SynthRenderer>> renderers = MakeOrbits(o);
  const SynthRenderer& first = *renderers.front();
  const RectifiedStereo rect = RectifiedStereo::Compute(first.calibration());
  Eigen::Matrix4d left_from_left_rect;
  const cv::Matx44d lr = rect.LeftFromLeftRect();
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) left_from_left_rect(r, c) = lr(r, c);
  }
  FeatureOptions fo;
  fo.type = o.feature_type;
  fo.max_features = o.max_features;
  FeatureExtractor extractor(fo);

  Model model;
  model.name = "truth-" + ChoiceName(o.object);
  model.features = fo.ToConfig();
  model.camera = {rect.width, rect.height, rect.f, rect.cx, rect.cy, rect.baseline_m};
  MergedPoints points;
  points.cell = o.merge_radius_m;
  std::vector<cv::Mat> rows;
  for (const auto& orbit : renderers) {
    AddOrbitFeatures(*orbit, rect, left_from_left_rect, extractor, o, &points, &rows, &model);
  }
  KeepDescriptors(rows, points.sums.size(), extractor, o, &model);
  SetPoints(points, &model);
  model.grasps.push_back(TopGrasp(first.object()));
  return model;
}

}  // namespace aerograsp
