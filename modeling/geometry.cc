#include "modeling/geometry.h"

#include <cmath>

#include <Eigen/Geometry>

namespace aerograsp {

bool FitSimilarity(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                   bool with_scale, Eigen::Matrix3d* R, Eigen::Vector3d* t, double* scale) {
  if (src.size() < 3 || src.size() != dst.size()) return false;
  Eigen::Matrix3Xd a(3, src.size()), b(3, dst.size());
  for (size_t i = 0; i < src.size(); ++i) {
    a.col(static_cast<Eigen::Index>(i)) = src[i];
    b.col(static_cast<Eigen::Index>(i)) = dst[i];
  }
  const Eigen::Matrix4d T = Eigen::umeyama(a, b, with_scale);
  if (!T.allFinite()) return false;
  const Eigen::Matrix3d sR = T.topLeftCorner<3, 3>();
  const double s = std::cbrt(sR.determinant());
  if (!(s > 0)) return false;
  *R = sR / s;
  *t = T.topRightCorner<3, 1>();
  if (scale) *scale = s;
  return true;
}

double RotationAngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const Eigen::AngleAxisd aa(a.transpose() * b);
  return std::abs(aa.angle()) * 180.0 / M_PI;
}

}  // namespace aerograsp
