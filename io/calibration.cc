#include "io/calibration.h"

#include <cmath>
#include <sstream>

#include <opencv2/core/persistence.hpp>

#include "io/error.h"
#include "io/options.h"

namespace aerograsp {
namespace {

void ValidateCamera(const CameraIntrinsics& c, const std::string& which, const std::string& src) {
  const std::string where = src + ": " + which + " camera: ";
  if (c.width <= 0 || c.height <= 0) {
    throw Error(where + "image size " + std::to_string(c.width) + "x" + std::to_string(c.height) +
                " is not positive");
  }
  if (!(std::isfinite(c.fx) && std::isfinite(c.fy) && c.fx > 0 && c.fy > 0)) {
    std::ostringstream s;
    s << where << "focal length (fx=" << c.fx << ", fy=" << c.fy << ") must be positive";
    throw Error(s.str());
  }
  if (!(std::isfinite(c.cx) && std::isfinite(c.cy)))
    throw Error(where + "principal point is not finite");
  for (double d : c.distortion) {
    if (!std::isfinite(d)) throw Error(where + "distortion coefficient is not finite");
  }
}

}  // namespace

cv::Mat CameraIntrinsics::DistortionMat() const {
  const int n = std::max<int>(4, static_cast<int>(distortion.size()));
  cv::Mat d = cv::Mat::zeros(1, n, CV_64F);
  for (size_t i = 0; i < distortion.size(); ++i)
    d.at<double>(0, static_cast<int>(i)) = distortion[i];
  return d;
}

void StereoCalibration::Validate() const {
  ValidateCamera(left, "left", source);
  ValidateCamera(right, "right", source);
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(right_from_left_t[i])) throw Error(source + ": T is not finite");
  }
  if (BaselineM() < 1e-6) throw Error(source + ": baseline is zero (T = 0): not a stereo rig");
  const cv::Matx33d should_be_eye = right_from_left_R * right_from_left_R.t();
  if (cv::norm(should_be_eye - cv::Matx33d::eye()) > 1e-3 ||
      std::abs(cv::determinant(right_from_left_R) - 1.0) > 1e-3) {
    throw Error(source + ": R is not a rotation matrix");
  }
}

void WriteCalibrationYaml(const StereoCalibration& c, const std::string& path) {
  cv::FileStorage fs(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  fs << "image_width" << c.left.width;
  fs << "image_height" << c.left.height;
  fs << "M1" << cv::Mat(c.left.K());
  fs << "D1" << c.left.DistortionMat();
  fs << "M2" << cv::Mat(c.right.K());
  fs << "D2" << c.right.DistortionMat();
  fs << "R" << cv::Mat(c.right_from_left_R);
  fs << "T" << cv::Mat(c.right_from_left_t);
  fs << "T_unit"
     << "m";
  const std::string text = fs.releaseAndGetString();
  WriteFileAtomic(path, text);
}

}  // namespace aerograsp
