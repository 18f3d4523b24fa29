// Stereo captures: a folder of stereo frames plus its calibration, in any supported layout.
//
// `Capture::Open(path)` detects the layout:
//   folders     left/ + right/ paired by file name, with calibration.yaml (aerograsp/OpenCV
//               FileStorage: image_width image_height M1 D1 M2 D2 R T, T in metres) or with
//               intrinsics.yml + extrinsics.yml from OpenCV's stereo_calib sample (T in the
//               chessboard's unit, scaled by CaptureOptions::calib_unit).
//   zed         a ZED factory calibration SN*.conf with left/ + right/ or side-by-side frames/.
//   side-by-side  frames/ with images twice as wide as one camera (left half = left camera),
//               or a side-by-side video (*.mp4, *.avi, *.mov, *.mkv) read through OpenCV.
//   two-videos  left.mp4 + right.mp4 (any of those extensions; or any two files named with
//               CaptureOptions::left_video / right_video), frame i of one with frame i of the
//               other, plus a calibration in the folder. Frames are decoded exactly in order
//               (no container seeks) and named 000000.png, 000001.png, ... by their index.
//   euroc       the EuRoC/ASL layout mav0/cam0, mav0/cam1 (sensor.yaml with T_BS, pairing by
//               timestamp), or a Kalibr camchain (camchain*.yaml) next to it.
//   ros2-bag    a ROS 2 bag (folder with metadata.yaml + *.db3, or one .db3 file): image topics
//               paired by header stamp, calibration from CameraInfo or CaptureOptions::calibration
//               (see io/ros_bag.h, io/ros2_bag.h).
//   ros1-bag    a ROS 1 bag (one .bag file), the same way (io/ros1_bag.h; builds without
//               librosbag-storage-dev refuse it saying so).
// Frames are named by the left image's file name (e.g. "000012.png"). Every problem — unpaired or
// missing images, a size the calibration does not describe, unreadable files, malformed or
// incomplete calibration — throws Error naming the file and what is wrong.
//
// Masks (optional, any layout) follow COLMAP's `--ImageReader.mask_path` convention, with the
// capture folder as the image root:
//   - the masks folder is `masks/` in the capture folder, or CaptureOptions::masks
//     (`--capture.masks DIR`, relative to the capture folder or absolute; it must exist);
//   - the mask of an image is named after the image's name relative to the capture folder
//     (Capture::LeftImageName / RightImageName) plus ".png": masks/left/000012.png.png,
//     masks/right/000012.png.png, masks/mav0/cam0/data/<stamp>.png.png, masks/left01.jpg.png.
//     Side-by-side and video captures use the synthetic names those functions return
//     ("left/000012.png", "right/000012.png");
//   - a mask named exactly like the image (masks/left/000012.png) is accepted too, since many
//     tools write that; when both files exist, the COLMAP name wins;
//   - a mask is read as 8-bit greyscale (any format cv::imread decodes; colour is converted).
//     0 (black) = ignore the pixel, any other value = use it (COLMAP's and OpenCV's
//     detector-mask convention);
//   - an image without a mask is used whole, and Open() adds a warning naming the folder, how many
//     frames have masks and the first missing file when a masks folder exists but some or all
//     images have none;
//   - a mask whose size differs from its image's, or that cannot be decoded, throws Error naming
//     the mask file (Open() checks the first mask found; Read() checks each frame's).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "io/calibration.h"

namespace aerograsp {

class OptionRegistry;

struct CaptureOptions {
  // Metres per unit of the calibration's translation (OpenCV stereo_calib writes chessboard
  // squares; a 25 mm square means 0.025).
  double calib_unit = 1.0;
  // Two-video captures whose files are not named left.* / right.*: the two files, relative to
  // the capture folder or absolute. Both or neither.
  std::string left_video;
  std::string right_video;
  // Folder of per-image masks (see "Masks" above), relative to the capture folder or absolute.
  // Empty: `masks/` in the capture folder when it exists, else no masks.
  std::string masks;
  // ROS 1 and ROS 2 bags (io/ros_bag.h): the left and right image topics (both or neither; empty =
  // try the usual ZED / RealSense / EuRoC / <prefix>/left|right names), how far apart (ms) the
  // header stamps of a left and a right image may be to form a pair, and a calibration file used
  // instead of the bag's CameraInfo topics (relative to the capture folder or as given;
  // calibration.yaml, a Kalibr camchain*.yaml or a ZED SN*.conf). The calibration file is for bags
  // only.
  std::string left_topic;
  std::string right_topic;
  double stamp_tolerance_ms = 5.0;
  std::string calibration;

  bool Check(std::string* error) const;
  void Register(OptionRegistry* registry);
};

struct StereoFrame {
  std::string name;  // Frame name, e.g. "000012.png".
  cv::Mat left;      // As stored: CV_8UC1 or CV_8UC3 (BGR).
  cv::Mat right;
  // The images' masks (see "Masks" above): CV_8UC1 of the image's size, 0 = ignore the pixel,
  // nonzero = use it. Empty when the image has no mask (use all of it).
  cv::Mat left_mask;
  cv::Mat right_mask;
};

class Capture {
 public:
  virtual ~Capture() = default;

  // Opens and checks a capture folder (or a side-by-side video file). Throws Error.
  static std::unique_ptr<Capture> Open(const std::string& path,
                                       const CaptureOptions& options = CaptureOptions());

  const std::string& path() const { return path_; }
  // "<layout>" for the aerograsp layout with calibration.yaml, else "<layout>+<calibration>":
  // "folders", "folders+zed-conf", "flat-pairs+opencv-stereo-calib", "euroc", "two-videos",
  // "euroc+kalibr-camchain", "side-by-side+zed-conf", "side-by-side-video", ...
  const std::string& format() const { return format_; }
  // Image layout: "folders" (left/ + right/), "flat-pairs" (leftNN.jpg + rightNN.jpg in one
  // folder), "side-by-side" (frames/), "side-by-side-video", "two-videos", "euroc" (mav0/cam0 +
  // mav0/cam1), "ros1-bag", "ros2-bag".
  const std::string& layout() const { return layout_; }
  // Calibration source: "calibration.yaml", "opencv-stereo-calib", "zed-conf", "euroc-sensor-yaml",
  // "kalibr-camchain", "camera-info" (a ROS bag's CameraInfo topics).
  const std::string& calibration_format() const { return calibration_format_; }
  const StereoCalibration& calibration() const { return calibration_; }
  const std::vector<std::string>& warnings() const { return warnings_; }

  size_t size() const { return frame_names_.size(); }
  const std::string& frame_name(size_t i) const { return frame_names_.at(i); }
  // When frame i was taken, ns since the Unix epoch: the left image's header stamp in ROS bags,
  // -1 when the layout records no time.
  int64_t stamp_ns(size_t i) const {
    return frame_stamps_ns_.empty() ? -1 : frame_stamps_ns_.at(i);
  }
  // The left camera's frame name as the recording gives it (a ROS bag's header.frame_id of the
  // first left image), "" when the layout names none.
  const std::string& camera_frame_id() const { return camera_frame_id_; }
  // Paths of a frame's images relative to the capture root, as COLMAP exports name them
  // ("left/000012.png"); for side-by-side sources a synthetic name of the same shape.
  virtual std::string LeftImageName(size_t i) const = 0;
  virtual std::string RightImageName(size_t i) const = 0;

  // The masks folder in use: `masks/` in the capture folder when it exists, or the folder given
  // with CaptureOptions::masks (joined to path() when relative); "" when there is none.
  const std::string& masks_dir() const { return masks_dir_; }
  // Whether any image of any frame has a mask.
  bool has_masks() const { return has_masks_; }

  // Reads frame i with its masks (the same lookup for every layout). Throws Error naming the
  // file/frame when an image or mask cannot be read or has the wrong size. Safe to call from
  // several threads.
  StereoFrame Read(size_t i) const;

 protected:
  // The layout's part of Read(): frame i's name and images, checked against the calibration.
  virtual StereoFrame ReadImages(size_t i) const = 0;

  std::string path_;
  std::string format_;
  std::string layout_;
  std::string calibration_format_;
  StereoCalibration calibration_;
  std::vector<std::string> frame_names_;
  std::vector<std::string> warnings_;
  std::vector<int64_t> frame_stamps_ns_;  // Per frame, or empty (no stamps).
  std::string camera_frame_id_;

 private:
  // Resolves the masks folder and each image's mask file; called by Open() once the layout is
  // known. Adds the incomplete-masks warning; throws Error for a CaptureOptions::masks folder that
  // does not exist or a bad first mask.
  void FindMasks(const CaptureOptions& options);

  std::string masks_dir_;
  bool has_masks_ = false;
  // Per frame, the mask file of each image ("" = none). Empty when there is no masks folder.
  std::vector<std::string> left_mask_files_, right_mask_files_;
};

// Calibration readers, usable on their own (tests, `aerograsp calib`). All throw Error naming the
// file and the field. All return calibrations in the conventions of io/calibration.h (T in metres,
// x_right = R * x_left + T) and validated (StereoCalibration::Validate), except where noted.

// aerograsp's calibration.yaml, exactly what WriteCalibrationYaml writes; an optional `T_unit`
// (m, cm, mm; default m) scales T. R may also be a Rodrigues vector.
StereoCalibration ReadCalibrationYaml(const std::string& path);
// OpenCV's stereo_calib sample output: intrinsics.yml (M1 D1 M2 D2) + extrinsics.yml (R T ...).
// T is multiplied by `calib_unit` (metres per unit). The files do not hold the image size: when
// neither has image_width/image_height the sizes are left 0 and the result is not validated
// (Capture::Open takes the size from the images, then validates).
StereoCalibration ReadOpenCvStereoCalib(const std::string& intrinsics_path,
                                        const std::string& extrinsics_path, double calib_unit);
// ZED factory calibration (SN*.conf, INI). Picks the [LEFT_CAM_*]/[RIGHT_CAM_*] sections matching
// the image size of ONE camera (2K 2208x1242, FHD 1920x1080, HD 1280x720, VGA 672x376).
// [STEREO]: Baseline, TY(_res), TZ(_res) in mm give the right camera's centre in the left camera
// frame; the rotation right_from_left is the Rodrigues vector (RX_res, CV_res or RY_res, RZ_res).
StereoCalibration ReadZedConf(const std::string& path, int image_width, int image_height);
// EuRoC/ASL sensor.yaml of cam0 (left) and cam1 (right): T_BS is body_from_sensor, intrinsics
// [fu fv cu cv], resolution [w h], radial-tangential distortion_coefficients [k1 k2 p1 p2].
// right_from_left = inverse(T_BS_cam1) * T_BS_cam0.
StereoCalibration ReadEurocSensors(const std::string& cam0_sensor_yaml,
                                   const std::string& cam1_sensor_yaml);
// Kalibr camchain: cam0 = left, cam1 = right, cam1.T_cn_cnm1 = cam1_from_cam0 = right_from_left.
// Pinhole cameras with radtan or equidistant distortion. Equidistant (fisheye) distortion is
// converted to OpenCV's rational model (see RationalFromEquidistant) so that every later stage
// uses one distortion model; a line per converted camera, with the fit's largest pixel
// difference, is appended to `notes` when given.
StereoCalibration ReadKalibrCamchain(const std::string& path,
                                     std::vector<std::string>* notes = nullptr);

// Least-squares fit of OpenCV's rational distortion (k1 k2 p1 p2 k3 k4 k5 k6, p = 0) to the
// equidistant model theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)
// over the radii the image covers (up to its farthest corner, +5%). `max_error_px` (optional)
// receives the largest difference of the two models there, in pixels.
std::vector<double> RationalFromEquidistant(const CameraIntrinsics& camera,
                                            const std::array<double, 4>& k,
                                            double* max_error_px = nullptr);

}  // namespace aerograsp
