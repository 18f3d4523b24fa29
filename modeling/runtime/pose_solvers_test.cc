// The detector's pose solvers on synthetic correspondences: a known cam_from_object, model points
// in a 20 cm box about 80 cm in front of a 12 cm rig, pixel and 3D noise, and outliers.
#include "modeling/runtime/pose_solvers.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <set>

#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>

#include "io/error.h"
#include "io/options.h"

namespace aerograsp {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

StereoPinhole Rig() { return {700, 640, 360, 0.12}; }

struct Scene {
  Eigen::Matrix3d R;  // cam_from_object.
  Eigen::Vector3d t;
  std::vector<Correspondence> c;
  std::vector<bool> outlier;
};

// `n` correspondences, the first round(n * outlier_ratio) of a shuffled order replaced by random
// ones (a random model point with the pixels and stereo point of another place in the image).
Scene MakeScene(int n, double outlier_ratio, double pixel_noise, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(-1, 1);
  std::normal_distribution<double> noise(0, 1);
  const StereoPinhole cam = Rig();
  Scene s;
  s.R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -1, 0.4).normalized()).toRotationMatrix();
  s.t = Eigen::Vector3d(0.05, -0.03, 0.8);
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), rng);
  s.outlier.assign(n, false);
  for (int k = 0; k < static_cast<int>(std::lround(n * outlier_ratio)); ++k) {
    s.outlier[order[k]] = true;
  }
  for (int i = 0; i < n; ++i) {
    Correspondence c;
    c.point_in_object = 0.1 * Eigen::Vector3d(unit(rng), unit(rng), unit(rng));
    Eigen::Vector3d p = s.R * c.point_in_object + s.t;
    if (s.outlier[i]) p = Eigen::Vector3d(0.3 * unit(rng), 0.2 * unit(rng), 0.8 + 0.3 * unit(rng));
    const double depth_noise = pixel_noise > 0 ? 0.001 : 0;
    c.point_in_cam = p + depth_noise * Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    c.left_px = cam.Left(p) + pixel_noise * Eigen::Vector2d(noise(rng), noise(rng));
    c.right_px = cam.Right(p) + pixel_noise * Eigen::Vector2d(noise(rng), noise(rng));
    c.point = static_cast<uint32_t>(i);
    c.scene = i;
    s.c.push_back(c);
  }
  return s;
}

double AngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a * b.transpose()).angle() * kRadToDeg;
}

std::vector<int> Inliers(const Scene& s) {
  std::vector<int> in;
  for (int i = 0; i < static_cast<int>(s.c.size()); ++i) {
    if (!s.outlier[i]) in.push_back(i);
  }
  return in;
}

TEST(PoseSolvers, RefinePoseRecoversThePoseExactlyWithoutNoise) {
  const Scene s = MakeScene(30, 0, 0, 1);
  Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.03, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix() * s.R;
  Eigen::Vector3d t = s.t + Eigen::Vector3d(0.01, -0.005, 0.02);
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
  RefinePose(s.c, Inliers(s), Rig(), &R, &t, &information);
  EXPECT_LT(AngleDeg(R, s.R), 1e-6);
  EXPECT_LT((t - s.t).norm(), 1e-8);
  EXPECT_NEAR((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 0, 1e-12);
  // The information is the Gauss-Newton matrix: symmetric positive definite for 30 points.
  EXPECT_LT((information - information.transpose()).norm(), 1e-6 * information.norm());
  using Matrix6d = Eigen::Matrix<double, 6, 6>;
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eigen(information);
  EXPECT_GT(eigen.eigenvalues().minCoeff(), 0);
}

TEST(PoseSolvers, RefinePoseWithNoiseAndLeftOnlyCorrespondences) {
  Scene s = MakeScene(60, 0, 0.3, 2);
  // Half of them without a stereo partner (left pixel only).
  for (size_t i = 0; i < s.c.size(); i += 2) s.c[i].stereo = false;
  Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.04, Eigen::Vector3d(0, 1, 1).normalized()).toRotationMatrix() * s.R;
  Eigen::Vector3d t = s.t + Eigen::Vector3d(-0.01, 0.01, 0.03);
  RefinePose(s.c, Inliers(s), Rig(), &R, &t);
  EXPECT_LT(AngleDeg(R, s.R), 0.3);
  EXPECT_LT((t - s.t).norm(), 0.003);
}

TEST(PoseSolvers, RefinePoseIgnoresCorrespondencesNotUsed) {
  Scene s = MakeScene(40, 0.25, 0.2, 3);
  Eigen::Matrix3d R = s.R;
  Eigen::Vector3d t = s.t + Eigen::Vector3d(0, 0, 0.01);
  RefinePose(s.c, Inliers(s), Rig(), &R, &t);
  EXPECT_LT(AngleDeg(R, s.R), 0.3);
  EXPECT_LT((t - s.t).norm(), 0.003);
}

TEST(PoseSolvers, RigidFromPairs) {
  const Scene s = MakeScene(10, 0, 0, 4);
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  ASSERT_TRUE(RigidFromPairs(s.c, Inliers(s), &R, &t));
  EXPECT_LT(AngleDeg(R, s.R), 1e-7);
  EXPECT_LT((t - s.t).norm(), 1e-9);
  EXPECT_NEAR(R.determinant(), 1, 1e-12);
  EXPECT_FALSE(RigidFromPairs(s.c, {0, 1}, &R, &t));
}

TEST(PoseSolvers, StereoRansacFindsTheInliersAmongOutliers) {
  const Scene s = MakeScene(100, 0.6, 0.3, 5);
  const std::vector<double> tolerance(s.c.size(), 0.006);
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  const std::vector<int> in = StereoRansac(s.c, tolerance, Rig(), 3.0, 2000, 0.999, &R, &t);
  int right = 0, wrong = 0;
  for (int i : in) (s.outlier[i] ? wrong : right) += 1;
  EXPECT_GE(right, 38);  // Of 40.
  EXPECT_EQ(wrong, 0);
  EXPECT_LT(AngleDeg(R, s.R), 0.5);
  EXPECT_LT((t - s.t).norm(), 0.003);
  EXPECT_TRUE(std::is_sorted(in.begin(), in.end()));
  // Deterministic.
  Eigen::Matrix3d R2;
  Eigen::Vector3d t2;
  EXPECT_EQ(StereoRansac(s.c, tolerance, Rig(), 3.0, 2000, 0.999, &R2, &t2), in);
  EXPECT_EQ(R2, R);
  EXPECT_EQ(t2, t);
}

TEST(PoseSolvers, StereoRansacWithoutAConsistentSample) {
  const Scene s = MakeScene(2, 0, 0, 6);
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  EXPECT_TRUE(StereoRansac(s.c, {0.006, 0.006}, Rig(), 3.0, 100, 0.999, &R, &t).empty());
  EXPECT_EQ(R, Eigen::Matrix3d::Identity());  // Untouched.
  // All outliers: nothing agrees beyond chance.
  const Scene noise = MakeScene(30, 1.0, 0, 7);
  EXPECT_LT(
      StereoRansac(noise.c, std::vector<double>(30, 0.006), Rig(), 3.0, 500, 0.999, &R, &t).size(),
      5u);
}

TEST(PoseSolvers, PnpRansacOnASubsetReturnsIndicesIntoAll) {
  const Scene s = MakeScene(120, 0.4, 0.3, 8);
  std::vector<int> subset;  // Every other correspondence.
  for (int i = 1; i < static_cast<int>(s.c.size()); i += 2) subset.push_back(i);
  const StereoPinhole cam = Rig();
  const cv::Matx33d K(cam.f, 0, cam.cx, 0, cam.f, cam.cy, 0, 0, 1);
  for (const PnpMethod method : {PnpMethod::kEpnp, PnpMethod::kUsacDefault}) {
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    std::vector<int> inliers;
    ASSERT_TRUE(PnpRansac(s.c, subset, K, 500, 3.0, 0.999, PnpFlags(method), &R, &t, &inliers))
        << ChoiceName(method);
    int right = 0, wrong = 0;
    for (int i : inliers) {
      EXPECT_EQ(i % 2, 1) << ChoiceName(method);
      (s.outlier[i] ? wrong : right) += 1;
    }
    int subset_inliers = 0;
    for (int i : subset) subset_inliers += s.outlier[i] ? 0 : 1;
    EXPECT_GE(right, subset_inliers - 2) << ChoiceName(method);
    EXPECT_LE(wrong, 1) << ChoiceName(method);
    EXPECT_LT(AngleDeg(R, s.R), 1.5) << ChoiceName(method);
    EXPECT_LT((t - s.t).norm(), 0.02) << ChoiceName(method);
  }
}

TEST(PoseSolvers, PnpRansacFailsOnTooFewPoints) {
  const Scene s = MakeScene(3, 0, 0, 9);
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  std::vector<int> inliers = {7};
  EXPECT_FALSE(PnpRansac(s.c, {0, 1, 2}, cv::Matx33d(700, 0, 640, 0, 700, 360, 0, 0, 1), 100, 3.0,
                         0.999, PnpFlags(PnpMethod::kEpnp), &R, &t, &inliers));
}

TEST(PoseSolvers, PnpMethods) {
  // Every name is one method, and each method has its own OpenCV flag.
  std::set<int> flags;
  for (size_t i = 0; i < ChoiceNames(PnpMethod{}).size(); ++i) {
    flags.insert(PnpFlags(static_cast<PnpMethod>(i)));
  }
  EXPECT_EQ(flags.size(), ChoiceNames(PnpMethod{}).size());
  EXPECT_EQ(PnpFlags(PnpMethod::kEpnp), cv::SOLVEPNP_EPNP);
  EXPECT_EQ(PnpFlags(PnpMethod::kUsacMagsac), cv::USAC_MAGSAC);
  EXPECT_EQ(ChoiceName(PnpMethod::kUsacMagsac), "usac_magsac");
}

TEST(PoseSolvers, Conversions) {
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(1.1, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(0.1, 0.2, 0.3);
  cv::Mat rvec, Rcv(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) Rcv.at<double>(r, c) = R(r, c);
  }
  cv::Rodrigues(Rcv, rvec);
  Eigen::Matrix3d R2;
  Eigen::Vector3d t2;
  PoseFromCv(rvec, (cv::Mat_<double>(3, 1) << 0.1, 0.2, 0.3), &R2, &t2);
  EXPECT_LT((R2 - R).norm(), 1e-12);
  EXPECT_EQ(t2, t);
  const Eigen::Matrix4d T = PoseMatrix(R, t);
  EXPECT_EQ(Eigen::Matrix3d(T.topLeftCorner(3, 3)), R);
  EXPECT_EQ(Eigen::Vector3d(T.topRightCorner(3, 1)), t);
  EXPECT_EQ(T.row(3), Eigen::RowVector4d(0, 0, 0, 1));
  const Eigen::Vector3d v(1, -2, 0.5);
  EXPECT_LT((SkewMatrix(t) * v - t.cross(v)).norm(), 1e-15);
  cv::Matx44d m;
  for (int i = 0; i < 16; ++i) m.val[i] = i;
  const Eigen::Matrix4d e = ToEigen(m);
  EXPECT_EQ(e(1, 2), 6);
  EXPECT_EQ(e(3, 0), 12);
  std::vector<cv::Point3f> op;
  std::vector<cv::Point2f> ip;
  const Scene s = MakeScene(4, 0, 0, 10);
  ToCvPoints(s.c, {3, 1}, &op, &ip);
  ASSERT_EQ(op.size(), 2u);
  EXPECT_FLOAT_EQ(op[0].x, static_cast<float>(s.c[3].point_in_object.x()));
  EXPECT_FLOAT_EQ(ip[1].y, static_cast<float>(s.c[1].left_px.y()));
}

}  // namespace
}  // namespace aerograsp
