#include "modeling/runtime/pose_filter.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

namespace aerograsp {
namespace {

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

Eigen::Matrix3d Exp(const Eigen::Vector3d& w) {
  const double angle = w.norm();
  if (angle < 1e-12) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

Eigen::Vector3d Log(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

// Constant-velocity prediction of one axis's (value, rate) covariance over dt.
Eigen::Matrix2d Predict(const Eigen::Matrix2d& P, double dt, double acceleration) {
  Eigen::Matrix2d F;
  F << 1, dt, 0, 1;
  Eigen::Matrix2d Q;
  const double a2 = acceleration * acceleration;
  Q << a2 * dt * dt * dt * dt / 4, a2 * dt * dt * dt / 2, a2 * dt * dt * dt / 2, a2 * dt * dt;
  return F * P * F.transpose() + Q;
}

}  // namespace

bool PoseFilterOptions::Check(std::string* error) const {
  if (!(acceleration_m_s2 > 0) || !(angular_acceleration_rad_s2 > 0) ||
      !(min_translation_std_m > 0) || !(min_rotation_std_deg > 0) || !(max_gap_s > 0) ||
      !(max_jump_sigma > 0)) {
    *error = "pose filter: every option must be > 0";
    return false;
  }
  return true;
}

PoseFilter::PoseFilter(const PoseFilterOptions& options) : options_(options) {}

Eigen::Matrix4d PoseFilter::camera_from_object() const {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.block<3, 3>(0, 0) = rotation_;
  T.block<3, 1>(0, 3) = position_;
  return T;
}

bool PoseFilter::Update(double t, bool found, const Eigen::Matrix4d& camera_from_object,
                        double translation_std_m, double rotation_std_deg) {
  if (!found) {
    valid_ = false;
    return false;
  }
  const Eigen::Matrix3d R = camera_from_object.block<3, 3>(0, 0);
  const Eigen::Vector3d p = camera_from_object.block<3, 1>(0, 3);
  const double sigma_t = std::max(translation_std_m, options_.min_translation_std_m);
  const double sigma_r = std::max(rotation_std_deg, options_.min_rotation_std_deg) * kDegToRad;
  auto restart = [&] {
    position_ = p;
    velocity_.setZero();
    rotation_ = R;
    omega_.setZero();
    // The velocities are unknown: 1 m/s and 1 rad/s (1 sigma).
    p_translation_ << sigma_t * sigma_t, 0, 0, 1;
    p_rotation_ << sigma_r * sigma_r, 0, 0, 1;
    time_ = t;
    valid_ = true;
    updates_ = 1;
    return true;
  };
  const double dt = t - time_;
  if (!valid_ || !(dt > 0) || dt > options_.max_gap_s) return restart();

  // Predict.
  const Eigen::Vector3d position = position_ + velocity_ * dt;
  const Eigen::Matrix3d rotation = Exp(omega_ * dt) * rotation_;
  const Eigen::Matrix2d pt = Predict(p_translation_, dt, options_.acceleration_m_s2);
  const Eigen::Matrix2d pr = Predict(p_rotation_, dt, options_.angular_acceleration_rad_s2);
  // Innovations; one too far from the prediction restarts the filter.
  const Eigen::Vector3d yt = p - position;
  const Eigen::Vector3d yr = Log(R * rotation.transpose());
  const double st = pt(0, 0) + sigma_t * sigma_t, sr = pr(0, 0) + sigma_r * sigma_r;
  const double jump2 = options_.max_jump_sigma * options_.max_jump_sigma;
  if (yt.squaredNorm() / st > jump2 || yr.squaredNorm() / sr > jump2) return restart();
  // Update (the same gains on every axis).
  const Eigen::Vector2d kt(pt(0, 0) / st, pt(1, 0) / st), kr(pr(0, 0) / sr, pr(1, 0) / sr);
  position_ = position + kt(0) * yt;
  velocity_ += kt(1) * yt;
  rotation_ = Eigen::Quaterniond(Exp(kr(0) * yr) * rotation).normalized().toRotationMatrix();
  omega_ += kr(1) * yr;
  p_translation_ = pt - kt * pt.row(0);
  p_rotation_ = pr - kr * pr.row(0);
  time_ = t;
  ++updates_;
  return true;
}

FilteredDetection Filtered(const PoseFilter& filter, const Detection& raw) {
  FilteredDetection out;
  if (!filter.valid() || !raw.found) return out;
  out.valid = true;
  out.updates = filter.updates();
  out.camera_from_object = filter.camera_from_object();
  const Eigen::Matrix4d object_from_camera_raw = raw.camera_from_object.inverse();
  for (const GraspDetection& g : raw.grasps) {
    const Eigen::Matrix4d object_from_grasp = object_from_camera_raw * g.camera_from_grasp;
    const Eigen::Matrix4d arm_from_camera = g.arm_from_grasp * g.camera_from_grasp.inverse();
    out.camera_from_grasp.push_back(out.camera_from_object * object_from_grasp);
    out.arm_from_grasp.push_back(arm_from_camera * out.camera_from_grasp.back());
  }
  return out;
}

}  // namespace aerograsp
