#include "io/model.h"

#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include <Eigen/Geometry>

#include "io/error.h"
#include "io/text.h"

namespace aerograsp {
namespace {

template <typename Derived>
bool AllFinite(const Eigen::MatrixBase<Derived>& m) {
  return m.array().isFinite().all();
}

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// Throws "<field>: <problem>" (after `where`) unless `text` passes TextProblem.
void CheckText(const std::string& where, const std::string& field, const std::string& text,
               size_t max_bytes) {
  const std::string problem = TextProblem(text, max_bytes);
  if (!problem.empty()) throw Error(where + field + ": " + problem);
}

bool IsRotation(const Eigen::Matrix3d& R, double tolerance) {
  return AllFinite(R) && (R * R.transpose() - Eigen::Matrix3d::Identity()).norm() < tolerance &&
         std::abs(R.determinant() - 1.0) < tolerance;
}

}  // namespace

Eigen::Matrix4d Grasp::ObjectFromGrasp() const {
  const Eigen::Vector3d z = approach_in_object.normalized();
  const Eigen::Vector3d x = closing_in_object.normalized();
  Eigen::Matrix4d object_from_grasp = Eigen::Matrix4d::Identity();
  object_from_grasp.block<3, 1>(0, 0) = x;
  object_from_grasp.block<3, 1>(0, 1) = z.cross(x);
  object_from_grasp.block<3, 1>(0, 2) = z;
  object_from_grasp.block<3, 1>(0, 3) = position_in_object;
  return object_from_grasp;
}

void Grasp::Validate() const {
  if (name.empty()) throw Error("grasp name: is empty");
  CheckText("", "grasp name", name, Model::kMaxNameBytes);
  const std::string where = "grasp '" + name + "': ";
  if (!AllFinite(position_in_object)) throw Error(where + "position is not finite");
  const double approach_norm = approach_in_object.norm();
  const double closing_norm = closing_in_object.norm();
  if (!std::isfinite(approach_norm) || std::abs(approach_norm - 1.0) > kAxisTolerance) {
    throw Error(where + "approach axis is not a unit vector (norm " + Num(approach_norm) + ")");
  }
  if (!std::isfinite(closing_norm) || std::abs(closing_norm - 1.0) > kAxisTolerance) {
    throw Error(where + "closing axis is not a unit vector (norm " + Num(closing_norm) + ")");
  }
  const double dot = approach_in_object.dot(closing_in_object);
  if (std::abs(dot) > kAxisTolerance) {
    throw Error(where + "approach and closing axes are not orthogonal (dot " + Num(dot) + ")");
  }
  if (!(std::isfinite(opening_width_m) && opening_width_m > 0)) {
    throw Error(where + "opening width " + Num(opening_width_m) + " m must be positive");
  }
  if (!(std::isfinite(approach_distance_m) && approach_distance_m >= 0)) {
    throw Error(where + "approach distance " + Num(approach_distance_m) +
                " m must not be negative");
  }
  if (!(std::isfinite(quality) && quality <= 1.0)) {
    throw Error(where + "quality " + Num(quality) + " must be in [0, 1] (negative = not scored)");
  }
}

bool ExpectedDescriptor(const std::string& descriptor_name, DescriptorShape* shape) {
  static const std::map<std::string, DescriptorShape> kShapes = {
      {"orb", {CV_8U, 32}},           {"brisk", {CV_8U, 64}},  {"akaze", {CV_8U, 61}},
      {"brief", {CV_8U, 32}},         {"sift", {CV_32F, 128}}, {"surf", {CV_32F, 64}},
      {"surf_upright", {CV_32F, 64}}, {"daisy", {CV_32F, 200}}};
  const auto it = kShapes.find(descriptor_name);
  if (it == kShapes.end()) return false;
  *shape = it->second;
  return true;
}

namespace {

// The parts of Model::Validate, in its order; each throws Error(where + problem).

// The texts besides the name (checked by the caller before `where` quotes it): feature names,
// provenance and the calibration source.
void CheckTexts(const Model& m, const std::string& where) {
  CheckText(where, "features.detector", m.features.detector, Model::kMaxNameBytes);
  CheckText(where, "features.descriptor", m.features.descriptor, Model::kMaxNameBytes);
  CheckText(where, "provenance.tool_version", m.tool_version, Model::kMaxNameBytes);
  CheckText(where, "provenance.created_utc", m.created_utc, Model::kMaxNameBytes);
  CheckText(where, "provenance.capture_path", m.capture_path, Model::kMaxPathBytes);
  CheckText(where, "calibration.source", m.calibration.source, Model::kMaxPathBytes);
}

// Points: one colour, observation count and (optional) standard deviation each, finite and
// within kMaxPointDistanceM of the object origin.
void CheckPoints(const Model& m, const std::string& where) {
  const size_t n = m.points_in_object.size();
  if (m.colors.size() != n) {
    throw Error(where + std::to_string(n) + " points but " + std::to_string(m.colors.size()) +
                " colours");
  }
  if (m.observation_counts.size() != n) {
    throw Error(where + std::to_string(n) + " points but " +
                std::to_string(m.observation_counts.size()) + " observation counts");
  }
  if (!m.point_sigma_m.empty() && m.point_sigma_m.size() != n) {
    throw Error(where + std::to_string(n) + " points but " +
                std::to_string(m.point_sigma_m.size()) + " point standard deviations");
  }
  for (size_t i = 0; i < m.point_sigma_m.size(); ++i) {
    if (!(m.point_sigma_m[i] >= 0 && m.point_sigma_m[i] <= Model::kMaxPointDistanceM)) {
      throw Error(where + "point " + std::to_string(i) + ": standard deviation " +
                  Num(m.point_sigma_m[i]) + " m is not in [0, " + Num(Model::kMaxPointDistanceM) +
                  "] m");
    }
  }
  if (n > 0xFFFFFFFFull) throw Error(where + "too many points for 32-bit indices");
  for (size_t i = 0; i < n; ++i) {
    if (!AllFinite(m.points_in_object[i])) {
      throw Error(where + "point " + std::to_string(i) + " is not finite");
    }
    if (m.points_in_object[i].cast<double>().norm() > Model::kMaxPointDistanceM) {
      throw Error(where + "point " + std::to_string(i) + ": " +
                  Num(m.points_in_object[i].cast<double>().norm()) +
                  " m from the object origin, at most " + Num(Model::kMaxPointDistanceM) + " m");
    }
  }
}

// Descriptors: a 2D matrix of the descriptor's shape, one row per index, each index a point.
void CheckDescriptors(const Model& m, const std::string& where) {
  const size_t n = m.points_in_object.size();
  if (m.descriptors.empty()) {
    if (!m.descriptor_point.empty()) {
      throw Error(where + std::to_string(m.descriptor_point.size()) +
                  " descriptor point indices but no descriptors");
    }
  } else {
    if (m.descriptors.dims != 2 ||
        (m.descriptors.type() != CV_8UC1 && m.descriptors.type() != CV_32FC1)) {
      throw Error(where + "descriptors must be a 2D CV_8UC1 or CV_32FC1 matrix");
    }
    if (static_cast<size_t>(m.descriptors.rows) != m.descriptor_point.size()) {
      throw Error(where + std::to_string(m.descriptors.rows) + " descriptor rows but " +
                  std::to_string(m.descriptor_point.size()) + " descriptor point indices");
    }
    if (m.descriptors.type() == CV_32FC1 && !cv::checkRange(m.descriptors)) {
      throw Error(where + "descriptors contain non-finite values");
    }
    DescriptorShape shape{};
    if (ExpectedDescriptor(m.features.descriptor, &shape) &&
        (m.descriptors.depth() != shape.depth || m.descriptors.cols != shape.cols)) {
      const auto type = [](int depth) { return depth == CV_8U ? "uint8" : "float32"; };
      throw Error(where + "descriptors: " + std::to_string(m.descriptors.cols) + " " +
                  type(m.descriptors.depth()) + " values per row, but '" + m.features.descriptor +
                  "' descriptors are " + std::to_string(shape.cols) + " " + type(shape.depth) +
                  " values");
    }
  }
  for (size_t i = 0; i < m.descriptor_point.size(); ++i) {
    if (m.descriptor_point[i] >= n) {
      throw Error(where + "descriptor " + std::to_string(i) + " belongs to point " +
                  std::to_string(m.descriptor_point[i]) + " but there are " + std::to_string(n) +
                  " points");
    }
  }
}

// The rectified modeling camera, set whenever there are views or observations.
void CheckCamera(const Model& m, const std::string& where) {
  const bool camera_set = m.camera.width != 0 || m.camera.height != 0 || m.camera.f != 0;
  if (camera_set || !m.views.empty() || !m.observations.empty()) {
    if (m.camera.width <= 0 || m.camera.height <= 0) {
      throw Error(where + "modeling camera size " + std::to_string(m.camera.width) + "x" +
                  std::to_string(m.camera.height) + " is not positive");
    }
    if (m.camera.width > Model::kMaxImageSize || m.camera.height > Model::kMaxImageSize) {
      throw Error(where + "camera: size " + std::to_string(m.camera.width) + "x" +
                  std::to_string(m.camera.height) + " is larger than " +
                  std::to_string(Model::kMaxImageSize) + " pixels");
    }
    if (!(std::isfinite(m.camera.f) && m.camera.f > 0)) {
      throw Error(where + "modeling camera focal length " + Num(m.camera.f) + " is not positive");
    }
    if (!std::isfinite(m.camera.cx) || !std::isfinite(m.camera.cy)) {
      throw Error(where + "modeling camera principal point is not finite");
    }
    if (!(std::isfinite(m.camera.baseline_m) && m.camera.baseline_m > 0 &&
          m.camera.baseline_m < Model::kMaxBaselineM)) {
      throw Error(where + "camera.baseline_m: " + Num(m.camera.baseline_m) +
                  " m, expected more than 0 and less than " + Num(Model::kMaxBaselineM) + " m");
    }
  }
}

// The capture calibration, when there is one: image sizes, then its own Validate.
void CheckCalibration(const Model& m, const std::string& where) {
  if (m.calibration.left.width != 0 || m.calibration.right.width != 0) {
    for (const auto& [side, c] : {std::make_pair("left", &m.calibration.left),
                                  std::make_pair("right", &m.calibration.right)}) {
      if (c->width < 1 || c->height < 1 || c->width > Model::kMaxImageSize ||
          c->height > Model::kMaxImageSize) {
        throw Error(where + "calibration." + side + ": size " + std::to_string(c->width) + "x" +
                    std::to_string(c->height) + " is outside 1.." +
                    std::to_string(Model::kMaxImageSize) + " pixels");
      }
    }
    try {
      m.calibration.Validate();
    } catch (const Error& e) {
      throw Error(where + "calibration: " + e.what());
    }
  }
}

// The rectifying rotations and the bounding box.
void CheckGeometry(const Model& m, const std::string& where) {
  if (!IsRotation(m.left_rect_from_left_R, 1e-6)) {
    throw Error(where + "left_rect_from_left_R is not a rotation matrix");
  }
  if (!IsRotation(m.right_rect_from_right_R, 1e-6)) {
    throw Error(where + "right_rect_from_right_R is not a rotation matrix");
  }
  if (!AllFinite(m.bbox_min_in_object) || !AllFinite(m.bbox_max_in_object)) {
    throw Error(where + "bounding box is not finite");
  }
  if ((m.bbox_max_in_object - m.bbox_min_in_object).minCoeff() < 0) {
    throw Error(where + "bounding box max is below min");
  }
}

// Grasps: at most kMaxGrasps, each named uniquely, each passing Grasp::Validate.
void CheckGrasps(const Model& m, const std::string& where) {
  if (m.grasps.size() > Model::kMaxGrasps) {
    throw Error(where + "grasps: " + std::to_string(m.grasps.size()) + " grasps, at most " +
                std::to_string(Model::kMaxGrasps));
  }
  std::set<std::string> grasp_names;
  for (size_t i = 0; i < m.grasps.size(); ++i) {
    const std::string field = "grasps[" + std::to_string(i) + "].name";
    if (m.grasps[i].name.empty()) throw Error(where + field + ": is empty");
    CheckText(where, field, m.grasps[i].name, Model::kMaxNameBytes);
    if (!grasp_names.insert(m.grasps[i].name).second) {
      throw Error(where + field + ": '" + m.grasps[i].name + "' is used by an earlier grasp");
    }
    try {
      m.grasps[i].Validate();
    } catch (const Error& e) {
      throw Error(where + e.what());
    }
  }
}

// Views: at most kMaxViews, texts, a rigid cam_from_object, sane counts and errors.
void CheckViews(const Model& m, const std::string& where) {
  if (m.views.size() > Model::kMaxViews) {
    throw Error(where + "views: " + std::to_string(m.views.size()) + " views, at most " +
                std::to_string(Model::kMaxViews));
  }
  for (size_t i = 0; i < m.views.size(); ++i) {
    const ModelingView& view = m.views[i];
    const std::string index = "views[" + std::to_string(i) + "].";
    CheckText(where, index + "name", view.name, Model::kMaxNameBytes);
    CheckText(where, index + "left_image", view.left_image, Model::kMaxPathBytes);
    CheckText(where, index + "right_image", view.right_image, Model::kMaxPathBytes);
    const auto fail = [&](const std::string& what) {
      throw Error(where + "view " + std::to_string(i) + " ('" + view.name + "'): " + what);
    };
    const Eigen::Matrix4d& T = view.left_rect_from_object;
    if (!AllFinite(T) || !IsRotation(T.topLeftCorner<3, 3>(), 1e-6) ||
        !T.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1))) {
      fail("cam_from_object is not a rigid transform");
    }
    if (view.num_observations < 0) fail("negative observation count");
    if (!std::isfinite(view.mean_reprojection_error_px) || view.mean_reprojection_error_px < 0) {
      fail("mean reprojection error is negative or not finite");
    }
  }
}

// Observations: each names an existing point, view and camera, at a finite position.
void CheckObservations(const Model& m, const std::string& where) {
  const size_t n = m.points_in_object.size();
  for (size_t i = 0; i < m.observations.size(); ++i) {
    const Observation& o = m.observations[i];
    const auto fail = [&](const std::string& what) {
      throw Error(where + "observation " + std::to_string(i) + ": " + what);
    };
    if (o.point >= n) {
      fail("point " + std::to_string(o.point) + " but there are " + std::to_string(n) + " points");
    }
    if (o.view >= m.views.size()) {
      fail("view " + std::to_string(o.view) + " but there are " + std::to_string(m.views.size()) +
           " views");
    }
    if (o.camera > 1) fail("camera " + std::to_string(o.camera) + " (0 = left, 1 = right)");
    if (!std::isfinite(o.x) || !std::isfinite(o.y)) fail("not finite");
  }
}

// The JSON members (statistics, build options, feature parameters) are objects.
void CheckJsonMembers(const Model& m, const std::string& where) {
  if (!m.statistics.is_object()) throw Error(where + "statistics is not a JSON object");
  if (!m.build_options.is_object()) throw Error(where + "build options is not a JSON object");
  if (!m.features.parameters.is_object()) {
    throw Error(where + "feature parameters is not a JSON object");
  }
}

}  // namespace

void Model::Validate() const {
  // The name is checked before it is quoted in any message; every other message is built only on
  // failure, so validation stays linear in the model's size.
  CheckText("model: ", "name", name, kMaxNameBytes);
  const std::string where = "model '" + name + "': ";
  CheckTexts(*this, where);
  CheckPoints(*this, where);
  CheckDescriptors(*this, where);
  CheckCamera(*this, where);
  CheckCalibration(*this, where);
  CheckGeometry(*this, where);
  CheckGrasps(*this, where);
  CheckViews(*this, where);
  CheckObservations(*this, where);
  CheckJsonMembers(*this, where);
}

}  // namespace aerograsp
