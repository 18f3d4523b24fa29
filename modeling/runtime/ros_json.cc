// ROS-shaped detection JSON. See modeling/runtime/ros_json.h.
#include "modeling/runtime/ros_json.h"

#include <Eigen/Geometry>

namespace aerograsp {

Eigen::Vector4d RosQuaternion(const Eigen::Matrix4d& transform) {
  const Eigen::Matrix3d r = transform.topLeftCorner<3, 3>();
  Eigen::Quaterniond q(r);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return {q.x(), q.y(), q.z(), q.w()};
}

nlohmann::json RosPoseStamped(const Eigen::Matrix4d& transform, int64_t stamp_ns,
                              const std::string& frame_id) {
  const int64_t ns = stamp_ns < 0 ? 0 : stamp_ns;
  const Eigen::Vector4d q = RosQuaternion(transform);
  return {{"header",
           {{"stamp", {{"sec", ns / 1000000000LL}, {"nanosec", ns % 1000000000LL}}},
            {"frame_id", frame_id}}},
          {"pose",
           {{"position", {{"x", transform(0, 3)}, {"y", transform(1, 3)}, {"z", transform(2, 3)}}},
            {"orientation", {{"x", q[0]}, {"y", q[1]}, {"z", q[2]}, {"w", q[3]}}}}}};
}

nlohmann::json DetectionToRosJson(const Detection& d, const std::vector<Grasp>& model_grasps,
                                  int64_t stamp_ns, const std::string& frame_id) {
  if (!d.found) return nullptr;
  nlohmann::json out;
  out["pose"] = RosPoseStamped(d.camera_from_object, stamp_ns, frame_id);
  nlohmann::json grasps = nlohmann::json::array();
  for (const GraspDetection& g : d.grasps) {
    const Grasp* model = nullptr;
    for (const Grasp& m : model_grasps)
      if (m.name == g.name) model = &m;
    nlohmann::json pose = RosPoseStamped(g.camera_from_grasp, stamp_ns, frame_id);
    const Eigen::Vector3d approach = g.camera_from_grasp.block<3, 1>(0, 2).normalized();
    grasps.push_back(
        {{"id", g.name},
         {"grasp_pose", pose},
         {"grasp_quality", model ? model->quality : -1.0},
         {"pre_grasp_approach",
          {{"direction",
            {{"header", pose["header"]},
             {"vector", {{"x", approach.x()}, {"y", approach.y()}, {"z", approach.z()}}}}},
           {"desired_distance", model ? model->approach_distance_m : 0.0},
           {"min_distance", 0.0}}},
         {"gripper_opening_m", model ? model->opening_width_m : 0.0}});
  }
  out["grasps"] = grasps;
  return out;
}

}  // namespace aerograsp
