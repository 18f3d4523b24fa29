// ROS 2 bags (SQLite3 storage, `.db3`, CDR-serialised messages) as stereo captures.
//
// A bag is a folder holding metadata.yaml and one or more *.db3 files (read in name order), or a
// single .db3 file. Capture::Open detects both (IsRos2Bag) and calls OpenRos2Bag. Message types
// sensor_msgs/msg/Image, sensor_msgs/msg/CompressedImage and sensor_msgs/msg/CameraInfo, CDR in
// either byte order. Topic choice, pairing, calibration and frame names are io/ros_bag.h's, as
// for ROS 1 bags. MCAP storage and compressed bags are refused with a hint to convert them.
#pragma once

#include <memory>
#include <string>

#include "io/capture.h"
#include "io/ros_bag.h"

namespace aerograsp {

// Whether `path` is a .db3 file or a folder holding metadata.yaml (a ROS 2 bag).
bool IsRos2Bag(const std::string& path);
// Opens a ROS 2 bag as a capture (masks are added by Capture::Open). Throws Error.
std::unique_ptr<Capture> OpenRos2Bag(const std::string& path, const CaptureOptions& options);

}  // namespace aerograsp
