#include "modeling/grasp/grasp.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <unordered_map>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "io/error.h"
#include "io/options.h"
#include "io/progress.h"

namespace aerograsp {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// Uniform grid over points for radius queries.
class PointGrid {
 public:
  PointGrid(const std::vector<Eigen::Vector3d>& points, double cell)
      : points_(points), cell_(cell) {
    for (size_t i = 0; i < points.size(); ++i) cells_[Key(Cell(points[i]))].push_back(i);
  }

  template <typename F>
  void ForEachWithin(const Eigen::Vector3d& q, double radius, F&& f) const {
    const Eigen::Vector3i c = Cell(q);
    const int reach = static_cast<int>(std::ceil(radius / cell_));
    const double r2 = radius * radius;
    for (int dx = -reach; dx <= reach; ++dx) {
      for (int dy = -reach; dy <= reach; ++dy) {
        for (int dz = -reach; dz <= reach; ++dz) {
          const auto it = cells_.find(Key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (size_t j : it->second) {
            if ((points_[j] - q).squaredNorm() <= r2) f(j);
          }
        }
      }
    }
  }

 private:
  Eigen::Vector3i Cell(const Eigen::Vector3d& p) const {
    return Eigen::Vector3i(static_cast<int>(std::floor(p.x() / cell_)),
                           static_cast<int>(std::floor(p.y() / cell_)),
                           static_cast<int>(std::floor(p.z() / cell_)));
  }
  static int64_t Key(const Eigen::Vector3i& c) {
    return (static_cast<int64_t>(c.x() & 0x1FFFFF) << 42) |
           (static_cast<int64_t>(c.y() & 0x1FFFFF) << 21) | static_cast<int64_t>(c.z() & 0x1FFFFF);
  }

  const std::vector<Eigen::Vector3d>& points_;
  double cell_;
  std::unordered_map<int64_t, std::vector<size_t>> cells_;
};

// One point per occupied voxel: the one nearest the voxel's centre.
std::vector<size_t> ThinOnVoxels(const std::vector<Eigen::Vector3d>& points, double voxel) {
  std::vector<size_t> kept;
  if (voxel <= 0) {
    for (size_t i = 0; i < points.size(); ++i) kept.push_back(i);
    return kept;
  }
  std::unordered_map<int64_t, std::pair<size_t, double>> best;
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d v = points[i] / voxel;
    const Eigen::Vector3d c(std::floor(v.x()), std::floor(v.y()), std::floor(v.z()));
    const double d = (v - c - Eigen::Vector3d::Constant(0.5)).squaredNorm();
    const int64_t key = (static_cast<int64_t>(static_cast<int>(c.x()) & 0x1FFFFF) << 42) |
                        (static_cast<int64_t>(static_cast<int>(c.y()) & 0x1FFFFF) << 21) |
                        static_cast<int64_t>(static_cast<int>(c.z()) & 0x1FFFFF);
    auto it = best.find(key);
    if (it == best.end() || d < it->second.second) best[key] = {i, d};
  }
  for (const auto& kv : best) kept.push_back(kv.second.first);
  std::sort(kept.begin(), kept.end());
  return kept;
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) / kDeg;
}

// The score of grasp `g` whose contacts' normals are `cone_angle_deg` off its closing line, on
// an object with bounding-box `centre` and half-diagonal `radius`.
GraspScore ScoreParts(const Grasp& g, double cone_angle_deg, const Eigen::Vector3d& centre,
                      double radius, const GraspSuggestOptions& options) {
  GraspScore sc;
  sc.friction = 1.0 - cone_angle_deg / (std::atan(options.friction) / kDeg);
  sc.width = std::clamp(
      (options.gripper.max_opening_m - g.opening_width_m) / (0.25 * options.gripper.max_opening_m),
      0.0, 1.0);
  sc.centre = std::max(0.0, 1.0 - (g.position_in_object - centre).norm() / radius);
  sc.approach = 0.5 * (1.0 - g.approach_in_object.normalized().z());
  const double wsum = options.weight_friction + options.weight_width + options.weight_centre +
                      options.weight_approach;
  sc.total = (options.weight_friction * sc.friction + options.weight_width * sc.width +
              options.weight_centre * sc.centre + options.weight_approach * sc.approach) /
             wsum;
  return sc;
}

// The model's points in double precision.
std::vector<Eigen::Vector3d> PointsOf(const Model& model) {
  std::vector<Eigen::Vector3d> points;
  points.reserve(model.num_points());
  for (const Eigen::Vector3f& p : model.points_in_object) points.push_back(p.cast<double>());
  return points;
}

// The centre of the points' bounding box and its half-diagonal (at least 1e-6 m).
void BoundingBall(const std::vector<Eigen::Vector3d>& points, Eigen::Vector3d* centre,
                  double* radius) {
  Eigen::Vector3d lo = points[0], hi = points[0];
  for (const Eigen::Vector3d& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  *centre = 0.5 * (lo + hi);
  *radius = std::max(0.5 * (hi - lo).norm(), 1e-6);
}

// Approach axis for a closing axis: straight down made perpendicular to it; when the closing axis
// is (nearly) vertical, horizontal towards the centre.
Eigen::Vector3d ApproachFor(const Eigen::Vector3d& closing, const Eigen::Vector3d& position,
                            const Eigen::Vector3d& centre) {
  const Eigen::Vector3d down(0, 0, -1);
  Eigen::Vector3d a = down - down.dot(closing) * closing;
  if (a.norm() > 0.1) return a.normalized();
  Eigen::Vector3d inward = centre - position;
  inward.z() = 0;
  inward -= inward.dot(closing) * closing;
  if (inward.norm() < 1e-6) inward = closing.unitOrthogonal();
  return inward.normalized();
}

bool Finite(const Eigen::Vector3d& v) { return v.allFinite(); }

}  // namespace

bool GripperOptions::Check(std::string* error) const { return CheckRegistered(*this, error); }

void GripperOptions::Register(OptionRegistry* r) {
  r->Add("gripper.max_opening_m", &max_opening_m, "Largest opening between the fingers, m")
      .Range(0.005, 1);
  r->Add("gripper.finger_length_m", &finger_length_m, "Finger length along the approach axis, m")
      .Range(0.001, 1);
  r->Add("gripper.finger_width_m", &finger_width_m, "Finger extent across the closing plane, m")
      .Range(0.001, 1);
  r->Add("gripper.finger_thickness_m", &finger_thickness_m,
         "Finger extent along the closing axis, m")
      .Range(0.001, 1);
  r->Add("gripper.palm_depth_m", &palm_depth_m, "Palm extent along the approach axis, m")
      .Range(0.001, 1);
}

std::vector<GripperBox> GripperBoxes(double opening_m, const GripperOptions& o) {
  const double half = 0.5 * opening_m + 0.5 * o.finger_thickness_m;
  const double finger_z = -0.5 * o.finger_length_m;
  std::vector<GripperBox> boxes;
  boxes.push_back({"left finger", Eigen::Vector3d(-half, 0, finger_z),
                   Eigen::Vector3d(o.finger_thickness_m, o.finger_width_m, o.finger_length_m)});
  boxes.push_back({"right finger", Eigen::Vector3d(half, 0, finger_z),
                   Eigen::Vector3d(o.finger_thickness_m, o.finger_width_m, o.finger_length_m)});
  boxes.push_back({"palm", Eigen::Vector3d(0, 0, -o.finger_length_m - 0.5 * o.palm_depth_m),
                   Eigen::Vector3d(opening_m + 2 * o.finger_thickness_m, o.finger_width_m * 1.5,
                                   o.palm_depth_m)});
  return boxes;
}

std::vector<Eigen::Vector3d> GripperCornersInObject(const Grasp& grasp, const GripperOptions& o) {
  const Eigen::Matrix4d object_from_grasp = grasp.ObjectFromGrasp();
  std::vector<Eigen::Vector3d> corners;
  for (const GripperBox& box : GripperBoxes(grasp.opening_width_m, o)) {
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d s((k & 1) ? 0.5 : -0.5, (k & 2) ? 0.5 : -0.5, (k & 4) ? 0.5 : -0.5);
      const Eigen::Vector3d p = box.centre_in_grasp + box.size.cwiseProduct(s);
      corners.push_back(object_from_grasp.block<3, 3>(0, 0) * p +
                        object_from_grasp.block<3, 1>(0, 3));
    }
  }
  return corners;
}

bool GraspSuggestOptions::Check(std::string* error) const {
  if (!CheckRegistered(*this, error)) return false;
  auto fail = [error](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (weight_friction + weight_width + weight_centre + weight_approach <= 0) {
    return fail("grasp.weight_* must not all be zero");
  }
  if (min_width_m + 2 * finger_clearance_m >= gripper.max_opening_m) {
    return fail(
        "grasp.min_width_m + 2 * grasp.finger_clearance_m must be below "
        "gripper.max_opening_m");
  }
  return true;
}

void GraspSuggestOptions::Register(OptionRegistry* r) {
  r->Add("grasp.friction", &friction, "Friction coefficient mu (cone half-angle atan(mu))")
      .Range(0.01, 10);
  r->Add("grasp.top", &top, "Number of suggestions").Range(1, 1000);
  r->Add("grasp.normal_radius_m", &normal_radius_m, "Neighbourhood radius of the normal PCA, m")
      .Range(0.0005, 1);
  r->Add("grasp.min_normal_neighbors", &min_normal_neighbors, "Fewest neighbours for a normal")
      .Range(3, 1000);
  r->Add("grasp.voxel_m", &voxel_m, "Contact candidates: one point per voxel of this side, m")
      .Range(0, 1);
  r->Add("grasp.min_width_m", &min_width_m, "Narrowest grasp, m").Range(0, 2);
  r->Add("grasp.finger_clearance_m", &finger_clearance_m,
         "Free space on each side: opening = width + 2 * this, m")
      .Range(0, 1);
  r->Add("grasp.plane_clearance_m", &plane_clearance_m,
         "The gripper stays this far above the support plane, m")
      .Range(-1, 1);
  r->Add("grasp.approach_distance_m", &approach_distance_m,
         "Pre-grasp stand-off of suggested grasps, m")
      .Range(0, 2);
  r->Add("grasp.weight_friction", &weight_friction, "Score weight: friction-cone alignment")
      .Range(0, 100);
  r->Add("grasp.weight_width", &weight_width, "Score weight: margin to the maximum opening")
      .Range(0, 100);
  r->Add("grasp.weight_centre", &weight_centre, "Score weight: closeness to the centre of mass")
      .Range(0, 100);
  r->Add("grasp.weight_approach", &weight_approach, "Score weight: approach from above")
      .Range(0, 100);
  r->Add("grasp.pad_contacts", &pad_contacts,
         "Also pair each contact with the far side its finger pad's sweep meets");
  r->Add("grasp.max_surface_variation", &max_surface_variation,
         "Pad contacts: largest PCA surface variation (smallest eigenvalue / sum) at the contact")
      .Range(0, 1);
  r->Add("grasp.contact_depth_m", &contact_depth_m,
         "Pad contacts: points this close to the outermost one form the contact, m")
      .Range(0.0001, 0.05);
  r->Add("grasp.nms_distance_m", &nms_distance_m,
         "Suppress candidates this close to a better one, m")
      .Range(0, 1);
  r->Add("grasp.nms_angle_deg", &nms_angle_deg,
         "... and with a closing axis within this angle, deg")
      .Range(0, 90);
  gripper.Register(r);
}

std::vector<Eigen::Vector3d> EstimateNormals(const std::vector<Eigen::Vector3d>& points,
                                             double radius_m, int min_neighbors,
                                             const Eigen::Vector3d& centre) {
  return EstimateNormals(points, radius_m, min_neighbors, centre, nullptr);
}

std::vector<Eigen::Vector3d> EstimateNormals(const std::vector<Eigen::Vector3d>& points,
                                             double radius_m, int min_neighbors,
                                             const Eigen::Vector3d& centre,
                                             std::vector<double>* variation) {
  const PointGrid grid(points, radius_m);
  if (variation) variation->assign(points.size(), 1.0);
  std::vector<Eigen::Vector3d> normals(points.size(), Eigen::Vector3d::Zero());
  for (size_t i = 0; i < points.size(); ++i) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
    int n = 0;
    grid.ForEachWithin(points[i], radius_m, [&](size_t j) {
      sum += points[j];
      outer += points[j] * points[j].transpose();
      ++n;
    });
    if (n < min_neighbors) continue;
    const Eigen::Vector3d mean = sum / n;
    const Eigen::Matrix3d cov = outer / n - mean * mean.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    Eigen::Vector3d normal = eig.eigenvectors().col(0);
    if (variation) {
      const double sum_eig = eig.eigenvalues().sum();
      (*variation)[i] = sum_eig > 0 ? std::max(0.0, eig.eigenvalues()[0]) / sum_eig : 1.0;
    }
    if (normal.dot(points[i] - centre) < 0) normal = -normal;
    normals[i] = normal.normalized();
  }
  return normals;
}

GraspScore ScoreGrasp(const std::vector<Eigen::Vector3d>& points, const Grasp& grasp,
                      const GraspSuggestOptions& options) {
  std::string error;
  if (!options.Check(&error)) throw Error("grasp suggestion options: " + error);
  GraspScore sc;
  sc.total = -1;
  if (points.size() < 10) return sc;
  Eigen::Vector3d centre;
  double radius = 0;
  BoundingBall(points, &centre, &radius);
  const std::vector<Eigen::Vector3d> normals =
      EstimateNormals(points, options.normal_radius_m, options.min_normal_neighbors, centre);
  const Eigen::Vector3d c = grasp.closing_in_object.normalized();
  const Eigen::Vector3d a = grasp.approach_in_object.normalized();
  const double half_opening = 0.5 * grasp.opening_width_m;
  const double half_width = 0.5 * options.gripper.finger_width_m;
  const double half_length = 0.5 * options.gripper.finger_length_m;
  int side_a = -1, side_b = -1;  // Outermost contacts at -c and at +c.
  double t_a = 0, t_b = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d d = points[i] - grasp.position_in_object;
    const double t = d.dot(c), s = d.dot(a);
    if (std::abs(s) > half_length || (d - t * c - s * a).norm() > half_width) continue;
    if (std::abs(t) > half_opening || normals[i].squaredNorm() < 0.5) continue;
    if (t < 0 && (side_a < 0 || t < t_a)) side_a = static_cast<int>(i), t_a = t;
    if (t > 0 && (side_b < 0 || t > t_b)) side_b = static_cast<int>(i), t_b = t;
  }
  if (side_a < 0 || side_b < 0) return sc;
  const double cone_deg = std::atan(options.friction) / kDeg;
  const double cone = std::max(AngleDeg(c, -normals[side_a]), AngleDeg(-c, -normals[side_b]));
  if (cone > cone_deg) return sc;
  return ScoreParts(grasp, cone, centre, radius, options);
}

GraspScore ScoreGrasp(const Model& model, const Grasp& grasp, const GraspSuggestOptions& options) {
  return ScoreGrasp(PointsOf(model), grasp, options);
}

GraspSuggestResult SuggestGrasps(const Model& model, const GraspSuggestOptions& options,
                                 Progress* progress, const Eigen::Matrix4d* camera_from_object,
                                 const ArmOptions& arm) {
  return SuggestGrasps(PointsOf(model), options, progress, camera_from_object, arm);
}

GraspSuggestResult SuggestGrasps(const std::vector<Eigen::Vector3d>& points,
                                 const GraspSuggestOptions& options, Progress* progress,
                                 const Eigen::Matrix4d* camera_from_object, const ArmOptions& arm) {
  const Stopwatch watch;
  std::string error;
  if (!options.Check(&error)) throw Error("grasp suggestion options: " + error);
  if (camera_from_object && !arm.Check(&error)) throw Error("arm options: " + error);
  if (points.size() < 10) {
    throw Error("grasp suggestion needs at least 10 model points, the model has " +
                std::to_string(points.size()));
  }
  GraspSuggestResult result;
  for (const Eigen::Vector3d& p : points) {
    if (!Finite(p)) throw Error("grasp suggestion: a model point is not finite");
  }
  Eigen::Vector3d centre;
  double radius = 0;
  BoundingBall(points, &centre, &radius);
  result.centre_in_object = centre;

  BeginStage(progress, "normals", 0);
  std::vector<double> variation;
  const std::vector<Eigen::Vector3d> normals = EstimateNormals(
      points, options.normal_radius_m, options.min_normal_neighbors, centre, &variation);
  std::vector<size_t> contacts;
  for (size_t i : ThinOnVoxels(points, options.voxel_m)) {
    if (normals[i].squaredNorm() > 0.5) contacts.push_back(i);
  }
  result.contact_candidates = static_cast<int>(contacts.size());
  CheckCancelled(progress);

  const double cone_deg = std::atan(options.friction) / kDeg;
  const double max_width = options.gripper.max_opening_m - 2 * options.finger_clearance_m;

  std::vector<GraspSuggestion> candidates;
  // Plane and reach checks, then the score; kept candidates go to `candidates`.
  auto finish = [&](GraspSuggestion s) {
    Grasp& g = s.grasp;
    g.opening_width_m =
        std::min(s.width_m + 2 * options.finger_clearance_m, options.gripper.max_opening_m);
    g.approach_distance_m = options.approach_distance_m;
    for (const Eigen::Vector3d& c : GripperCornersInObject(g, options.gripper)) {
      if (c.z() < options.plane_clearance_m) {
        ++result.rejected_plane;
        return;
      }
    }
    if (camera_from_object) {
      s.arm = GraspReach(g, *camera_from_object, arm);
      if (!s.arm.reachable) {
        ++result.rejected_reach;
        return;
      }
    }
    s.score = ScoreParts(g, s.cone_angle_deg, centre, radius, options);
    g.quality = std::clamp(s.score.total, 0.0, 1.0);
    candidates.push_back(std::move(s));
  };

  BeginStage(progress, "antipodal pairs", contacts.size());
  for (size_t ia = 0; ia < contacts.size(); ++ia) {
    if (ia % 64 == 0) {
      CheckCancelled(progress);
      Advance(progress, ia);
    }
    const size_t a = contacts[ia];
    for (size_t ib = ia + 1; ib < contacts.size(); ++ib) {
      const size_t b = contacts[ib];
      const Eigen::Vector3d ab = points[b] - points[a];
      const double width = ab.norm();
      if (width < options.min_width_m || width > max_width || width <= 0) continue;
      const Eigen::Vector3d d = ab / width;
      const double angle_a = AngleDeg(d, -normals[a]);
      if (angle_a > cone_deg) continue;
      const double angle_b = AngleDeg(-d, -normals[b]);
      if (angle_b > cone_deg) continue;
      ++result.antipodal_pairs;

      GraspSuggestion s;
      s.point_a = static_cast<uint32_t>(a);
      s.point_b = static_cast<uint32_t>(b);
      s.contact_a = points[a];
      s.contact_b = points[b];
      s.normal_a = normals[a];
      s.normal_b = normals[b];
      s.width_m = width;
      s.cone_angle_deg = std::max(angle_a, angle_b);
      Grasp& g = s.grasp;
      g.position_in_object = 0.5 * (points[a] + points[b]);
      g.closing_in_object = d;
      g.approach_in_object = ApproachFor(d, g.position_in_object, centre);
      finish(std::move(s));
    }
  }
  Advance(progress, contacts.size());

  if (options.pad_contacts) {
    // Flat finger pads: the finger at contact a presses along d = -n_a; the other finger meets
    // the object's far side wherever it first touches it inside the pad's sweep.
    const double half_pad = 0.5 * options.gripper.finger_width_m;
    const double depth = options.contact_depth_m;
    for (size_t a : contacts) {
      // Only flat neighbourhoods: near an edge the normal leans between the faces.
      if (variation[a] > options.max_surface_variation) continue;
      const Eigen::Vector3d d = -normals[a];
      const Eigen::Vector3d z = ApproachFor(d, points[a], centre);
      const Eigen::Vector3d y = z.cross(d);
      // Points in the pad's sweep: across the pad within half its width, along the approach from
      // the fingertip level (a's) back over the finger length.
      double near = 1e9, far = -1e9, far_wide = -1e9;
      size_t far_index = a;
      std::vector<std::pair<double, size_t>> swept;
      for (size_t q = 0; q < points.size(); ++q) {
        const Eigen::Vector3d r = points[q] - points[a];
        const double u = std::abs(r.dot(y));
        if (u > 2 * half_pad) continue;
        const double v = r.dot(z);
        if (v > depth || v < -options.gripper.finger_length_m) continue;
        const double x = r.dot(d);
        if (x < -max_width) continue;
        far_wide = std::max(far_wide, x);
        if (u > half_pad) continue;
        swept.push_back({x, q});
        near = std::min(near, x);
        if (x > far) {
          far = x;
          far_index = q;
        }
      }
      // Something sticks out in front of a: the pad would meet that first. Or the object reaches
      // farther just beside the pad: the pad's sweep missed the far side (few points there).
      if (near < -2 * depth || far_wide > far + 2 * depth) continue;
      // Both sides as the mean of the points within `depth` of the extremes (robust to noise).
      Eigen::Vector3d near_sum = Eigen::Vector3d::Zero(), far_sum = Eigen::Vector3d::Zero();
      int near_n = 0, far_n = 0;
      for (const auto& [x, q] : swept) {
        if (x <= near + depth) {
          near_sum += points[q];
          ++near_n;
        }
        if (x >= far - depth) {
          far_sum += points[q];
          ++far_n;
        }
      }
      const Eigen::Vector3d ca = near_sum / near_n, cb = far_sum / far_n;
      const double width = (cb - ca).dot(d);
      if (width < options.min_width_m || width > max_width) continue;
      // Both pads push along +-d; the grasp holds when the line between the contacts lies in
      // both friction cones around d.
      const double angle = AngleDeg(d, cb - ca);
      if (angle > cone_deg) continue;
      ++result.antipodal_pairs;
      GraspSuggestion s;
      s.point_a = static_cast<uint32_t>(a);
      s.point_b = static_cast<uint32_t>(far_index);
      s.contact_a = ca;
      s.contact_b = cb;
      s.normal_a = normals[a];
      s.normal_b = d;
      s.width_m = width;
      s.cone_angle_deg = angle;
      Grasp& g = s.grasp;
      // Fingertips at the deeper of the two contacts, centred between the pads.
      const double tip = std::max((ca - points[a]).dot(z), (cb - points[a]).dot(z));
      g.position_in_object = points[a] + 0.5 * ((ca + cb) - 2 * points[a]).dot(d) * d + tip * z +
                             0.5 * ((ca + cb) - 2 * points[a]).dot(y) * y;
      g.closing_in_object = d;
      g.approach_in_object = z;
      finish(std::move(s));
    }
  }

  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const GraspSuggestion& x, const GraspSuggestion& y) {
                     return x.score.total > y.score.total;
                   });
  const double nms_cos = std::cos(options.nms_angle_deg * kDeg);
  for (GraspSuggestion& c : candidates) {
    if (static_cast<int>(result.suggestions.size()) >= options.top) break;
    bool suppressed = false;
    for (const GraspSuggestion& kept : result.suggestions) {
      const double dist = (c.grasp.position_in_object - kept.grasp.position_in_object).norm();
      const double cosang = std::abs(c.grasp.closing_in_object.dot(kept.grasp.closing_in_object));
      if (dist <= options.nms_distance_m && cosang >= nms_cos) {
        suppressed = true;
        break;
      }
    }
    if (suppressed) continue;
    c.grasp.name = "suggested-" + std::to_string(result.suggestions.size() + 1);
    result.suggestions.push_back(std::move(c));
  }
  result.seconds = watch.ElapsedSeconds();
  return result;
}

ArmSolution GraspReach(const Grasp& grasp, const Eigen::Matrix4d& camera_from_object,
                       const ArmOptions& arm) {
  const Eigen::Vector4d p(grasp.position_in_object.x(), grasp.position_in_object.y(),
                          grasp.position_in_object.z(), 1.0);
  const Eigen::Vector4d in_arm = arm.ArmFromCamera() * camera_from_object * p;
  return SolveArmIk(in_arm.head<3>(), arm);
}

Grasp MakeGrasp(const std::string& name, const Eigen::Vector3d& position,
                const Eigen::Vector3d& approach, const Eigen::Vector3d& closing,
                double opening_width_m, double approach_distance_m) {
  const std::string what = "grasp '" + name + "': ";
  if (name.empty()) throw Error("a grasp needs a name");
  if (!Finite(position)) throw Error(what + "the position is not finite");
  if (!Finite(approach) || approach.norm() < 1e-9) {
    throw Error(what + "the approach axis is zero or not finite");
  }
  if (!Finite(closing) || closing.norm() < 1e-9) {
    throw Error(what + "the closing axis is zero or not finite");
  }
  const Eigen::Vector3d a = approach.normalized();
  Eigen::Vector3d c = closing.normalized();
  const double off = std::abs(90.0 - AngleDeg(a, c));
  if (off > 2.0) {
    std::ostringstream s;
    s << what << "the approach and closing axes must be orthogonal; they are " << std::fixed
      << std::setprecision(1) << AngleDeg(a, c) << " deg apart";
    throw Error(s.str());
  }
  c = (c - c.dot(a) * a).normalized();
  if (!(opening_width_m > 0) || !std::isfinite(opening_width_m)) {
    throw Error(what + "the opening width must be positive");
  }
  if (!(approach_distance_m >= 0) || !std::isfinite(approach_distance_m)) {
    throw Error(what + "the approach distance must not be negative");
  }
  Grasp g;
  g.name = name;
  g.position_in_object = position;
  g.approach_in_object = a;
  g.closing_in_object = c;
  g.opening_width_m = opening_width_m;
  g.approach_distance_m = approach_distance_m;
  g.Validate();
  return g;
}

Grasp AimGraspApproach(const Grasp& grasp, const Eigen::Vector3d& standoff) {
  const Eigen::Vector3d v = grasp.position_in_object - standoff;
  if (!Finite(v) || v.norm() < 1e-6) {
    throw Error("grasp '" + grasp.name + "': the approach handle is at the grasp position");
  }
  const Eigen::Vector3d a = v.normalized();
  const Eigen::Quaterniond turn =
      Eigen::Quaterniond::FromTwoVectors(grasp.approach_in_object.normalized(), a);
  Eigen::Vector3d c = turn * grasp.closing_in_object;
  c = (c - c.dot(a) * a).normalized();
  Grasp g = grasp;
  g.approach_in_object = a;
  g.closing_in_object = c;
  g.Validate();
  return g;
}

Grasp AimGraspClosing(const Grasp& grasp, const Eigen::Vector3d& point) {
  const Eigen::Vector3d& a = grasp.approach_in_object;
  Eigen::Vector3d c = point - grasp.position_in_object;
  c -= c.dot(a) * a;
  if (!Finite(c) || c.norm() < 1e-6) {
    throw Error("grasp '" + grasp.name + "': the closing handle is on the approach axis");
  }
  Grasp g = grasp;
  g.closing_in_object = c.normalized();
  g.Validate();
  return g;
}

int FindGrasp(const Model& model, const std::string& name) {
  for (size_t i = 0; i < model.grasps.size(); ++i) {
    if (model.grasps[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

std::string UniqueGraspName(const Model& model, const std::string& base) {
  if (FindGrasp(model, base) < 0) return base;
  for (int k = 2;; ++k) {
    const std::string name = base + "-" + std::to_string(k);
    if (FindGrasp(model, name) < 0) return name;
  }
}

void AddGrasp(Model* model, const Grasp& grasp) {
  if (grasp.name.empty()) throw Error("a grasp needs a name");
  if (FindGrasp(*model, grasp.name) >= 0) {
    throw Error("model '" + model->name + "' already has a grasp named '" + grasp.name + "'");
  }
  grasp.Validate();
  model->grasps.push_back(grasp);
}

void RemoveGrasp(Model* model, const std::string& name) {
  const int i = FindGrasp(*model, name);
  if (i < 0) {
    std::string names;
    for (const Grasp& g : model->grasps) names += (names.empty() ? "" : ", ") + g.name;
    throw Error("model '" + model->name + "' has no grasp named '" + name +
                "' (grasps: " + (names.empty() ? "none" : names) + ")");
  }
  model->grasps.erase(model->grasps.begin() + i);
}

}  // namespace aerograsp
