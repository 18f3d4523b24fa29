// ROS 2 bags (SQLite3 storage, `.db3`, CDR-serialised messages) as stereo captures, and the
// conversion between sensor_msgs/msg/CameraInfo and StereoCalibration.
//
// A bag is a folder holding metadata.yaml and one or more *.db3 files (read in name order), or a
// single .db3 file. Capture::Open detects both (IsRos2Bag) and calls OpenRos2Bag.
//
// Topics: CaptureOptions::left_topic / right_topic, or the first pair present of
//   /zed/zed_node/{left,right}/image_rect_color, /zed2/zed_node/{left,right}/image_rect_color,
//   /camera/infra1/image_rect_raw + /camera/infra2/image_rect_raw (RealSense),
//   /cam0/image_raw + /cam1/image_raw (EuRoC), any <prefix>/left/image_raw +
//   <prefix>/right/image_raw,
// each pair tried as is and then with "/compressed" appended. Message types:
// sensor_msgs/msg/Image (mono8, bgr8, rgb8, bgra8, rgba8; frames are CV_8UC1 or BGR CV_8UC3) and
// sensor_msgs/msg/CompressedImage (JPEG/PNG, decoded with cv::imdecode as image files are).
// Left and right messages are paired by header stamp within CaptureOptions::stamp_tolerance_ms
// (the bag's receive time when a header stamp is 0); unpaired messages are counted in a warning.
// Frames are named "<left header stamp in ns>.png"; LeftImageName/RightImageName are
// "left/<stamp>.png" and "right/<stamp>.png" (as for the video layouts).
//
// Calibration: the file CaptureOptions::calibration when given (calibration.yaml, a Kalibr
// camchain*.yaml or a ZED SN*.conf), else the first CameraInfo message of each image topic's
// `<prefix>/camera_info` (the image topic without "/compressed" and its last name).
//
// CameraInfo convention (REP 104 / sensor_msgs docs): K, D describe the raw image; R rotates the
// camera frame into the rectified frame (x_rect = R x_cam); P = K' [I | t] projects points given
// in the common rectified frame (the left rectified frame, so the left P has t = 0 and the right P
// has P[0][3] = Tx = -fx' * B). The camera's rectified frame is x_rect = x_common + t, so
//   x_right_rect = x_left_rect + (t_right - t_left)
//   right_from_left_R = R_right^T * R_left
//   right_from_left_t = R_right^T * (t_right - t_left),   t = ((P03 - cx' P23) / fx',
//                                                              (P13 - cy' P23) / fy', P23).
// D: "plumb_bob" (k1 k2 t1 t2 k3) and "rational_polynomial" (k1 k2 t1 t2 k3 k4 k5 k6) are
// OpenCV's order; an empty D means no distortion; other models are refused.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "io/calibration.h"
#include "io/capture.h"

namespace aerograsp {

// The calibration fields of a sensor_msgs/msg/CameraInfo.
struct RosCameraInfo {
  int width = 0;
  int height = 0;
  std::string distortion_model;
  std::vector<double> d;
  std::array<double, 9> k{};   // Row-major 3x3.
  std::array<double, 9> r{};   // Row-major 3x3, rectification rotation.
  std::array<double, 12> p{};  // Row-major 3x4, rectified projection.
};

// The rig described by a stereo pair's CameraInfos (see the convention above), validated.
// Throws Error naming `source` and the field.
StereoCalibration CalibrationFromCameraInfos(const RosCameraInfo& left, const RosCameraInfo& right,
                                             const std::string& source);
// The CameraInfos a ROS stereo driver would publish for `calibration`: R and P from
// cv::stereoRectify (CALIB_ZERO_DISPARITY, alpha 0). D is plumb_bob (padded to 5) for up to 5
// coefficients, rational_polynomial for 8; other counts throw Error.
void CameraInfosFromCalibration(const StereoCalibration& calibration, RosCameraInfo* left,
                                RosCameraInfo* right);

// Whether `path` is a .db3 file or a folder holding metadata.yaml (a ROS 2 bag).
bool IsRos2Bag(const std::string& path);
// Opens a ROS 2 bag as a capture (masks are added by Capture::Open). Throws Error.
std::unique_ptr<Capture> OpenRos2Bag(const std::string& path, const CaptureOptions& options);

// Shared with capture.cc: the baseline and left/right warnings every capture gets.
void AddCalibrationWarnings(const StereoCalibration& c, const std::string& calibration_format,
                            std::vector<std::string>* warnings);

}  // namespace aerograsp
