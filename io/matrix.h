// Small matrix helpers shared by io, the runtime, modeling and the app (header-only): OpenCV's
// fixed-size matrices as Eigen, the cross-product matrix, and a 4x4 transform as JSON rows.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

namespace aerograsp {

// The same entries as an Eigen matrix (cv::Matx33d -> Eigen::Matrix3d, cv::Matx44d ->
// Eigen::Matrix4d).
template <int Rows, int Cols>
Eigen::Matrix<double, Rows, Cols> ToEigen(const cv::Matx<double, Rows, Cols>& m) {
  Eigen::Matrix<double, Rows, Cols> e;
  for (int r = 0; r < Rows; ++r) {
    for (int c = 0; c < Cols; ++c) e(r, c) = m(r, c);
  }
  return e;
}

// The matrix of the cross product v x . (SkewMatrix(v) * w == v.cross(w)).
inline Eigen::Matrix3d SkewMatrix(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

// Row-major nested list [[r00, r01, r02, t0], ...] of a 4x4 transform.
inline nlohmann::json MatrixToJson(const Eigen::Matrix4d& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) {
    rows.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
  }
  return rows;
}

}  // namespace aerograsp
