// The JSON form of a detection: one line of `aerograsp detect --output` (also the Python
// binding's). Included by detector.h; Detection is defined there.
#pragma once

#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace aerograsp {

struct Detection;

// Row-major nested list [[r00, r01, r02, t0], ...] of a 4x4 transform.
nlohmann::json MatrixToJson(const Eigen::Matrix4d& m);
// One line of `aerograsp detect --output`: frame, model, found, inliers, stereo_inliers,
// left_only, right_only, matches, stereo_features, T_camera_object (camera_from_object; null when
// not found), reprojection_error_px, rotation_std_deg and translation_std_m (when found), window
// [x, y, w, h], time_ms, grasps (T_camera_grasp, T_arm_grasp, joints_deg, reachable, reason).
nlohmann::json DetectionToJson(const Detection& detection, const std::string& frame);

}  // namespace aerograsp
