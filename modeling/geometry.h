// Small rigid-geometry helpers shared by the modeling stages.
//
// Poses are 4x4 rigid transforms named target_from_source: `cam_from_world * point_in_world` is
// the point in the camera frame. Rectified stereo: the right rectified camera is the left one
// translated by the baseline along +x, so `point_in_right = point_in_left - (baseline, 0, 0)`.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace aerograsp {

using Rigid3 = Eigen::Isometry3d;

// Least-squares similarity/rigid transform dst ~ s * R * src + t (Umeyama). Returns false when
// fewer than 3 points or degenerate. `scale` receives s (1 when !with_scale).
bool FitSimilarity(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                   bool with_scale, Eigen::Matrix3d* R, Eigen::Vector3d* t, double* scale);

// Rotation angle between two rotations, degrees.
double RotationAngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

}  // namespace aerograsp
