// Tests of the ROS-shaped detection JSON (modeling/runtime/ros_json.h): the quaternion is the
// rotation's (normalised, w >= 0) and the PoseStamped / Grasp fields carry the pose's numbers.
#include "modeling/runtime/ros_json.h"

#include <cmath>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

namespace aerograsp {
namespace {

Eigen::Matrix4d Pose(const Eigen::AngleAxisd& r, const Eigen::Vector3d& t) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = r.toRotationMatrix();
  m.block<3, 1>(0, 3) = t;
  return m;
}

TEST(RosJson, QuaternionIsTheRotationWithNonNegativeW) {
  for (double angle : {0.0, 0.3, 1.5, 3.0, M_PI, 4.0, 6.0}) {
    const Eigen::Vector3d axis = Eigen::Vector3d(0.2, -0.5, 0.8).normalized();
    const Eigen::Matrix4d m = Pose(Eigen::AngleAxisd(angle, axis), {0.1, -0.2, 0.6});
    const Eigen::Vector4d q = RosQuaternion(m);
    EXPECT_NEAR(q.norm(), 1.0, 1e-15) << angle;
    EXPECT_GE(q[3], 0.0) << angle;
    const Eigen::Matrix3d r = Eigen::Quaterniond(q[3], q[0], q[1], q[2]).toRotationMatrix();
    EXPECT_LT((r - m.topLeftCorner<3, 3>()).cwiseAbs().maxCoeff(), 1e-12) << angle;
  }
}

TEST(RosJson, PoseStampedAndGraspFields) {
  Detection d;
  EXPECT_TRUE(DetectionToRosJson(d, {}, 5, "cam").is_null());
  d.found = true;
  d.camera_from_object = Pose(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitY()), {0.1, 0.2, 0.9});
  GraspDetection g;
  g.name = "top";
  g.camera_from_grasp = Pose(Eigen::AngleAxisd(2.0, Eigen::Vector3d::UnitX()), {0.1, 0.1, 0.8});
  d.grasps.push_back(g);
  Grasp model;
  model.name = "top";
  model.quality = 0.75;
  model.approach_distance_m = 0.12;
  const nlohmann::json j = DetectionToRosJson(d, {model}, 1700000000123456789LL, "zed_left");
  const nlohmann::json& header = j["pose"]["header"];
  EXPECT_EQ(header["stamp"]["sec"], 1700000000);
  EXPECT_EQ(header["stamp"]["nanosec"], 123456789);
  EXPECT_EQ(header["frame_id"], "zed_left");
  EXPECT_EQ(j["pose"]["pose"]["position"]["z"].get<double>(), 0.9);
  EXPECT_NEAR(j["pose"]["pose"]["orientation"]["y"].get<double>(), std::sin(0.35), 1e-15);
  EXPECT_NEAR(j["pose"]["pose"]["orientation"]["w"].get<double>(), std::cos(0.35), 1e-15);
  const nlohmann::json& grasp = j["grasps"][0];
  EXPECT_EQ(grasp["id"], "top");
  EXPECT_EQ(grasp["grasp_quality"].get<double>(), 0.75);
  EXPECT_EQ(grasp["pre_grasp_approach"]["desired_distance"].get<double>(), 0.12);
  EXPECT_EQ(grasp["grasp_pose"]["header"], header);
  // The approach direction is the gripper's z axis in the camera frame.
  const nlohmann::json& v = grasp["pre_grasp_approach"]["direction"]["vector"];
  EXPECT_NEAR(v["y"].get<double>(), -std::sin(2.0), 1e-15);
  EXPECT_NEAR(v["z"].get<double>(), std::cos(2.0), 1e-15);
  // No stamp: 0, as ROS marks an unknown time.
  EXPECT_EQ(RosPoseStamped(d.camera_from_object, -1, "c")["header"]["stamp"]["sec"], 0);
}

}  // namespace
}  // namespace aerograsp
