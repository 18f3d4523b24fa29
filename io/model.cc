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

void Model::Validate() const {
  // The name is checked before it is quoted in any message; every other message is built only on
  // failure, so validation stays linear in the model's size.
  CheckText("model: ", "name", name, kMaxNameBytes);
  const std::string where = "model '" + name + "': ";
  CheckText(where, "features.detector", features.detector, kMaxNameBytes);
  CheckText(where, "features.descriptor", features.descriptor, kMaxNameBytes);
  CheckText(where, "provenance.tool_version", tool_version, kMaxNameBytes);
  CheckText(where, "provenance.created_utc", created_utc, kMaxNameBytes);
  CheckText(where, "provenance.capture_path", capture_path, kMaxPathBytes);
  CheckText(where, "calibration.source", calibration.source, kMaxPathBytes);
  const size_t n = points_in_object.size();
  if (colors.size() != n) {
    throw Error(where + std::to_string(n) + " points but " + std::to_string(colors.size()) +
                " colours");
  }
  if (observation_counts.size() != n) {
    throw Error(where + std::to_string(n) + " points but " +
                std::to_string(observation_counts.size()) + " observation counts");
  }
  if (!point_sigma_m.empty() && point_sigma_m.size() != n) {
    throw Error(where + std::to_string(n) + " points but " + std::to_string(point_sigma_m.size()) +
                " point standard deviations");
  }
  for (size_t i = 0; i < point_sigma_m.size(); ++i) {
    if (!(point_sigma_m[i] >= 0 && point_sigma_m[i] <= kMaxPointDistanceM)) {
      throw Error(where + "point " + std::to_string(i) + ": standard deviation " +
                  Num(point_sigma_m[i]) + " m is not in [0, " + Num(kMaxPointDistanceM) + "] m");
    }
  }
  if (n > 0xFFFFFFFFull) throw Error(where + "too many points for 32-bit indices");
  for (size_t i = 0; i < n; ++i) {
    if (!AllFinite(points_in_object[i])) {
      throw Error(where + "point " + std::to_string(i) + " is not finite");
    }
    if (points_in_object[i].cast<double>().norm() > kMaxPointDistanceM) {
      throw Error(where + "point " + std::to_string(i) + ": " +
                  Num(points_in_object[i].cast<double>().norm()) +
                  " m from the object origin, at most " + Num(kMaxPointDistanceM) + " m");
    }
  }

  if (descriptors.empty()) {
    if (!descriptor_point.empty()) {
      throw Error(where + std::to_string(descriptor_point.size()) +
                  " descriptor point indices but no descriptors");
    }
  } else {
    if (descriptors.dims != 2 ||
        (descriptors.type() != CV_8UC1 && descriptors.type() != CV_32FC1)) {
      throw Error(where + "descriptors must be a 2D CV_8UC1 or CV_32FC1 matrix");
    }
    if (static_cast<size_t>(descriptors.rows) != descriptor_point.size()) {
      throw Error(where + std::to_string(descriptors.rows) + " descriptor rows but " +
                  std::to_string(descriptor_point.size()) + " descriptor point indices");
    }
    if (descriptors.type() == CV_32FC1 && !cv::checkRange(descriptors)) {
      throw Error(where + "descriptors contain non-finite values");
    }
    DescriptorShape shape{};
    if (ExpectedDescriptor(features.descriptor, &shape) &&
        (descriptors.depth() != shape.depth || descriptors.cols != shape.cols)) {
      const auto type = [](int depth) { return depth == CV_8U ? "uint8" : "float32"; };
      throw Error(where + "descriptors: " + std::to_string(descriptors.cols) + " " +
                  type(descriptors.depth()) + " values per row, but '" + features.descriptor +
                  "' descriptors are " + std::to_string(shape.cols) + " " + type(shape.depth) +
                  " values");
    }
  }
  for (size_t i = 0; i < descriptor_point.size(); ++i) {
    if (descriptor_point[i] >= n) {
      throw Error(where + "descriptor " + std::to_string(i) + " belongs to point " +
                  std::to_string(descriptor_point[i]) + " but there are " + std::to_string(n) +
                  " points");
    }
  }

  const bool camera_set = camera.width != 0 || camera.height != 0 || camera.f != 0;
  if (camera_set || !views.empty() || !observations.empty()) {
    if (camera.width <= 0 || camera.height <= 0) {
      throw Error(where + "modeling camera size " + std::to_string(camera.width) + "x" +
                  std::to_string(camera.height) + " is not positive");
    }
    if (camera.width > kMaxImageSize || camera.height > kMaxImageSize) {
      throw Error(where + "camera: size " + std::to_string(camera.width) + "x" +
                  std::to_string(camera.height) + " is larger than " +
                  std::to_string(kMaxImageSize) + " pixels");
    }
    if (!(std::isfinite(camera.f) && camera.f > 0)) {
      throw Error(where + "modeling camera focal length " + Num(camera.f) + " is not positive");
    }
    if (!std::isfinite(camera.cx) || !std::isfinite(camera.cy)) {
      throw Error(where + "modeling camera principal point is not finite");
    }
    if (!(std::isfinite(camera.baseline_m) && camera.baseline_m > 0 &&
          camera.baseline_m < kMaxBaselineM)) {
      throw Error(where + "camera.baseline_m: " + Num(camera.baseline_m) +
                  " m, expected more than 0 and less than " + Num(kMaxBaselineM) + " m");
    }
  }
  if (calibration.left.width != 0 || calibration.right.width != 0) {
    for (const auto& [side, c] :
         {std::make_pair("left", &calibration.left), std::make_pair("right", &calibration.right)}) {
      if (c->width < 1 || c->height < 1 || c->width > kMaxImageSize || c->height > kMaxImageSize) {
        throw Error(where + "calibration." + side + ": size " + std::to_string(c->width) + "x" +
                    std::to_string(c->height) + " is outside 1.." + std::to_string(kMaxImageSize) +
                    " pixels");
      }
    }
    try {
      calibration.Validate();
    } catch (const Error& e) {
      throw Error(where + "calibration: " + e.what());
    }
  }
  if (!IsRotation(left_rect_from_left_R, 1e-6)) {
    throw Error(where + "left_rect_from_left_R is not a rotation matrix");
  }
  if (!IsRotation(right_rect_from_right_R, 1e-6)) {
    throw Error(where + "right_rect_from_right_R is not a rotation matrix");
  }
  if (!AllFinite(bbox_min_in_object) || !AllFinite(bbox_max_in_object)) {
    throw Error(where + "bounding box is not finite");
  }
  if ((bbox_max_in_object - bbox_min_in_object).minCoeff() < 0) {
    throw Error(where + "bounding box max is below min");
  }

  if (grasps.size() > kMaxGrasps) {
    throw Error(where + "grasps: " + std::to_string(grasps.size()) + " grasps, at most " +
                std::to_string(kMaxGrasps));
  }
  std::set<std::string> grasp_names;
  for (size_t i = 0; i < grasps.size(); ++i) {
    const std::string field = "grasps[" + std::to_string(i) + "].name";
    if (grasps[i].name.empty()) throw Error(where + field + ": is empty");
    CheckText(where, field, grasps[i].name, kMaxNameBytes);
    if (!grasp_names.insert(grasps[i].name).second) {
      throw Error(where + field + ": '" + grasps[i].name + "' is used by an earlier grasp");
    }
    try {
      grasps[i].Validate();
    } catch (const Error& e) {
      throw Error(where + e.what());
    }
  }

  if (views.size() > kMaxViews) {
    throw Error(where + "views: " + std::to_string(views.size()) + " views, at most " +
                std::to_string(kMaxViews));
  }
  for (size_t i = 0; i < views.size(); ++i) {
    const ModelingView& view = views[i];
    const std::string index = "views[" + std::to_string(i) + "].";
    CheckText(where, index + "name", view.name, kMaxNameBytes);
    CheckText(where, index + "left_image", view.left_image, kMaxPathBytes);
    CheckText(where, index + "right_image", view.right_image, kMaxPathBytes);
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

  for (size_t i = 0; i < observations.size(); ++i) {
    const Observation& o = observations[i];
    const auto fail = [&](const std::string& what) {
      throw Error(where + "observation " + std::to_string(i) + ": " + what);
    };
    if (o.point >= n) {
      fail("point " + std::to_string(o.point) + " but there are " + std::to_string(n) + " points");
    }
    if (o.view >= views.size()) {
      fail("view " + std::to_string(o.view) + " but there are " + std::to_string(views.size()) +
           " views");
    }
    if (o.camera > 1) fail("camera " + std::to_string(o.camera) + " (0 = left, 1 = right)");
    if (!std::isfinite(o.x) || !std::isfinite(o.y)) fail("not finite");
  }

  if (!statistics.is_object()) throw Error(where + "statistics is not a JSON object");
  if (!build_options.is_object()) throw Error(where + "build options is not a JSON object");
  if (!features.parameters.is_object()) {
    throw Error(where + "feature parameters is not a JSON object");
  }
}

}  // namespace aerograsp
