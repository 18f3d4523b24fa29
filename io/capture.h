// Stereo captures: a folder of stereo frames plus its calibration, in any supported layout.
//
// `Capture::Open(path)` detects the layout:
//   folders     left/ + right/ paired by file name, with calibration.yaml (aerograsp/OpenCV
//               FileStorage: image_width image_height M1 D1 M2 D2 R T, T in metres) or with
//               intrinsics.yml + extrinsics.yml from OpenCV's stereo_calib sample (T in the
//               chessboard's unit, scaled by CaptureOptions::calib_unit).
//   zed         a ZED factory calibration SN*.conf with left/ + right/ or side-by-side frames/.
//   side-by-side  frames/ with images twice as wide as one camera (left half = left camera),
//               or a side-by-side video (*.mp4, *.avi) read through OpenCV.
//   euroc       the EuRoC/ASL layout mav0/cam0, mav0/cam1 (sensor.yaml with T_BS, pairing by
//               timestamp), or a Kalibr camchain (camchain*.yaml) next to it.
// Frames are named by the left image's file name (e.g. "000012.png"). Every problem — unpaired or
// missing images, a size the calibration does not describe, unreadable files, malformed or
// incomplete calibration — throws Error naming the file and what is wrong.
#pragma once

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

  bool Check(std::string* error) const;
  void Register(OptionRegistry* registry);
};

struct StereoFrame {
  std::string name;  // Frame name, e.g. "000012.png".
  cv::Mat left;      // As stored: CV_8UC1 or CV_8UC3 (BGR).
  cv::Mat right;
};

class Capture {
 public:
  virtual ~Capture() = default;

  // Opens and checks a capture folder (or a side-by-side video file). Throws Error.
  static std::unique_ptr<Capture> Open(const std::string& path,
                                       const CaptureOptions& options = CaptureOptions());

  const std::string& path() const { return path_; }
  const std::string& format() const { return format_; }  // "folders", "opencv-stereo-calib", ...
  const StereoCalibration& calibration() const { return calibration_; }
  const std::vector<std::string>& warnings() const { return warnings_; }

  size_t size() const { return frame_names_.size(); }
  const std::string& frame_name(size_t i) const { return frame_names_.at(i); }
  // Paths of a frame's images relative to the capture root, as COLMAP exports name them
  // ("left/000012.png"); for side-by-side sources a synthetic name of the same shape.
  virtual std::string LeftImageName(size_t i) const = 0;
  virtual std::string RightImageName(size_t i) const = 0;

  // Reads frame i. Throws Error naming the file/frame when it cannot be read or has the wrong size.
  virtual StereoFrame Read(size_t i) const = 0;

 protected:
  std::string path_;
  std::string format_;
  StereoCalibration calibration_;
  std::vector<std::string> frame_names_;
  std::vector<std::string> warnings_;
};

// Calibration readers, usable on their own (tests, `aerograsp calib`). All throw Error.
StereoCalibration ReadCalibrationYaml(const std::string& path);
StereoCalibration ReadOpenCvStereoCalib(const std::string& intrinsics_path,
                                        const std::string& extrinsics_path, double calib_unit);
// Picks the [LEFT_CAM_*]/[RIGHT_CAM_*] section matching the image size (2K, FHD, HD, VGA).
StereoCalibration ReadZedConf(const std::string& path, int image_width, int image_height);
StereoCalibration ReadEurocSensors(const std::string& cam0_sensor_yaml,
                                   const std::string& cam1_sensor_yaml);
StereoCalibration ReadKalibrCamchain(const std::string& path);

}  // namespace aerograsp
