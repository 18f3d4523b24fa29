#include "io/rectify.h"

#include <cstdlib>
#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include "io/capture.h"
#include "io/error.h"
#include "io/testing/test_util.h"

namespace aerograsp {
namespace {

namespace fs = std::filesystem;
using testing_util::ExpectError;
using testing_util::SharedData;
using testing_util::TempDir;

StereoCalibration Rig() {
  StereoCalibration c;
  c.left = {640, 480, 500, 502, 322, 236, {-0.2, 0.05, 0.001, -0.001, 0}};
  c.right = {640, 480, 505, 503, 315, 245, {-0.18, 0.04, 0, 0.0005, 0}};
  cv::Rodrigues(cv::Vec3d(0.01, -0.03, 0.02), c.right_from_left_R);
  c.right_from_left_t = {-0.12, 0.004, 0.002};
  c.source = "rig";
  return c;
}

// Projects a point given in the left camera with the original (distorted) cameras, then maps the
// pixels through the rectification: rows must agree and the disparity must give the depth back.
TEST(RectifiedStereo, RowsCorrespondAndDisparityGivesDepth) {
  const StereoCalibration c = Rig();
  const RectifiedStereo r = RectifiedStereo::Compute(c);
  EXPECT_EQ(r.width, 640);
  EXPECT_EQ(r.height, 480);
  EXPECT_NEAR(r.baseline_m, c.BaselineM(), 1e-9);
  EXPECT_GT(r.f, 300);
  const cv::Matx33d R1 = r.left_rect_from_left_R;
  EXPECT_NEAR(cv::determinant(R1), 1.0, 1e-9);
  for (const cv::Vec3d& p :
       {cv::Vec3d(0.1, -0.05, 1.0), cv::Vec3d(-0.3, 0.2, 2.5), cv::Vec3d(0, 0, 0.6)}) {
    std::vector<cv::Point3d> in_left = {cv::Point3d(p)};
    std::vector<cv::Point2d> px_l, px_r, rect_l, rect_r;
    cv::projectPoints(in_left, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cv::Mat(c.left.K()),
                      c.left.DistortionMat(), px_l);
    cv::Vec3d rvec;
    cv::Rodrigues(c.right_from_left_R, rvec);
    cv::projectPoints(in_left, rvec, c.right_from_left_t, cv::Mat(c.right.K()),
                      c.right.DistortionMat(), px_r);
    cv::undistortPoints(px_l, rect_l, cv::Mat(c.left.K()), c.left.DistortionMat(), cv::Mat(R1),
                        cv::Mat(r.K()));
    cv::undistortPoints(px_r, rect_r, cv::Mat(c.right.K()), c.right.DistortionMat(),
                        cv::Mat(r.right_rect_from_right_R), cv::Mat(r.K()));
    EXPECT_NEAR(rect_l[0].y, rect_r[0].y, 1e-3);
    const cv::Vec3d in_rect = R1 * p;
    EXPECT_NEAR(rect_l[0].x - rect_r[0].x, r.f * r.baseline_m / in_rect[2], 1e-3);
    // LeftFromLeftRect takes rectified-left coordinates back to the calibration's left camera.
    const cv::Matx44d T = r.LeftFromLeftRect();
    const cv::Vec4d back = T * cv::Vec4d(in_rect[0], in_rect[1], in_rect[2], 1);
    EXPECT_NEAR(cv::norm(cv::Vec3d(back[0], back[1], back[2]) - p), 0, 1e-12);
  }
  cv::Mat small(100, 100, CV_8UC1, cv::Scalar(0)), out;
  EXPECT_THROW(r.RectifyLeft(small, &out), Error);
  StereoCalibration vertical = c;
  vertical.right_from_left_t = {0, -0.1, 0};
  EXPECT_THROW(RectifiedStereo::Compute(vertical), Error);
}

// Real pairs: matched features land on the same row after rectification, and not before.
void ExpectRowsAligned(const Capture& capture, size_t pairs, double max_raw_median_px) {
  const RectifiedStereo rect = RectifiedStereo::Compute(capture.calibration());
  RectificationCheckOptions options;
  options.num_pairs = static_cast<int>(pairs);
  const RectificationCheck check = CheckRectification(capture, rect, options);
  EXPECT_EQ(check.num_pairs, pairs);
  EXPECT_GT(check.num_matches, 100u);
  EXPECT_LT(check.median_abs_dy_px, 0.5) << capture.path();
  // Without rectification the same measure is far off: the check can fail.
  std::vector<double> raw;
  const StereoFrame f = capture.Read(0);
  RectificationCheckOptions wide = options;
  wide.max_abs_dy_px = 100;
  MeasureRowDifferences(f.left, f.right, wide, &raw);
  ASSERT_GT(raw.size(), 50u);
  std::nth_element(raw.begin(), raw.begin() + raw.size() / 2, raw.end());
  EXPECT_GT(raw[raw.size() / 2], max_raw_median_px) << "raw images already aligned?";
  std::printf("%s: rectified median |dy| %.3f px (p90 %.3f) over %zu matches; raw %.2f px\n",
              capture.format().c_str(), check.median_abs_dy_px, check.p90_abs_dy_px,
              check.num_matches, raw[raw.size() / 2]);
}

TEST(RectifiedStereo, AlignsRowsOfTheRealEurocPairs) {
  REQUIRE_SHARED_DATA("euroc_v1_01_micro");
  const auto capture = Capture::Open((SharedData() / "euroc_v1_01_micro").string());
  ExpectRowsAligned(*capture, 2, 2.0);
}

TEST(RectifiedStereo, AlignsRowsOfTheRealEurocPairsWithTheKalibrCalibration) {
  REQUIRE_SHARED_DATA("euroc_v1_01_micro");
  REQUIRE_SHARED_DATA("calibration/kalibr_camchain");
  // The Kalibr camchain's equidistant model, converted, must rectify the real images as well.
  const fs::path dir =
      fs::temp_directory_path() / ("aerograsp_rectify_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  fs::create_directory_symlink(fs::absolute(SharedData() / "euroc_v1_01_micro/mav0"), dir / "mav0");
  fs::copy_file(SharedData() / "calibration/kalibr_camchain/euroc_camchain.yaml",
                dir / "camchain.yaml");
  {
    const auto capture = Capture::Open(dir.string());
    ASSERT_EQ(capture->calibration_format(), "kalibr-camchain");
    ExpectRowsAligned(*capture, 2, 2.0);
  }
  fs::remove_all(dir);
}

TEST(RectifiedStereo, AlignsRowsOfTheRealChessboardPairs) {
  REQUIRE_SHARED_DATA("stereo_chessboard");
  const auto capture = Capture::Open((SharedData() / "stereo_chessboard").string());
  ExpectRowsAligned(*capture, 2, 2.0);
}

// A band of rows rectified alone is pixel for pixel the whole remap's band; the rest is black,
// and bands added later fill in what a whole remap gives.
TEST(RectifiedStereo, RowBandsAreThoseOfTheWholeRemap) {
  const RectifiedStereo r = RectifiedStereo::Compute(Rig());
  cv::Mat image(480, 640, CV_8UC1);
  cv::randu(image, 0, 256);
  cv::Mat whole_left, whole_right;
  r.Rectify(image, image, &whole_left, &whole_right);
  for (int camera : {0, 1}) {
    const cv::Mat& whole = camera == 0 ? whole_left : whole_right;
    cv::Mat band;
    r.RectifyRows(camera, image, 100, 230, &band);
    ASSERT_EQ(band.size(), whole.size());
    EXPECT_EQ(cv::norm(band.rowRange(100, 230), whole.rowRange(100, 230), cv::NORM_INF), 0);
    EXPECT_EQ(cv::countNonZero(band.rowRange(0, 100)), 0);
    EXPECT_EQ(cv::countNonZero(band.rowRange(230, 480)), 0);
    r.RectifyRows(camera, image, -20, 100, &band);
    r.RectifyRows(camera, image, 230, 999, &band);
    EXPECT_EQ(cv::norm(band, whole, cv::NORM_INF), 0) << camera;
  }
  cv::Mat small(240, 320, CV_8UC1, cv::Scalar(0)), out;
  ExpectError([&] { r.RectifyRows(0, small, 0, 10, &out); }, {"320x240", "640x480"});
}

}  // namespace
}  // namespace aerograsp
