// gt.json reader (see ground_truth.h).
#include "app/ground_truth.h"

#include <fstream>

#include <nlohmann/json.hpp>

#include "app/pose_error.h"
#include "io/error.h"

namespace aerograsp {
namespace {

// "" when T is a rotation and a translation (finite, last row 0 0 0 1, R orthonormal with
// determinant +1 to 1e-6), else what is wrong.
std::string RigidTransformProblem(const Eigen::Matrix4d& T) {
  if (!T.allFinite()) return "not finite";
  if ((T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9) {
    return "last row is not 0 0 0 1";
  }
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const double off = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (off > 1e-6) return "rotation part is not orthonormal, |R^T R - I| = " + std::to_string(off);
  if (R.determinant() < 0) return "rotation part is a reflection (determinant -1)";
  return "";
}

}  // namespace

PoseError ScorePose(const GroundTruth& gt, const GroundTruth::Frame& frame,
                    const Eigen::Matrix4d& camera_from_object) {
  const Eigen::Vector3d centre_detected =
      (camera_from_object * gt.centre_in_object.homogeneous()).head<3>();
  const Eigen::Vector3d centre_true =
      (frame.left_from_object * gt.centre_in_object.homogeneous()).head<3>();
  PoseError error;
  error.centre_m = (centre_detected - centre_true).norm();
  error.rotation_deg = RotationErrorDeg(frame.left_from_object.topLeftCorner<3, 3>(),
                                        camera_from_object.topLeftCorner<3, 3>());
  return error;
}

GroundTruth ReadGroundTruth(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open the ground truth");
  return ParseGroundTruth(in, path);
}

GroundTruth ParseGroundTruth(std::istream& in, const std::string& source) {
  nlohmann::json j;
  try {
    in >> j;
    GroundTruth gt;
    const auto& object = j.at("object");
    const double height = object.contains("size_m") ? object.at("size_m").at(2).get<double>()
                                                    : object.at("height_m").get<double>();
    gt.centre_in_object = Eigen::Vector3d(0, 0, 0.5 * height);
    for (const auto& f : j.at("frames")) {
      GroundTruth::Frame frame;
      frame.present = f.at("object_present").get<bool>();
      frame.occluded = f.value("occluded", false);
      const auto& T = f.at("T_left_from_object");
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) frame.left_from_object(r, c) = T.at(r).at(c).get<double>();
      const std::string name = f.at("name").get<std::string>();
      const std::string rigid = RigidTransformProblem(frame.left_from_object);
      if (!rigid.empty()) {
        throw Error(source + ": frame " + name + ": T_left_from_object is not a rigid transform (" +
                    rigid + ")");
      }
      if (!gt.frames.emplace(name, frame).second) {
        throw Error(source + ": frame " + name + " is listed twice");
      }
    }
    return gt;
  } catch (const nlohmann::json::exception& e) {
    throw Error(source + ": not a ground-truth file (" + e.what() + ")");
  }
}

}  // namespace aerograsp
