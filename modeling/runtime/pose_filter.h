// A constant-velocity filter on a detected pose, for the arm (optional; the raw pose is always
// kept beside it).
//
// The object's pose in the camera, camera_from_object, is filtered as a Kalman filter on
// constant translational and angular velocity (white acceleration as the process noise):
//   - translation: position and velocity per axis;
//   - rotation: an error state in the camera frame, R = exp(theta) * R_predicted with angular
//     velocity omega (R(t + dt) = exp(omega dt) R(t)); each measurement's rotation error
//     log(R_measured * R_predicted^T) updates theta and omega, theta is folded into R.
// The noises are isotropic, so the three axes are independent filters sharing one 2x2
// covariance each for translation and rotation. The measurement noise of a detection is its own
// 1-sigma uncertainty (Detection::translation_std_m, rotation_std_deg), at least the floors
// below.
//
// The filter restarts from the measurement when the object is lost (a frame without it), after a
// gap longer than `max_gap_s`, when the time does not increase, or when a measurement lies more
// than `max_jump_sigma` standard deviations from the prediction (a new object, or a wrong
// pose the filter should not bend towards).
#pragma once

#include <Eigen/Core>

#include "modeling/runtime/detector.h"

namespace aerograsp {

struct PoseFilterOptions {
  double acceleration_m_s2 = 0.5;            // Process noise: 1-sigma translational acceleration.
  double angular_acceleration_rad_s2 = 1.0;  // Process noise: 1-sigma angular acceleration.
  double min_translation_std_m = 0.001;      // Floor of a measurement's position noise.
  double min_rotation_std_deg = 0.2;         // Floor of a measurement's rotation noise.
  double max_gap_s = 0.5;                    // Longer without a measurement: restart.
  double max_jump_sigma = 6;                 // Innovation beyond this many sigma: restart.

  bool Check(std::string* error) const;
};

class PoseFilter {
 public:
  explicit PoseFilter(const PoseFilterOptions& options = PoseFilterOptions());

  // A frame at time t (seconds): `found` with the measured pose and its 1-sigma uncertainties,
  // or lost (resets). Returns whether the filter holds a pose afterwards.
  bool Update(double t, bool found, const Eigen::Matrix4d& camera_from_object,
              double translation_std_m, double rotation_std_deg);
  bool Update(double t, const Detection& detection) {
    return Update(t, detection.found, detection.camera_from_object, detection.translation_std_m,
                  detection.rotation_std_deg);
  }
  void Reset() { valid_ = false; }

  bool valid() const { return valid_; }
  // The filtered pose (valid() only), and its velocities in the camera frame.
  Eigen::Matrix4d camera_from_object() const;
  const Eigen::Vector3d& velocity_m_s() const { return velocity_; }
  const Eigen::Vector3d& angular_velocity_rad_s() const { return omega_; }
  // Measurements since the last restart (1 = just restarted).
  int updates() const { return updates_; }

 private:
  PoseFilterOptions options_;
  bool valid_ = false;
  int updates_ = 0;
  double time_ = 0;
  Eigen::Vector3d position_ = Eigen::Vector3d::Zero(), velocity_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d rotation_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d omega_ = Eigen::Vector3d::Zero();
  // Per-axis covariances of (position, velocity) and (rotation error, angular velocity).
  Eigen::Matrix2d p_translation_ = Eigen::Matrix2d::Zero(), p_rotation_ = Eigen::Matrix2d::Zero();
};

// The filtered pose of one model in one frame, with its grasps moved along (the grasps keep
// their place on the object: object_from_grasp from the raw detection).
struct FilteredDetection {
  bool valid = false;
  int updates = 0;  // Measurements since the filter last restarted.
  Eigen::Matrix4d camera_from_object = Eigen::Matrix4d::Identity();
  std::vector<Eigen::Matrix4d> camera_from_grasp, arm_from_grasp;  // Per grasp of the detection.
};
FilteredDetection Filtered(const PoseFilter& filter, const Detection& raw);

}  // namespace aerograsp
