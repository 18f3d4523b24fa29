#include "modeling/runtime/detection_json.h"

#include "modeling/runtime/detector.h"

namespace aerograsp {

nlohmann::json DetectionToJson(const Detection& d, const std::string& frame) {
  constexpr double kDeg = 180.0 / 3.14159265358979323846;
  nlohmann::json j;
  j["frame"] = frame;
  j["model"] = d.model;
  j["found"] = d.found;
  j["inliers"] = d.inliers;
  j["stereo_inliers"] = d.stereo_inliers;
  j["left_only"] = d.left_only;
  j["right_only"] = d.right_only;
  j["matches"] = d.matches;
  j["stereo_features"] = d.stereo_features;
  j["T_camera_object"] = d.found ? MatrixToJson(d.camera_from_object) : nlohmann::json();
  j["reprojection_error_px"] = d.reprojection_error_px;
  if (d.found) {
    j["rotation_std_deg"] = d.rotation_std_deg;
    j["translation_std_m"] = d.translation_std_m;
  }
  j["window"] = {d.window.x, d.window.y, d.window.width, d.window.height};
  j["time_ms"] = {{"features", d.time.features_ms},
                  {"stereo", d.time.stereo_ms},
                  {"matching", d.time.matching_ms},
                  {"pnp", d.time.pnp_ms},
                  {"total", d.time.total_ms}};
  nlohmann::json grasps = nlohmann::json::array();
  for (const GraspDetection& g : d.grasps) {
    grasps.push_back({{"name", g.name},
                      {"T_camera_grasp", MatrixToJson(g.camera_from_grasp)},
                      {"T_arm_grasp", MatrixToJson(g.arm_from_grasp)},
                      {"joints_deg",
                       {g.arm.theta1_rad * kDeg, g.arm.theta2_rad * kDeg, g.arm.theta3_rad * kDeg}},
                      {"reachable", g.arm.reachable},
                      {"reason", g.arm.reason}});
  }
  j["grasps"] = grasps;
  return j;
}

}  // namespace aerograsp
