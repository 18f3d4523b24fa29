// The JSON form of a detection: one line of `aerograsp detect --output` (also the Python
// binding's). Included by detector.h; Detection is defined there.
#pragma once

#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "io/matrix.h"  // MatrixToJson, the form of every T_* field.

namespace aerograsp {

struct Detection;

// One line of `aerograsp detect --output`: frame, model, found, inliers, stereo_inliers,
// left_only, right_only, matches, stereo_features, T_camera_object (camera_from_object; null when
// not found), reprojection_error_px, rotation_std_deg and translation_std_m (when found), window
// [x, y, w, h], time_ms, grasps (T_camera_grasp, T_arm_grasp, joints_deg, reachable, reason).
nlohmann::json DetectionToJson(const Detection& detection, const std::string& frame);

}  // namespace aerograsp
