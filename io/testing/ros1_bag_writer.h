// Test-only writer of ROS 1 bags (header-only; link RosbagStorage::RosbagStorage): a capture's
// frames as sensor_msgs Image or CompressedImage messages plus the CameraInfos a stereo driver
// would publish, written with the rosbag storage library, so that io tests and
// tests/ros1_bag_cli_test.sh can build bags from rendered captures.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <rosbag/bag.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>

#include <opencv2/core.hpp>

#include "io/capture.h"
#include "io/ros_bag.h"

namespace aerograsp {
namespace testing_util {

inline ros::Time RosTime(int64_t stamp_ns) {
  ros::Time t;
  t.fromNSec(static_cast<uint64_t>(stamp_ns));
  return t;
}

inline sensor_msgs::CameraInfo Ros1CameraInfo(int64_t stamp_ns, const RosCameraInfo& info,
                                              const std::string& frame_id) {
  sensor_msgs::CameraInfo m;
  m.header.stamp = RosTime(stamp_ns);
  m.header.frame_id = frame_id;
  m.width = static_cast<uint32_t>(info.width);
  m.height = static_cast<uint32_t>(info.height);
  m.distortion_model = info.distortion_model;
  m.D = info.d;
  std::copy(info.k.begin(), info.k.end(), m.K.begin());
  std::copy(info.r.begin(), info.r.end(), m.R.begin());
  std::copy(info.p.begin(), info.p.end(), m.P.begin());
  return m;
}

// `image` is CV_8UC1 (mono8) or BGR CV_8UC3 (bgr8); `encoding` overrides the field only.
inline sensor_msgs::Image Ros1Image(int64_t stamp_ns, const cv::Mat& image,
                                    const std::string& frame_id, std::string encoding = "") {
  sensor_msgs::Image m;
  m.header.stamp = RosTime(stamp_ns);
  m.header.frame_id = frame_id;
  m.width = static_cast<uint32_t>(image.cols);
  m.height = static_cast<uint32_t>(image.rows);
  if (encoding.empty()) encoding = image.channels() == 1 ? "mono8" : "bgr8";
  m.encoding = encoding;
  m.step = static_cast<uint32_t>(image.cols * image.elemSize());
  m.data.resize(static_cast<size_t>(m.step) * m.height);
  for (int r = 0; r < image.rows; ++r)
    std::memcpy(m.data.data() + static_cast<size_t>(r) * m.step, image.ptr(r), m.step);
  return m;
}

inline sensor_msgs::CompressedImage Ros1CompressedImage(int64_t stamp_ns, const std::string& format,
                                                        const std::string& bytes,
                                                        const std::string& frame_id) {
  sensor_msgs::CompressedImage m;
  m.header.stamp = RosTime(stamp_ns);
  m.header.frame_id = frame_id;
  m.format = format;
  m.data.assign(bytes.begin(), bytes.end());
  return m;
}

inline std::string ReadFileBytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// What WriteRos1Bag writes.
struct Ros1BagSpec {
  bool compressed = false;  // CompressedImage with the capture's image files as they are.
  size_t frames = 0;        // 0 = all.
  std::string left_topic = "/zed/zed_node/left/image_rect_color";
  std::string right_topic = "/zed/zed_node/right/image_rect_color";
  bool camera_info = true;
  int info_width = 0;                 // != 0: the CameraInfos' width (a wrong size).
  int64_t right_offset_ns = 1000000;  // Right header stamp - left header stamp.
  size_t extra_left = 0;              // Left messages without a partner, at the end.
  std::string encoding;               // Raw images: the encoding field ("" = as stored).
  bool lz4 = false;                   // LZ4 chunk compression (default: none).
  int64_t start_ns = 1700000000LL * 1000000000LL;
  int64_t period_ns = 100000000;  // 100 ms.
  std::string frame_id = "left_camera_optical_frame";
};

// The CameraInfo topic of an image topic (as the reader derives it).
inline std::string InfoTopicOf(std::string t) {
  if (t.size() > 11 && t.compare(t.size() - 11, 11, "/compressed") == 0) t.resize(t.size() - 11);
  return t.substr(0, t.rfind('/')) + "/camera_info";
}

// Writes `capture` (a layout with image files, e.g. folders) as a ROS 1 bag. Frame i has the
// header stamp start + i * period (the right image right_offset_ns later) and is received 3 ms
// after it.
inline void WriteRos1Bag(const Capture& capture, const std::string& path, const Ros1BagSpec& spec) {
  rosbag::Bag bag(path, rosbag::bagmode::Write);
  if (spec.lz4) bag.setCompression(rosbag::compression::LZ4);
  if (spec.camera_info) {
    RosCameraInfo li, ri;
    CameraInfosFromCalibration(capture.calibration(), &li, &ri);
    if (spec.info_width) li.width = ri.width = spec.info_width;
    bag.write(InfoTopicOf(spec.left_topic), RosTime(spec.start_ns),
              Ros1CameraInfo(spec.start_ns, li, spec.frame_id));
    bag.write(InfoTopicOf(spec.right_topic), RosTime(spec.start_ns),
              Ros1CameraInfo(spec.start_ns, ri, "right_camera_optical_frame"));
  }
  const size_t n = spec.frames ? std::min(spec.frames, capture.size()) : capture.size();
  const std::filesystem::path root(capture.path());
  for (size_t i = 0; i < n + spec.extra_left; ++i) {
    const size_t k = std::min(i, capture.size() - 1);
    const int64_t stamp = spec.start_ns + static_cast<int64_t>(i) * spec.period_ns;
    const StereoFrame frame = spec.compressed ? StereoFrame() : capture.Read(k);
    for (int side = 0; side < 2; ++side) {
      if (side == 1 && i >= n) break;
      const int64_t s = side == 0 ? stamp : stamp + spec.right_offset_ns;
      const std::string& topic = side == 0 ? spec.left_topic : spec.right_topic;
      const std::string frame_id = side == 0 ? spec.frame_id : "right_camera_optical_frame";
      const ros::Time received = RosTime(s + 3000000);
      if (spec.compressed) {
        const std::filesystem::path file =
            root / (side == 0 ? capture.LeftImageName(k) : capture.RightImageName(k));
        std::string ext = file.extension().string();
        const std::string format = ext == ".png" ? "png" : "jpeg";
        bag.write(topic, received, Ros1CompressedImage(s, format, ReadFileBytes(file), frame_id));
      } else {
        bag.write(topic, received,
                  Ros1Image(s, side == 0 ? frame.left : frame.right, frame_id, spec.encoding));
      }
    }
  }
  bag.close();
}

}  // namespace testing_util
}  // namespace aerograsp
