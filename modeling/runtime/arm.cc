#include "modeling/runtime/arm.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <Eigen/Geometry>

#include "io/options.h"

namespace aerograsp {
namespace {

constexpr double kPi = 3.14159265358979323846;
double Rad(double deg) { return deg * kPi / 180.0; }
double Deg(double rad) { return rad * 180.0 / kPi; }

}  // namespace

bool ArmOptions::Check(std::string* error) const {
  if (!CheckRegistered(*this, error)) return false;
  auto fail = [error](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (theta1_min_deg > theta1_max_deg) return fail("arm.theta1_min_deg exceeds arm.theta1_max_deg");
  if (theta2_min_deg > theta2_max_deg) return fail("arm.theta2_min_deg exceeds arm.theta2_max_deg");
  if (theta3_min_deg > theta3_max_deg) return fail("arm.theta3_min_deg exceeds arm.theta3_max_deg");
  return true;
}

void ArmOptions::Register(OptionRegistry* r) {
  r->Add("arm.mount_rotation_x_deg", &mount_rotation_x_deg,
         "camera_from_arm: rotation about the camera x axis, deg")
      .Range(-180, 180);
  r->Add("arm.mount_tx_m", &mount_tx_m, "camera_from_arm: arm origin x in the camera frame, m");
  r->Add("arm.mount_ty_m", &mount_ty_m, "camera_from_arm: arm origin y in the camera frame, m");
  r->Add("arm.mount_tz_m", &mount_tz_m, "camera_from_arm: arm origin z in the camera frame, m");
  r->Add("arm.link1_m", &link1_m, "Length of link 1 (shoulder to elbow), m").Range(0.001, 10);
  r->Add("arm.link2_m", &link2_m, "Length of link 2 (elbow to gripper centre), m").Range(0.001, 10);
  r->Add("arm.theta1_min_deg", &theta1_min_deg, "Joint 1 (base yaw) lower limit, deg")
      .Range(-180, 180);
  r->Add("arm.theta1_max_deg", &theta1_max_deg, "Joint 1 (base yaw) upper limit, deg")
      .Range(-180, 180);
  r->Add("arm.theta2_min_deg", &theta2_min_deg, "Joint 2 (shoulder elevation) lower limit, deg")
      .Range(-180, 180);
  r->Add("arm.theta2_max_deg", &theta2_max_deg, "Joint 2 (shoulder elevation) upper limit, deg")
      .Range(-180, 180);
  r->Add("arm.theta3_min_deg", &theta3_min_deg, "Joint 3 (elbow interior angle) lower limit, deg")
      .Range(0, 180);
  r->Add("arm.theta3_max_deg", &theta3_max_deg, "Joint 3 (elbow interior angle) upper limit, deg")
      .Range(0, 180);
}

Eigen::Matrix4d ArmOptions::CameraFromArm() const {
  Eigen::Matrix4d camera_from_arm = Eigen::Matrix4d::Identity();
  camera_from_arm.block<3, 3>(0, 0) =
      Eigen::AngleAxisd(Rad(mount_rotation_x_deg), Eigen::Vector3d::UnitX()).toRotationMatrix();
  camera_from_arm.block<3, 1>(0, 3) = Eigen::Vector3d(mount_tx_m, mount_ty_m, mount_tz_m);
  return camera_from_arm;
}

Eigen::Matrix4d ArmOptions::ArmFromCamera() const {
  const Eigen::Matrix4d camera_from_arm = CameraFromArm();
  Eigen::Matrix4d arm_from_camera = Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d r = camera_from_arm.block<3, 3>(0, 0).transpose();
  arm_from_camera.block<3, 3>(0, 0) = r;
  arm_from_camera.block<3, 1>(0, 3) = -r * camera_from_arm.block<3, 1>(0, 3);
  return arm_from_camera;
}

Eigen::Vector3d ArmForward(double theta1, double theta2, double theta3, const ArmOptions& o) {
  const double forearm = theta2 - (kPi - theta3);
  const double p = o.link1_m * std::cos(theta2) + o.link2_m * std::cos(forearm);
  const double z = o.link1_m * std::sin(theta2) + o.link2_m * std::sin(forearm);
  return {p * std::cos(theta1), p * std::sin(theta1), z};
}

ArmSolution SolveArmIk(const Eigen::Vector3d& target, const ArmOptions& o) {
  ArmSolution s;
  const double l1 = o.link1_m, l2 = o.link2_m;
  const double x = target.x(), y = target.y(), z = target.z();
  const double p = std::hypot(x, y);
  const double d = std::hypot(p, z);
  if (!std::isfinite(d)) {
    s.reason = "target is not finite";
    return s;
  }
  // On the yaw axis theta1 is free; keep 0.
  s.theta1_rad = p > 1e-12 ? std::atan2(y, x) : 0.0;
  const double elevation = std::atan2(z, p);
  std::ostringstream why;
  if (d > l1 + l2 || d < std::abs(l1 - l2) || d <= 0) {
    why << "target at " << d << " m from the shoulder is outside the reach [" << std::abs(l1 - l2)
        << ", " << l1 + l2 << "] m";
    s.reason = why.str();
    const bool too_far = d > l1 + l2;
    s.theta2_rad = elevation;
    s.theta3_rad = too_far ? kPi : 0.0;
    return s;
  }
  const double c3 = std::clamp((l1 * l1 + l2 * l2 - d * d) / (2 * l1 * l2), -1.0, 1.0);
  const double c2 = std::clamp((l1 * l1 + d * d - l2 * l2) / (2 * l1 * d), -1.0, 1.0);
  s.theta3_rad = std::acos(c3);
  s.theta2_rad = elevation + std::acos(c2);
  auto check = [&](const char* name, double v, double lo, double hi) {
    if (Deg(v) < lo - 1e-9 || Deg(v) > hi + 1e-9) {
      if (!why.str().empty()) why << "; ";
      why << name << " = " << Deg(v) << " deg is outside [" << lo << ", " << hi << "] deg";
    }
  };
  check("theta1", s.theta1_rad, o.theta1_min_deg, o.theta1_max_deg);
  check("theta2", s.theta2_rad, o.theta2_min_deg, o.theta2_max_deg);
  check("theta3", s.theta3_rad, o.theta3_min_deg, o.theta3_max_deg);
  s.reason = why.str();
  s.reachable = s.reason.empty();
  return s;
}

}  // namespace aerograsp
