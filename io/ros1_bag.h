// ROS 1 bags (`.bag`, format 2.0, read with Debian's rosbag storage library) as stereo captures.
//
// A bag is one .bag file (any chunk compression the library reads: none, bz2, lz4). Capture::Open
// detects it by its extension or its "#ROSBAG V2.0" first line (IsRos1Bag) and calls OpenRos1Bag.
// Message types sensor_msgs/Image, sensor_msgs/CompressedImage and sensor_msgs/CameraInfo (a
// connection whose MD5 sum differs from those types' is refused). Topic choice, pairing,
// calibration and frame names are io/ros_bag.h's, as for ROS 2 bags; the capture's path is the
// bag's folder (a relative --capture.calibration is looked up there).
//
// Before the library reads a bag, every record's lengths are checked against the file (the
// library allocates what they say): a bag that was not closed (a recording cut short) or a
// truncated copy is refused with the offset where the index or the cut record should start and the
// file's size (`rosbag reindex` repairs cut recordings); a chunk claiming over 1 GB uncompressed is
// refused.
//
// Optional at build time: without librosbag-storage-dev, RosbagSupported() is false and
// OpenRos1Bag throws Error saying that this build has no ROS 1 support.
#pragma once

#include <memory>
#include <string>

#include "io/capture.h"

namespace aerograsp {

// Whether this build reads ROS 1 bags.
bool RosbagSupported();
// Whether `path` is a file named *.bag or starting with "#ROSBAG " (a ROS 1 bag).
bool IsRos1Bag(const std::string& path);
// Opens a ROS 1 bag as a capture (masks are added by Capture::Open). Throws Error.
std::unique_ptr<Capture> OpenRos1Bag(const std::string& path, const CaptureOptions& options);

}  // namespace aerograsp
