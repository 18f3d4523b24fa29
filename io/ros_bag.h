// What ROS 1 bags (io/ros1_bag.h) and ROS 2 bags (io/ros2_bag.h) share as stereo captures: the
// choice of the image topics, the pairing of left and right messages by header stamp, the
// calibration (CameraInfo topics or a calibration file), the decoding of sensor_msgs Image and
// CompressedImage payloads and the CameraInfo <-> StereoCalibration conversion. Each bag format
// implements BagStorage (how topics and messages are found and deserialised); OpenBagCapture
// does the rest, so both formats behave alike.
//
// Topics: CaptureOptions::left_topic / right_topic, or the first pair present of
//   /zed/zed_node/{left,right}/image_rect_color, /zed2/zed_node/{left,right}/image_rect_color,
//   /camera/infra1/image_rect_raw + /camera/infra2/image_rect_raw (RealSense),
//   /cam0/image_raw + /cam1/image_raw (EuRoC), any <prefix>/left/image_raw +
//   <prefix>/right/image_raw,
// each pair tried as is and then with "/compressed" appended. Message types: sensor_msgs Image
// (mono8, bgr8, rgb8, bgra8, rgba8; frames are CV_8UC1 or BGR CV_8UC3) and sensor_msgs
// CompressedImage (JPEG/PNG, decoded with cv::imdecode as image files are).
// Left and right messages are paired by header stamp within CaptureOptions::stamp_tolerance_ms
// (the bag's receive time when a header stamp is 0); unpaired messages are counted in a warning.
// Frames are named "<left header stamp in ns>.png"; LeftImageName/RightImageName are
// "left/<stamp>.png" and "right/<stamp>.png" (as for the video layouts). Capture::stamp_ns is
// the left header stamp, Capture::camera_frame_id the first left message's header.frame_id.
//
// Calibration: the file CaptureOptions::calibration when given (calibration.yaml, a Kalibr
// camchain*.yaml or a ZED SN*.conf; relative to the bag's folder or as given), else the first
// CameraInfo message of each image topic's `<prefix>/camera_info` (the image topic without
// "/compressed" and its last name).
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
// OpenCV's order; an empty D means no distortion; other models are refused. Binning and a region
// of interest are refused (the images must be full resolution).
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "io/calibration.h"
#include "io/capture.h"

namespace aerograsp {

// The calibration fields of a sensor_msgs CameraInfo (ROS 1 names them D K R P, ROS 2 d k r p).
struct RosCameraInfo {
  int width = 0;
  int height = 0;
  std::string distortion_model;
  std::vector<double> d;
  std::array<double, 9> k{};              // Row-major 3x3.
  std::array<double, 9> r{};              // Row-major 3x3, rectification rotation.
  std::array<double, 12> p{};             // Row-major 3x4, rectified projection.
  uint32_t binning_x = 0, binning_y = 0;  // 0 and 1 both mean "no binning".
  uint32_t roi_x_offset = 0, roi_y_offset = 0, roi_width = 0, roi_height = 0;  // 0 = full image.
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

// Decodes a sensor_msgs Image payload (row `step` bytes apart, `n` bytes at `data`) to CV_8UC1 or
// BGR CV_8UC3. Throws Error starting with `what` for an unsupported encoding or sizes that do not
// fit the data.
cv::Mat DecodeRosImage(uint32_t width, uint32_t height, const std::string& encoding, uint32_t step,
                       const uint8_t* data, size_t n, const std::string& what);
// Decodes a sensor_msgs CompressedImage payload (JPEG or PNG) to CV_8UC1 or BGR CV_8UC3.
cv::Mat DecodeRosCompressedImage(const std::string& format, const uint8_t* data, size_t n,
                                 const std::string& what);

// The message types OpenBagCapture handles, whatever the bag format calls them.
enum class RosMessageKind { kImage, kCompressedImage, kCameraInfo, kOther };

// One message of a topic: where the storage finds it and its stamp.
struct BagMessageRef {
  size_t file = 0;    // Storage-defined (ROS 2: the .db3 file; ROS 1: 0).
  int64_t id = 0;     // Storage-defined (ROS 2: the row id; ROS 1: the message's index).
  int64_t stamp = 0;  // Header stamp in ns (the receive time when the header stamp is 0).
  size_t index = 0;   // Position in the topic (receive order), for messages.
};

// A bag format's access to its topics and messages.
class BagStorage {
 public:
  struct Topic {
    std::string type;  // As the bag spells it ("sensor_msgs/Image", "sensor_msgs/msg/Image").
    RosMessageKind kind = RosMessageKind::kOther;
  };
  virtual ~BagStorage() = default;

  // Every topic of the bag by name.
  virtual const std::map<std::string, Topic>& topics() const = 0;
  // Throws Error when `topic` (about to be used) cannot be read, e.g. an unknown serialisation.
  virtual void CheckTopic(const std::string& topic) const {}
  // The messages of an image topic with their stamps, in receive order.
  virtual std::vector<BagMessageRef> Stamps(const std::string& topic) = 0;
  // Decodes one image message of `topic` (CV_8UC1 or BGR CV_8UC3); `frame_id`, when not null,
  // receives its header.frame_id. Safe to call from several threads.
  virtual cv::Mat ReadImage(const std::string& topic, const BagMessageRef& m,
                            std::string* frame_id) const = 0;
  // The first CameraInfo message of `topic`; false when the topic has no messages.
  virtual bool FirstCameraInfo(const std::string& topic, RosCameraInfo* info) = 0;
  // Names a message in errors: "<file>: topic <topic> message <index> (...)".
  virtual std::string MessageWhat(const std::string& topic, const BagMessageRef& m) const = 0;
};

// The capture of `storage` (see the top of this file). `bag` names the bag in messages, `root` is
// the capture's folder (Capture::path(); relative calibration files are looked up there),
// `layout` is "ros1-bag" or "ros2-bag". Throws Error.
std::unique_ptr<Capture> OpenBagCapture(std::unique_ptr<BagStorage> storage, const std::string& bag,
                                        const std::string& root, const std::string& layout,
                                        const CaptureOptions& options);

// Shared with capture.cc: the baseline and left/right warnings every capture gets.
void AddCalibrationWarnings(const StereoCalibration& c, const std::string& calibration_format,
                            std::vector<std::string>* warnings);

}  // namespace aerograsp
