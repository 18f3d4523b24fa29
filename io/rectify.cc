#include "io/rectify.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "io/capture.h"
#include "io/error.h"
#include "io/image_file.h"
#include "io/numeric.h"
#include "io/options.h"
#include "io/progress.h"

namespace aerograsp {
namespace {

void Remap(const cv::Mat& image, const cv::Mat& map1, const cv::Mat& map2, int width, int height,
           const char* which, cv::Mat* rectified) {
  if (image.cols != width || image.rows != height) {
    throw Error(std::string("rectify ") + which + ": image is " + std::to_string(image.cols) + "x" +
                std::to_string(image.rows) + " but the rectification is for " +
                std::to_string(width) + "x" + std::to_string(height));
  }
  cv::remap(image, *rectified, map1, map2, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

}  // namespace

RectifiedStereo RectifiedStereo::Compute(const StereoCalibration& calibration, double alpha) {
  calibration.Validate();
  if (calibration.left.width != calibration.right.width ||
      calibration.left.height != calibration.right.height) {
    throw Error(calibration.source + ": left and right image sizes differ; cannot rectify");
  }
  const cv::Size size(calibration.left.width, calibration.left.height);
  cv::Mat R1, R2, P1, P2, Q;
  cv::stereoRectify(cv::Mat(calibration.left.K()), calibration.left.DistortionMat(),
                    cv::Mat(calibration.right.K()), calibration.right.DistortionMat(), size,
                    cv::Mat(calibration.right_from_left_R), cv::Mat(calibration.right_from_left_t),
                    R1, R2, P1, P2, Q, cv::CALIB_ZERO_DISPARITY, alpha, size);
  if (std::abs(P2.at<double>(1, 3)) > std::abs(P2.at<double>(0, 3))) {
    throw Error(calibration.source +
                ": the cameras are stacked vertically; aerograsp needs a horizontal stereo rig");
  }
  RectifiedStereo r;
  r.width = size.width;
  r.height = size.height;
  r.f = P1.at<double>(0, 0);
  r.cx = P1.at<double>(0, 2);
  r.cy = P1.at<double>(1, 2);
  r.baseline_m = std::abs(P2.at<double>(0, 3)) / P2.at<double>(0, 0);
  r.left_rect_from_left_R = cv::Matx33d(R1);
  r.right_rect_from_right_R = cv::Matx33d(R2);
  if (!(r.f > 0) || !std::isfinite(r.cx) || !std::isfinite(r.cy)) {
    throw Error(calibration.source + ": rectification failed (f=" + std::to_string(r.f) + ")");
  }
  cv::initUndistortRectifyMap(cv::Mat(calibration.left.K()), calibration.left.DistortionMat(), R1,
                              P1, size, CV_16SC2, r.map_left_x, r.map_left_y);
  cv::initUndistortRectifyMap(cv::Mat(calibration.right.K()), calibration.right.DistortionMat(), R2,
                              P2, size, CV_16SC2, r.map_right_x, r.map_right_y);
  return r;
}

cv::Matx44d RectifiedStereo::LeftFromLeftRect() const {
  const cv::Matx33d R = left_rect_from_left_R.t();
  return {R(0, 0), R(0, 1), R(0, 2), 0, R(1, 0), R(1, 1), R(1, 2), 0,
          R(2, 0), R(2, 1), R(2, 2), 0, 0,       0,       0,       1};
}

void RectifiedStereo::RectifyLeft(const cv::Mat& image, cv::Mat* rectified) const {
  Remap(image, map_left_x, map_left_y, width, height, "left", rectified);
}

void RectifiedStereo::RectifyRight(const cv::Mat& image, cv::Mat* rectified) const {
  Remap(image, map_right_x, map_right_y, width, height, "right", rectified);
}

void RectifiedStereo::RectifyRows(int camera, const cv::Mat& image, int y0, int y1,
                                  cv::Mat* rectified) const {
  if (image.cols != width || image.rows != height) {
    throw Error(std::string("rectify ") + (camera == 0 ? "left" : "right") + ": image is " +
                std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                " but the rectification is for " + std::to_string(width) + "x" +
                std::to_string(height));
  }
  if (rectified->rows != height || rectified->cols != width || rectified->type() != image.type()) {
    *rectified = cv::Mat::zeros(height, width, image.type());
  }
  y0 = std::max(0, y0);
  y1 = std::min(height, y1);
  if (y1 <= y0) return;
  const cv::Mat& mx = camera == 0 ? map_left_x : map_right_x;
  const cv::Mat& my = camera == 0 ? map_left_y : map_right_y;
  cv::Mat band = rectified->rowRange(y0, y1);
  cv::remap(image, band, mx.rowRange(y0, y1), my.rowRange(y0, y1), cv::INTER_LINEAR,
            cv::BORDER_CONSTANT);
}

bool RectificationCheckOptions::Check(std::string* error) const {
  return CheckRegistered(*this, error);
}

void RectificationCheckOptions::Register(OptionRegistry* r) {
  r->Add("rectification_check.num_pairs", &num_pairs, "Frames used to check rectification").Min(1);
  r->Add("rectification_check.max_features", &max_features, "SIFT features per image").Min(10);
  r->Add("rectification_check.ratio", &ratio, "Lowe ratio for a match").Range(0.01, 1);
  r->Add("rectification_check.max_abs_dy_px", &max_abs_dy_px,
         "Matches with a larger row difference are mismatches, px")
      .Min(0.01);
}

void MeasureRowDifferences(const cv::Mat& left_rect, const cv::Mat& right_rect,
                           const RectificationCheckOptions& options, std::vector<double>* abs_dy) {
  cv::Ptr<cv::SIFT> sift = cv::SIFT::create(options.max_features);
  std::vector<cv::KeyPoint> kl, kr;
  cv::Mat dl, dr;
  sift->detectAndCompute(Gray(left_rect), cv::noArray(), kl, dl);
  sift->detectAndCompute(Gray(right_rect), cv::noArray(), kr, dr);
  if (kl.size() < 2 || kr.size() < 2) return;
  cv::BFMatcher matcher(cv::NORM_L2);
  std::vector<std::vector<cv::DMatch>> lr, rl;
  matcher.knnMatch(dl, dr, lr, 2);
  matcher.knnMatch(dr, dl, rl, 2);
  for (const auto& m : lr) {
    if (m.size() < 2 || m[0].distance > options.ratio * m[1].distance) continue;
    const auto& back = rl[static_cast<size_t>(m[0].trainIdx)];
    if (back.empty() || back[0].trainIdx != m[0].queryIdx) continue;
    const double dy = std::abs(kl[static_cast<size_t>(m[0].queryIdx)].pt.y -
                               kr[static_cast<size_t>(m[0].trainIdx)].pt.y);
    if (dy <= options.max_abs_dy_px) abs_dy->push_back(dy);
  }
}

RectificationCheck CheckRectification(const Capture& capture, const RectifiedStereo& rectified,
                                      const RectificationCheckOptions& options,
                                      Progress* progress) {
  std::string error;
  if (!options.Check(&error)) throw Error(error);
  const size_t n = std::min(capture.size(), static_cast<size_t>(options.num_pairs));
  BeginStage(progress, "rectification check", n);
  std::vector<double> abs_dy;
  for (size_t i = 0; i < n; ++i) {
    CheckCancelled(progress);
    const StereoFrame frame = capture.Read(i);
    cv::Mat left_rect, right_rect;
    rectified.Rectify(frame.left, frame.right, &left_rect, &right_rect);
    MeasureRowDifferences(left_rect, right_rect, options, &abs_dy);
    Advance(progress, i + 1);
  }
  RectificationCheck check;
  check.num_pairs = n;
  check.num_matches = abs_dy.size();
  check.median_abs_dy_px = Percentile(abs_dy, 50, kNaN);
  check.p90_abs_dy_px = Percentile(abs_dy, 90, kNaN);
  return check;
}

}  // namespace aerograsp
