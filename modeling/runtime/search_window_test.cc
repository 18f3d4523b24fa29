// The moving search window: a 10 cm cube seen by a 700 px rig in a 1280 x 720 frame.
#include "modeling/runtime/search_window.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

namespace aerograsp {
namespace {

const cv::Rect kFull(0, 0, 1280, 720);
const StereoPinhole kRig{700, 640, 360, 0.12};

std::vector<Eigen::Vector3d> Cube(double half) {
  std::vector<Eigen::Vector3d> corners;
  for (int i = 0; i < 8; ++i) {
    corners.emplace_back(i & 1 ? half : -half, i & 2 ? half : -half, i & 4 ? half : -half);
  }
  return corners;
}

// left_rect_from_object: the cube's centre at (x, y, z), not rotated.
Eigen::Matrix4d At(double x, double y, double z) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.block<3, 1>(0, 3) = Eigen::Vector3d(x, y, z);
  return T;
}

// The projected box of the cube at (x, y, z): x0, y0, x1, y1.
cv::Rect2d Box(double x, double y, double z) {
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  for (const Eigen::Vector3d& c : Cube(0.05)) {
    const Eigen::Vector2d u = kRig.Left(c + Eigen::Vector3d(x, y, z));
    x0 = std::min(x0, u.x()), y0 = std::min(y0, u.y());
    x1 = std::max(x1, u.x()), y1 = std::max(y1, u.y());
  }
  return {x0, y0, x1 - x0, y1 - y0};
}

// The mean of the projected corners (the centre the window's velocity is measured at).
Eigen::Vector2d Centre(double x, double y, double z) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (const Eigen::Vector3d& c : Cube(0.05)) sum += kRig.Left(c + Eigen::Vector3d(x, y, z)) / 8.0;
  return sum;
}

// The window Predict should give for a box moved by `motion` px (options' defaults otherwise).
cv::Rect Expected(const cv::Rect2d& box, const Eigen::Vector2d& motion, const DetectorOptions& o) {
  const double x0 = box.x + motion.x(), y0 = box.y + motion.y();
  const double x1 = x0 + box.width, y1 = y0 + box.height;
  const double margin = o.window_margin_px + o.window_margin_ratio * std::max(x1 - x0, y1 - y0) +
                        o.window_motion_gain * motion.norm();
  const cv::Rect r(cv::Point(static_cast<int>(std::floor(x0 - margin)),
                             static_cast<int>(std::floor(y0 - margin))),
                   cv::Point(static_cast<int>(std::ceil(x1 + margin)),
                             static_cast<int>(std::ceil(y1 + margin))));
  return r & kFull;
}

TEST(SearchWindow, WholeFrameUntilADetection) {
  SearchWindow w(Cube(0.05), kFull, kRig);
  EXPECT_EQ(w.window(), kFull);
  EXPECT_FALSE(w.tracked());
  w.Predict(0, DetectorOptions());
  EXPECT_EQ(w.window(), kFull);
  EXPECT_EQ(w.min_depth_m(), 0);
  EXPECT_EQ(w.max_depth_m(), 0);
}

TEST(SearchWindow, GrowsAroundTheProjectedBoxAndItsDepths) {
  const DetectorOptions o;
  SearchWindow w(Cube(0.05), kFull, kRig);
  w.Update(true, At(0, 0, 1), 0);
  EXPECT_TRUE(w.tracked());
  EXPECT_EQ(w.velocity_px(), Eigen::Vector2d::Zero());
  w.Predict(1, o);
  EXPECT_EQ(w.window(), Expected(Box(0, 0, 1), Eigen::Vector2d::Zero(), o));
  EXPECT_NEAR(w.min_depth_m(), 0.95 / (1 + o.window_depth_ratio), 1e-12);
  EXPECT_NEAR(w.max_depth_m(), 1.05 * (1 + o.window_depth_ratio), 1e-12);
  // No depth band with window_depth_ratio 0.
  DetectorOptions no_band = o;
  no_band.window_depth_ratio = 0;
  w.Predict(1, no_band);
  EXPECT_EQ(w.max_depth_m(), 0);
}

TEST(SearchWindow, MovesWithThePredictedMotionAndWidensWithIt) {
  const DetectorOptions o;
  SearchWindow w(Cube(0.05), kFull, kRig);
  w.Update(true, At(0, 0, 1), 0);
  w.Predict(1, o);
  w.Update(true, At(0.02, 0.01, 1), 1);  // About 14 px right, 7 px down per time unit.
  const Eigen::Vector2d v = Centre(0.02, 0.01, 1) - Centre(0, 0, 1);
  EXPECT_NEAR(v.x(), 14, 0.1);
  EXPECT_NEAR(w.velocity_px().x(), v.x(), 1e-9);
  EXPECT_NEAR(w.velocity_px().y(), v.y(), 1e-9);
  w.Predict(2, o);
  EXPECT_EQ(w.window(), Expected(Box(0.02, 0.01, 1), v, o));
  // A gap of three time units: three times the motion.
  w.Predict(4, o);
  EXPECT_EQ(w.window(), Expected(Box(0.02, 0.01, 1), 3 * v, o));
  // Without the prediction the window stays centred on the box, still widened by the motion.
  DetectorOptions still = o;
  still.predict_motion = false;
  w.Predict(2, still);
  const cv::Rect centred = Expected(Box(0.02, 0.01, 1), Eigen::Vector2d::Zero(), still);
  const int widen = static_cast<int>(std::ceil(still.window_motion_gain * v.norm()));
  EXPECT_NEAR(w.window().width, centred.width + 2 * widen, 2);
  EXPECT_NEAR(w.window().x + w.window().width / 2.0, centred.x + centred.width / 2.0, 1);
}

TEST(SearchWindow, KeepsTheSmallestSideAndStaysInTheFrame) {
  DetectorOptions o;
  o.window_margin_px = 0;
  o.window_margin_ratio = 0;
  SearchWindow w(Cube(0.01), kFull, kRig);  // 2 cm at 2 m: 7 px.
  w.Update(true, At(0, 0, 2), 0);
  w.Predict(1, o);
  EXPECT_GE(w.window().width, o.window_min_px);
  EXPECT_GE(w.window().height, o.window_min_px);
  EXPECT_LE(w.window().width, o.window_min_px + 2);
  // Near the image corner the window is cut to the frame.
  SearchWindow corner(Cube(0.05), kFull, kRig);
  corner.Update(true, At(-0.9, -0.5, 1), 0);
  corner.Predict(1, DetectorOptions());
  EXPECT_EQ(corner.window().x, 0);
  EXPECT_EQ(corner.window().y, 0);
  EXPECT_LT(corner.window().width, 200);
  // Entirely outside the frame: the whole frame.
  SearchWindow outside(Cube(0.05), kFull, kRig);
  outside.Update(true, At(-3, 0, 1), 0);
  outside.Predict(1, DetectorOptions());
  EXPECT_EQ(outside.window(), kFull);
  EXPECT_EQ(outside.max_depth_m(), 0);
}

TEST(SearchWindow, ResetsWhenLostOrReset) {
  const DetectorOptions o;
  SearchWindow w(Cube(0.05), kFull, kRig);
  w.Update(true, At(0, 0, 1), 0);
  w.Update(true, At(0.02, 0, 1), 1);
  w.Update(false, At(0, 0, 1), 2);
  EXPECT_FALSE(w.tracked());
  EXPECT_EQ(w.velocity_px(), Eigen::Vector2d::Zero());
  w.Predict(3, o);
  EXPECT_EQ(w.window(), kFull);
  // The next detection starts without a velocity.
  w.Update(true, At(0.04, 0, 1), 3);
  EXPECT_EQ(w.velocity_px(), Eigen::Vector2d::Zero());
  w.Predict(4, o);
  EXPECT_NE(w.window(), kFull);
  w.Reset();
  EXPECT_EQ(w.window(), kFull);
  EXPECT_FALSE(w.tracked());
  EXPECT_EQ(w.max_depth_m(), 0);
  // A box corner nearer than 2 cm: lost.
  w.Update(true, At(0, 0, 0.06), 5);
  EXPECT_FALSE(w.tracked());
}

TEST(SearchWindow, ObjectWithinDepths) {
  const SearchWindow w(Cube(0.05), kFull, kRig);
  EXPECT_TRUE(w.ObjectWithinDepths(At(0, 0, 1), 0.949, 1.051));
  EXPECT_FALSE(w.ObjectWithinDepths(At(0, 0, 1), 0.951, 1.051));
  EXPECT_FALSE(w.ObjectWithinDepths(At(0, 0, 1), 0.949, 1.049));
}

}  // namespace
}  // namespace aerograsp
