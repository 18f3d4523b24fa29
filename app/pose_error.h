// Rotation error of a detected pose against a rendered capture's ground truth, as the detection
// scores (`detect --ground-truth`, `bench pnp`) take it.
#pragma once

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

namespace aerograsp {

// Angle between the true and the estimated object rotation (both object-to-camera), degrees, up
// to a half turn about the object's z axis: the symmetry a model's x axis cannot resolve (a built
// model's frame is fixed by its points, and a box looks alike turned by half a turn about z).
inline double RotationErrorDeg(const Eigen::Matrix3d& camera_from_object_true,
                               const Eigen::Matrix3d& camera_from_object_estimated) {
  const Eigen::Matrix3d R = camera_from_object_true.transpose() * camera_from_object_estimated;
  const Eigen::Matrix3d half_turn = Eigen::Vector3d(-1, -1, 1).asDiagonal();
  const double a = Eigen::AngleAxisd(R).angle(), b = Eigen::AngleAxisd(half_turn * R).angle();
  return std::min(a, b) * 180.0 / M_PI;
}

}  // namespace aerograsp
