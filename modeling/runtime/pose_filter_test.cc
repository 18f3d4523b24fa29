#include "modeling/runtime/pose_filter.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

namespace aerograsp {
namespace {

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

// The object 0.6 m ahead, moving at 0.2 m/s sideways and 0.1 m/s closer, turning at 20 deg/s.
Eigen::Matrix4d TrueCameraFromObject(double t) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.block<3, 3>(0, 0) =
      (Eigen::AngleAxisd(20 * kDegToRad * t, Eigen::Vector3d(0.2, 1, 0.3).normalized()) *
       Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  T.block<3, 1>(0, 3) = Eigen::Vector3d(0.2 * t - 0.1, 0.05, 0.6 - 0.1 * t);
  return T;
}

double RotationDeg(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  return Eigen::AngleAxisd(a.block<3, 3>(0, 0).transpose() * b.block<3, 3>(0, 0)).angle() /
         kDegToRad;
}

double TranslationM(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  return (a.block<3, 1>(0, 3) - b.block<3, 1>(0, 3)).norm();
}

// Noisy measurements (3 mm, 1 deg per axis) of a smooth motion at 30 fps: after a short start,
// the filtered pose is clearly closer to the truth than the raw one.
TEST(PoseFilter, SmoothsANoisyConstantVelocityMotion) {
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 1);
  PoseFilter filter;
  double raw_t = 0, raw_r = 0, filtered_t = 0, filtered_r = 0;
  int counted = 0;
  for (int i = 0; i < 90; ++i) {
    const double t = i / 30.0;
    const Eigen::Matrix4d truth = TrueCameraFromObject(t);
    Eigen::Matrix4d measured = truth;
    measured.block<3, 1>(0, 3) += 0.003 * Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    const Eigen::Vector3d w = 1.0 * kDegToRad * Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    measured.block<3, 3>(0, 0) =
        Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() * truth.block<3, 3>(0, 0);
    ASSERT_TRUE(filter.Update(t, true, measured, 0.003, 1.0));
    ASSERT_EQ(filter.updates(), i + 1) << "restarted at frame " << i;
    if (i < 15) continue;
    ++counted;
    raw_t += std::pow(TranslationM(measured, truth), 2);
    raw_r += std::pow(RotationDeg(measured, truth), 2);
    filtered_t += std::pow(TranslationM(filter.camera_from_object(), truth), 2);
    filtered_r += std::pow(RotationDeg(filter.camera_from_object(), truth), 2);
  }
  raw_t = std::sqrt(raw_t / counted), raw_r = std::sqrt(raw_r / counted);
  filtered_t = std::sqrt(filtered_t / counted), filtered_r = std::sqrt(filtered_r / counted);
  std::printf("RMS error raw %.2f mm %.2f deg, filtered %.2f mm %.2f deg\n", 1000 * raw_t, raw_r,
              1000 * filtered_t, filtered_r);
  EXPECT_LT(filtered_t, 0.7 * raw_t);
  EXPECT_LT(filtered_r, 0.7 * raw_r);
  // The velocities are those of the motion.
  EXPECT_NEAR(filter.velocity_m_s().x(), 0.2, 0.05);
  EXPECT_NEAR(filter.velocity_m_s().z(), -0.1, 0.05);
  EXPECT_NEAR(filter.angular_velocity_rad_s().norm(), 20 * kDegToRad, 8 * kDegToRad);
}

// Lost, a long gap, time going back, a jump: the filter restarts from the measurement itself.
TEST(PoseFilter, RestartsOnLossGapsAndJumps) {
  PoseFilter filter;
  for (int i = 0; i < 5; ++i) filter.Update(i / 30.0, true, TrueCameraFromObject(i / 30.0), 0, 0);
  EXPECT_EQ(filter.updates(), 5);
  EXPECT_FALSE(filter.Update(5 / 30.0, false, Eigen::Matrix4d::Identity(), 0, 0));
  EXPECT_FALSE(filter.valid());
  const Eigen::Matrix4d m = TrueCameraFromObject(0.2);
  EXPECT_TRUE(filter.Update(6 / 30.0, true, m, 0, 0));
  EXPECT_EQ(filter.updates(), 1);
  EXPECT_EQ(filter.camera_from_object(), m);
  filter.Update(7 / 30.0, true, TrueCameraFromObject(7 / 30.0), 0, 0);
  EXPECT_EQ(filter.updates(), 2);
  filter.Update(2.0, true, TrueCameraFromObject(2.0), 0, 0);  // A gap of 1.8 s.
  EXPECT_EQ(filter.updates(), 1);
  filter.Update(1.0, true, TrueCameraFromObject(1.0), 0, 0);  // Back in time.
  EXPECT_EQ(filter.updates(), 1);
  filter.Update(1.0 + 1 / 30.0, true, TrueCameraFromObject(1.0 + 1 / 30.0), 0, 0);
  EXPECT_EQ(filter.updates(), 2);
  Eigen::Matrix4d far = TrueCameraFromObject(1.0 + 2 / 30.0);
  far(0, 3) += 0.3;  // 30 cm off the prediction.
  filter.Update(1.0 + 2 / 30.0, true, far, 0.002, 0.5);
  EXPECT_EQ(filter.updates(), 1);
  EXPECT_EQ(filter.camera_from_object(), far);
}

TEST(PoseFilter, GraspsMoveWithTheFilteredPose) {
  Detection raw;
  raw.found = true;
  raw.camera_from_object = TrueCameraFromObject(0);
  GraspDetection g;
  Eigen::Matrix4d object_from_grasp = Eigen::Matrix4d::Identity();
  object_from_grasp(2, 3) = 0.07;
  Eigen::Matrix4d arm_from_camera = Eigen::Matrix4d::Identity();
  arm_from_camera(0, 3) = 0.1;
  g.camera_from_grasp = raw.camera_from_object * object_from_grasp;
  g.arm_from_grasp = arm_from_camera * g.camera_from_grasp;
  raw.grasps.push_back(g);
  PoseFilter filter;
  filter.Update(0, raw);
  Detection next = raw;
  next.camera_from_object = TrueCameraFromObject(1 / 30.0);
  next.grasps[0].camera_from_grasp = next.camera_from_object * object_from_grasp;
  next.grasps[0].arm_from_grasp = arm_from_camera * next.grasps[0].camera_from_grasp;
  filter.Update(1 / 30.0, next);
  const FilteredDetection f = Filtered(filter, next);
  ASSERT_TRUE(f.valid);
  ASSERT_EQ(f.camera_from_grasp.size(), 1u);
  EXPECT_TRUE(f.camera_from_grasp[0].isApprox(f.camera_from_object * object_from_grasp, 1e-12));
  EXPECT_TRUE(f.arm_from_grasp[0].isApprox(arm_from_camera * f.camera_from_grasp[0], 1e-12));
  next.found = false;
  EXPECT_FALSE(Filtered(filter, next).valid);
}

}  // namespace
}  // namespace aerograsp
