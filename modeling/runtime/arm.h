// The drone's 3-DOF arm (paper §4.1): where it sits relative to the camera and its inverse
// kinematics.
//
// Frames.
//   camera  the calibration's UNRECTIFIED left camera (OpenCV axes: x right, y down, z forward),
//           the frame every detection pose is reported in.
//   arm     the arm's base frame. Its z axis is the axis of joint 1 (the base yaw), its origin is
//           the shoulder (joint 2), and theta1 = 0 points the arm's vertical plane along +x.
// The mounting is `camera_from_arm` (the paper's T^{C<-A}): a rotation of `mount_rotation_x_deg`
// about x followed by the translation `mount_t` (the arm origin in camera coordinates):
//   point_in_camera = Rx(alpha) * point_in_arm + t,   paper: alpha = 30 deg, t = (0.06, 0.1, 0) m.
//
// Kinematics (two links of lengths l1, l2 in the vertical plane chosen by theta1):
//   theta1  yaw of that plane about the arm's z axis:   theta1 = atan2(y, x)
//   theta2  elevation of link 1 above the plane z = 0, towards +z
//   theta3  the elbow's interior angle between link 1 and link 2 (pi = stretched out)
// With p = sqrt(x^2 + y^2) and d = sqrt(p^2 + z^2), the law of cosines gives
//   theta3 = acos((l1^2 + l2^2 - d^2) / (2 l1 l2))
//   theta2 = atan2(z, p) + acos((l1^2 + d^2 - l2^2) / (2 l1 d))      (elbow up)
// The paper prints theta3's denominator as "-2 + l1*l2": that is a typo for -2*l1*l2 (its
// numerator is negated as well, (d^2 - l1^2 - l2^2) / (-2 l1 l2), which is the same expression as
// above). The paper's theta2 is the interior angle acos((l2^2 - d^2 - l1^2) / (-2 d l1)) only; the
// elevation atan2(z, p) of the target is added here so that targets off the horizontal work.
// Forward kinematics: the elbow sits at l1 (cos theta2) along the plane's horizontal axis and
// l1 sin theta2 up; link 2 points at angle theta2 - (pi - theta3).
#pragma once

#include <string>

#include <Eigen/Core>

namespace aerograsp {

class OptionRegistry;

struct ArmOptions {
  // Mounting (camera_from_arm): rotation about the camera's x axis, degrees.
  double mount_rotation_x_deg = 30.0;
  // Mounting: arm origin in camera coordinates, metres.
  double mount_tx_m = 0.06;
  double mount_ty_m = 0.10;
  double mount_tz_m = 0.0;
  // Link lengths, metres (shoulder to elbow, elbow to the gripper centre).
  double link1_m = 0.20;
  double link2_m = 0.20;
  // Joint limits, degrees.
  double theta1_min_deg = -90, theta1_max_deg = 90;
  double theta2_min_deg = -90, theta2_max_deg = 150;
  double theta3_min_deg = 10, theta3_max_deg = 180;

  bool Check(std::string* error) const;
  void Register(OptionRegistry* registry);

  // The mounting as a 4x4 rigid transform (point_in_camera = camera_from_arm * point_in_arm).
  Eigen::Matrix4d CameraFromArm() const;
  Eigen::Matrix4d ArmFromCamera() const;
};

struct ArmSolution {
  bool reachable = false;  // Within reach and within every joint limit.
  double theta1_rad = 0, theta2_rad = 0, theta3_rad = 0;
  std::string reason;  // Why not reachable ("" when reachable).
};

// Inverse kinematics of a target point (the gripper centre) in the arm frame. Targets out of
// reach (d > l1 + l2 or d < |l1 - l2|) or whose angles break a joint limit are returned with
// reachable = false and the reason; the angles are then the closest the arm can point (for
// out-of-reach targets: stretched towards, or folded at, the target direction).
ArmSolution SolveArmIk(const Eigen::Vector3d& target_in_arm, const ArmOptions& options);

// Forward kinematics: the gripper centre in the arm frame for the given joint angles.
Eigen::Vector3d ArmForward(double theta1_rad, double theta2_rad, double theta3_rad,
                           const ArmOptions& options);

}  // namespace aerograsp
