#include "modeling/runtime/pose_solvers.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <map>
#include <random>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "io/error.h"

namespace aerograsp {

int PnpFlags(PnpMethod method) {
  switch (method) {
    case PnpMethod::kIterative:
      return cv::SOLVEPNP_ITERATIVE;
    case PnpMethod::kEpnp:
      return cv::SOLVEPNP_EPNP;
    case PnpMethod::kP3p:
      return cv::SOLVEPNP_P3P;
    case PnpMethod::kAp3p:
      return cv::SOLVEPNP_AP3P;
    case PnpMethod::kSqpnp:
      return cv::SOLVEPNP_SQPNP;
    case PnpMethod::kUsacDefault:
      return cv::USAC_DEFAULT;
    case PnpMethod::kUsacParallel:
      return cv::USAC_PARALLEL;
    case PnpMethod::kUsacFast:
      return cv::USAC_FAST;
    case PnpMethod::kUsacAccurate:
      return cv::USAC_ACCURATE;
    case PnpMethod::kUsacProsac:
      return cv::USAC_PROSAC;
    case PnpMethod::kUsacMagsac:
      return cv::USAC_MAGSAC;
  }
  throw Error("unknown PnP method " + std::to_string(static_cast<int>(method)));
}

Eigen::Matrix4d PoseMatrix(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.block<3, 3>(0, 0) = R;
  T.block<3, 1>(0, 3) = t;
  return T;
}

// Gauss-Newton, the update left-multiplied; stereo pairs as midpoint, row and disparity.
void RefinePose(const std::vector<Correspondence>& c, const std::vector<int>& use,
                const StereoPinhole& cam, Eigen::Matrix3d* R, Eigen::Vector3d* t,
                Eigen::Matrix<double, 6, 6>* information) {
  for (int iteration = 0; iteration < 10; ++iteration) {
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    for (int i : use) {
      const Eigen::Vector3d p = *R * c[i].point_in_object + *t;
      if (p.z() < 1e-6) continue;
      Eigen::Matrix<double, 3, 6> dp;
      dp.leftCols<3>().setIdentity();
      dp.rightCols<3>() = -SkewMatrix(p);
      const double iz = 1.0 / p.z();
      // d(left pixel)/dp; the right pixel's differs only in u: -f (x - b) / z^2 for -f x / z^2.
      Eigen::Matrix<double, 2, 3> duv;
      duv << cam.f * iz, 0, -cam.f * p.x() * iz * iz, 0, cam.f * iz, -cam.f * p.y() * iz * iz;
      auto add = [&](const auto& J, const auto& r, double weight) {
        const double n = r.norm();
        const double huber = kHuberPx / std::sqrt(weight);  // In units of the residual's noise.
        const double w = n <= huber ? 1.0 : huber / n;
        H += weight * w * J.transpose() * J;
        g += weight * w * J.transpose() * r;
      };
      const Eigen::Vector2d left = cam.Left(p);
      if (!c[i].stereo) {
        add(Eigen::Matrix<double, 2, 6>(duv * dp), Eigen::Vector2d(left - c[i].left_px),
            c[i].weight);
        continue;
      }
      // Disparity f b / z: d/dp = (0, 0, -f b / z^2).
      const double disparity = cam.f * cam.b * iz;
      const Eigen::Matrix<double, 1, 3> dd(0, 0, -disparity * iz);
      Eigen::Matrix<double, 2, 3> dmid = duv;
      dmid(0, 2) -= 0.5 * dd(0, 2);
      const Eigen::Vector2d mid(left.x() - 0.5 * disparity, left.y());
      const Eigen::Vector2d observed_mid = 0.5 * (c[i].left_px + c[i].right_px);
      add(Eigen::Matrix<double, 2, 6>(dmid * dp), Eigen::Vector2d(mid - observed_mid),
          2 * c[i].weight);
      add(Eigen::Matrix<double, 1, 6>(dd * dp),
          Eigen::Matrix<double, 1, 1>(disparity - (c[i].left_px.x() - c[i].right_px.x())),
          c[i].disparity_weight);
    }
    if (information) *information = H;
    const Eigen::Matrix<double, 6, 1> delta = -H.ldlt().solve(g);
    if (!delta.allFinite()) return;
    const Eigen::Vector3d w = delta.tail<3>();
    const Eigen::Matrix3d dR = w.norm() > 0
                                   ? Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix()
                                   : Eigen::Matrix3d::Identity();
    *R = dR * *R;
    *t = dR * *t + delta.head<3>();
    if (delta.norm() < 1e-10) break;
  }
  // Re-orthonormalise against drift.
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(*R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  *R = svd.matrixU() * svd.matrixV().transpose();
}

bool RigidFromPairs(const std::vector<Correspondence>& c, const std::vector<int>& use,
                    Eigen::Matrix3d* R, Eigen::Vector3d* t) {
  if (use.size() < 3) return false;
  Eigen::Vector3d mo = Eigen::Vector3d::Zero(), mc = Eigen::Vector3d::Zero();
  for (int i : use) {
    mo += c[i].point_in_object;
    mc += c[i].point_in_cam;
  }
  mo /= use.size();
  mc /= use.size();
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int i : use) cov += (c[i].point_in_cam - mc) * (c[i].point_in_object - mo).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) S(2, 2) = -1;
  *R = svd.matrixU() * S * svd.matrixV().transpose();
  *t = mc - *R * mo;
  return R->allFinite() && t->allFinite();
}

std::vector<int> StereoRansac(const std::vector<Correspondence>& c,
                              const std::vector<double>& tolerance, const StereoPinhole& cam,
                              double reprojection_px, int max_iterations, double confidence,
                              Eigen::Matrix3d* R_best, Eigen::Vector3d* t_best) {
  const int n = static_cast<int>(c.size());
  std::vector<int> best;
  if (n < 3) return best;
  const double thr2 = reprojection_px * reprojection_px;
  auto inliers_of = [&](const Eigen::Matrix3d& R, const Eigen::Vector3d& t, std::vector<int>* in) {
    in->clear();
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d p = R * c[i].point_in_object + t;
      if (p.z() <= 1e-6 || (p - c[i].point_in_cam).norm() > tolerance[i]) continue;
      if ((cam.Left(p) - c[i].left_px).squaredNorm() > thr2) continue;
      if ((cam.Right(p) - c[i].right_px).squaredNorm() > thr2) continue;
      in->push_back(i);
    }
  };
  // Pairwise consistency: two correspondences can both be right only when their distance is the
  // same in the object and in the camera.
  std::vector<std::vector<int>> neighbours(n);
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      const double in_object = (c[i].point_in_object - c[j].point_in_object).norm();
      const double in_cam = (c[i].point_in_cam - c[j].point_in_cam).norm();
      if (in_object > 0.01 && std::abs(in_object - in_cam) <= tolerance[i] + tolerance[j]) {
        neighbours[i].push_back(j);
        neighbours[j].push_back(i);
      }
    }
  }
  // Samples: a random correspondence, a random consistent neighbour of it, and a random
  // correspondence consistent with both; far more often all right than three independent picks.
  std::mt19937 rng(12345u + static_cast<uint32_t>(n));
  std::vector<int> in, common;
  double needed = max_iterations;
  for (int iteration = 0; iteration < max_iterations && iteration < needed; ++iteration) {
    const int a = std::uniform_int_distribution<int>(0, n - 1)(rng);
    if (neighbours[a].size() < 2) continue;
    const int b =
        neighbours[a][std::uniform_int_distribution<size_t>(0, neighbours[a].size() - 1)(rng)];
    common.clear();
    std::set_intersection(neighbours[a].begin(), neighbours[a].end(), neighbours[b].begin(),
                          neighbours[b].end(), std::back_inserter(common));
    if (common.empty()) continue;
    const int d = common[std::uniform_int_distribution<size_t>(0, common.size() - 1)(rng)];
    // Not (nearly) collinear: the triangle's height over its longest side is at least 5 mm.
    const Eigen::Vector3d u = c[b].point_in_object - c[a].point_in_object;
    const Eigen::Vector3d v = c[d].point_in_object - c[a].point_in_object;
    const double longest =
        std::max({u.norm(), v.norm(), (c[d].point_in_object - c[b].point_in_object).norm()});
    if (u.cross(v).norm() / longest < 0.005) continue;
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    if (!RigidFromPairs(c, {a, b, d}, &R, &t)) continue;
    inliers_of(R, t, &in);
    if (in.size() <= best.size()) continue;
    best = in;
    *R_best = R;
    *t_best = t;
    // Stop when a sample of the best set's size would have been drawn with `confidence`
    // (counted as for independent picks: conservative).
    const double w = static_cast<double>(best.size()) / n;
    const double all_in = w * w * w;
    needed = all_in >= 1 ? 0 : std::log(1 - confidence) / std::log(1 - all_in);
  }
  // Least-squares fit on the inliers, twice, keeping the larger set.
  for (int round = 0; round < 2 && best.size() >= 3; ++round) {
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    if (!RigidFromPairs(c, best, &R, &t)) break;
    inliers_of(R, t, &in);
    if (in.size() < best.size()) break;
    best = in;
    *R_best = R;
    *t_best = t;
  }
  return best;
}

void PoseFromCv(const cv::Mat& rvec, const cv::Mat& tvec, Eigen::Matrix3d* R, Eigen::Vector3d* t) {
  cv::Mat Rcv;
  cv::Rodrigues(rvec, Rcv);
  cv::cv2eigen(Rcv, *R);
  *t << tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2);
}

void ToCvPoints(const std::vector<Correspondence>& c, const std::vector<int>& subset,
                std::vector<cv::Point3f>* object_points, std::vector<cv::Point2f>* image_points) {
  for (int i : subset) {
    const Eigen::Vector3d& p = c[i].point_in_object;
    object_points->emplace_back(p.x(), p.y(), p.z());
    image_points->emplace_back(c[i].left_px.x(), c[i].left_px.y());
  }
}

bool PnpRansac(const std::vector<Correspondence>& c, const std::vector<int>& subset,
               const cv::Matx33d& K, int iterations, double reprojection_px, double confidence,
               int flags, Eigen::Matrix3d* R, Eigen::Vector3d* t, std::vector<int>* inliers) {
  std::vector<cv::Point3f> object_points;
  std::vector<cv::Point2f> image_points;
  ToCvPoints(c, subset, &object_points, &image_points);
  cv::Mat rvec, tvec;
  inliers->clear();
  bool ok = false;
  try {
    ok = cv::solvePnPRansac(object_points, image_points, cv::Mat(K), cv::noArray(), rvec, tvec,
                            false, iterations, static_cast<float>(reprojection_px), confidence,
                            *inliers, flags);
  } catch (const cv::Exception&) {
    ok = false;
  }
  for (int& i : *inliers) i = subset[static_cast<size_t>(i)];
  if (ok) PoseFromCv(rvec, tvec, R, t);
  return ok;
}

}  // namespace aerograsp
