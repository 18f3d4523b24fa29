#include "modeling/runtime/arm.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "io/options.h"

namespace aerograsp {
namespace {

constexpr double kPi = 3.14159265358979323846;

ArmOptions WideLimits() {
  ArmOptions o;
  o.link1_m = 0.23;
  o.link2_m = 0.17;
  o.theta1_min_deg = -180;
  o.theta1_max_deg = 180;
  o.theta2_min_deg = -180;
  o.theta2_max_deg = 180;
  o.theta3_min_deg = 0;
  o.theta3_max_deg = 180;
  return o;
}

TEST(Arm, RandomReachableTargetsRoundTripThroughForwardKinematics) {
  const ArmOptions o = WideLimits();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(-1, 1);
  std::uniform_real_distribution<double> reach(std::abs(o.link1_m - o.link2_m) + 1e-6,
                                               o.link1_m + o.link2_m - 1e-6);
  double worst = 0;
  for (int i = 0; i < 2000; ++i) {
    Eigen::Vector3d dir(unit(rng), unit(rng), unit(rng));
    if (dir.norm() < 1e-3) continue;
    const Eigen::Vector3d target = dir.normalized() * reach(rng);
    const ArmSolution s = SolveArmIk(target, o);
    ASSERT_TRUE(s.reachable) << s.reason << " for target " << target.transpose();
    const Eigen::Vector3d fk = ArmForward(s.theta1_rad, s.theta2_rad, s.theta3_rad, o);
    worst = std::max(worst, (fk - target).norm());
  }
  EXPECT_LT(worst, 1e-9);
}

TEST(Arm, ForwardThenInverseRecoversElbowUpAngles) {
  ArmOptions o;  // Paper-like defaults.
  // theta2 elevated, elbow bent: an elbow-up pose the IK must reproduce exactly.
  const double t1 = 0.3, t2 = 0.9, t3 = 1.7;
  const Eigen::Vector3d target = ArmForward(t1, t2, t3, o);
  const ArmSolution s = SolveArmIk(target, o);
  ASSERT_TRUE(s.reachable) << s.reason;
  EXPECT_NEAR(s.theta1_rad, t1, 1e-12);
  EXPECT_NEAR(s.theta2_rad, t2, 1e-12);
  EXPECT_NEAR(s.theta3_rad, t3, 1e-12);
  // Stretched straight forward along +x: theta3 = pi, theta2 = 0.
  const ArmSolution straight = SolveArmIk({o.link1_m + o.link2_m, 0, 0}, o);
  ASSERT_TRUE(straight.reachable) << straight.reason;
  EXPECT_NEAR(straight.theta3_rad, kPi, 1e-6);
  EXPECT_NEAR(straight.theta2_rad, 0, 1e-6);
}

TEST(Arm, UnreachableTargetsAreReported) {
  const ArmOptions o = WideLimits();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(-1, 1);
  for (int i = 0; i < 500; ++i) {
    Eigen::Vector3d dir(unit(rng), unit(rng), unit(rng));
    if (dir.norm() < 1e-3) continue;
    dir.normalize();
    const ArmSolution far = SolveArmIk(dir * (o.link1_m + o.link2_m + 1e-4 + 0.5 * (i % 7)), o);
    EXPECT_FALSE(far.reachable);
    EXPECT_NE(far.reason.find("outside the reach"), std::string::npos) << far.reason;
    const ArmSolution near = SolveArmIk(dir * (std::abs(o.link1_m - o.link2_m) * 0.5), o);
    EXPECT_FALSE(near.reachable);
  }
  // Within reach but behind the base: breaks the default theta1 limit of +-90 deg.
  ArmOptions limited;
  const ArmSolution behind = SolveArmIk({-0.2, 0.05, 0.0}, limited);
  EXPECT_FALSE(behind.reachable);
  EXPECT_NE(behind.reason.find("theta1"), std::string::npos) << behind.reason;
  // Directly above a folded elbow would need theta3 below its 10 deg limit.
  const ArmSolution folded = SolveArmIk({0.01, 0, 0.0}, limited);
  EXPECT_FALSE(folded.reachable);
}

TEST(Arm, PaperMountingTransform) {
  ArmOptions o;
  const Eigen::Matrix4d camera_from_arm = o.CameraFromArm();
  // The arm origin sits at t in the camera frame.
  const Eigen::Vector3d t = camera_from_arm.block<3, 1>(0, 3);
  EXPECT_NEAR((t - Eigen::Vector3d(0.06, 0.1, 0)).norm(), 0, 1e-15);
  // The arm's z axis seen from the camera: rotated by 30 deg about x.
  const Eigen::Vector3d z_in_camera = camera_from_arm.block<3, 3>(0, 0) * Eigen::Vector3d::UnitZ();
  EXPECT_NEAR(z_in_camera.y(), -std::sin(30 * kPi / 180), 1e-12);
  EXPECT_NEAR(z_in_camera.z(), std::cos(30 * kPi / 180), 1e-12);
  EXPECT_TRUE((o.ArmFromCamera() * camera_from_arm).isApprox(Eigen::Matrix4d::Identity(), 1e-12));
}

TEST(Arm, OptionsCheckAndRegister) {
  ArmOptions o;
  std::string error;
  EXPECT_TRUE(o.Check(&error)) << error;
  o.link2_m = 0;
  EXPECT_FALSE(o.Check(&error));
  EXPECT_NE(error.find("link"), std::string::npos);
  ArmOptions r;
  OptionRegistry registry;
  r.Register(&registry);
  registry.FromJson({{"arm", {{"link1_m", 0.3}}}}, "test");
  EXPECT_DOUBLE_EQ(r.link1_m, 0.3);
}

}  // namespace
}  // namespace aerograsp
