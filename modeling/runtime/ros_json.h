// Detections as JSON shaped like ROS messages, so a ROS node can fill its messages field by
// field: the object pose as a geometry_msgs/PoseStamped and each grasp as a moveit_msgs/Grasp
// (the fields aerograsp knows). ROS 2 field names (header.stamp.sec / nanosec); SI units.
//
//   {"pose": PoseStamped, "grasps": [Grasp, ...]}
//   PoseStamped = {"header": {"stamp": {"sec": S, "nanosec": N}, "frame_id": F},
//                  "pose": {"position": {"x", "y", "z"} (m),
//                           "orientation": {"x", "y", "z", "w"} (unit quaternion, w >= 0)}}
//   Grasp = {"id": grasp name, "grasp_pose": PoseStamped (the gripper frame: z = approach axis,
//            x = closing axis), "grasp_quality": Grasp::quality (-1 = not scored),
//            "pre_grasp_approach": {"direction": {"header": same header, "vector": {"x", "y",
//            "z"}} (the approach axis, unit), "desired_distance": Grasp::approach_distance_m,
//            "min_distance": 0}, "gripper_opening_m": Grasp::opening_width_m}
//
// Every pose is in the frame `frame_id` names: the unrectified left camera's optical frame
// (x right, y down, z forward), i.e. Detection::camera_from_object and
// GraspDetection::camera_from_grasp exactly; the stamp is the frame's acquisition time.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "io/model.h"
#include "modeling/runtime/detector.h"

namespace aerograsp {

// The rotation of `transform` (4x4, rigid) as a normalised quaternion {x, y, z, w} with w >= 0.
Eigen::Vector4d RosQuaternion(const Eigen::Matrix4d& transform);

// geometry_msgs/PoseStamped of `transform` (4x4, translation in metres). `stamp_ns` < 0 gives
// stamp 0 (unknown, as ROS does).
nlohmann::json RosPoseStamped(const Eigen::Matrix4d& transform, int64_t stamp_ns,
                              const std::string& frame_id);

// The "ros" object of a detection line (see above); null when the object was not found.
// `model_grasps` are the model's grasps (Model::grasps), for quality and approach distance.
nlohmann::json DetectionToRosJson(const Detection& detection,
                                  const std::vector<Grasp>& model_grasps, int64_t stamp_ns,
                                  const std::string& frame_id);

}  // namespace aerograsp
