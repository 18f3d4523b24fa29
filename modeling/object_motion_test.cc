// The rigid motion of what moved between two frames of a still rig, and the scene analysis' rule
// for an object moved in view (modeling/object_motion.h, modeling/scene_motion.h).
#include "modeling/object_motion.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "modeling/scene_motion.h"

namespace aerograsp {
namespace {

constexpr double kF = 500, kCx = 320, kCy = 240, kBaseline = 0.06;

// Stable stereo features at `points` (rectified left camera frame), with `descriptors`.
StereoFeatures Observe(const std::vector<Eigen::Vector3d>& points, const cv::Mat& descriptors) {
  StereoFeatures s;
  for (const Eigen::Vector3d& p : points) {
    const float x = static_cast<float>(kF * p.x() / p.z() + kCx);
    const float y = static_cast<float>(kF * p.y() / p.z() + kCy);
    const float d = static_cast<float>(kF * kBaseline / p.z());
    s.left_px.emplace_back(x, y);
    s.right_px.emplace_back(x - d, y);
    s.size.push_back(7);
    s.point_in_cam.push_back(p);
  }
  s.descriptors = descriptors.clone();
  s.right_descriptors = descriptors.clone();
  return s;
}

cv::Mat RandomDescriptors(int rows, uint64_t seed) {
  cv::Mat d(rows, 32, CV_8U);
  cv::RNG rng(seed);
  rng.fill(d, cv::RNG::UNIFORM, 0, 256);
  return d;
}

// An object of 60 points about 0.5 m ahead and a room of 40 points 1.5 m away.
void Scene(std::vector<Eigen::Vector3d>* object, std::vector<Eigen::Vector3d>* room) {
  cv::RNG rng(5);
  for (int k = 0; k < 60; ++k) {
    object->emplace_back(rng.uniform(-0.08, 0.08), rng.uniform(-0.05, 0.05),
                         0.5 + rng.uniform(-0.04, 0.04));
  }
  for (int k = 0; k < 40; ++k)
    room->emplace_back(rng.uniform(-0.8, 0.8), rng.uniform(-0.5, 0.5), 1.5);
}

Rigid3 Turn(double deg, const Eigen::Vector3d& shift) {
  // About a vertical axis through the object's centre, then shifted.
  const Eigen::Vector3d centre(0, 0, 0.5);
  Rigid3 T = Rigid3::Identity();
  T.linear() = Eigen::AngleAxisd(deg * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix();
  T.translation() = centre - T.linear() * centre + shift;
  return T;
}

TEST(ObjectMotion, FindsTheRigidMotionOfWhatMovedAndLeavesTheStillRoom) {
  std::vector<Eigen::Vector3d> object, room;
  Scene(&object, &room);
  const Rigid3 moved = Turn(12, Eigen::Vector3d(0.02, -0.01, 0.005));
  std::vector<Eigen::Vector3d> before = object, after;
  for (const auto& p : object) after.push_back(moved * p);
  before.insert(before.end(), room.begin(), room.end());
  after.insert(after.end(), room.begin(), room.end());
  const cv::Mat desc = RandomDescriptors(100, 1);
  const StereoFeatures a = Observe(before, desc), b = Observe(after, desc);

  const ObjectMotion m = FindObjectMotion(a, b, cv::NORM_HAMMING, ObjectMotionOptions());
  EXPECT_EQ(m.matches, 100);
  EXPECT_EQ(m.still, 40);
  EXPECT_EQ(m.displaced, 60);
  EXPECT_EQ(m.inliers.size(), 60u);
  EXPECT_NEAR(m.turn_deg, 12, 1e-6);
  EXPECT_LT((m.b_from_a.translation() - moved.translation()).norm(), 1e-9);
  EXPECT_GT(m.median_shift_px, 10);

  // Turning more than allowed: a small turn explains only the points near the axis.
  ObjectMotionOptions small_turns;
  small_turns.max_turn_deg = 5;
  const ObjectMotion limited = FindObjectMotion(a, b, cv::NORM_HAMMING, small_turns);
  EXPECT_LE(limited.turn_deg, 5);
  EXPECT_LT(limited.inliers.size(), 30u) << limited.inliers.size();
  // Nothing moved: every match is still.
  const ObjectMotion none = FindObjectMotion(a, a, cv::NORM_HAMMING, ObjectMotionOptions());
  EXPECT_EQ(none.still, 100);
  EXPECT_TRUE(none.inliers.empty());
}

// Twelve frames of an object that moves `step_deg` and 4 mm sideways per frame before a still rig
// whose images keep a band of still texture (the room) on their left; the rest of each image
// changes (the object and its board).
std::vector<FrameFeatures> HeldObject(double step_deg, bool still_band) {
  std::vector<Eigen::Vector3d> object, room;
  Scene(&object, &room);
  const cv::Mat desc = RandomDescriptors(60, 2);
  cv::Mat band(120, 24, CV_8U);
  cv::RNG rng(9);
  rng.fill(band, cv::RNG::UNIFORM, 0, 256);
  std::vector<FrameFeatures> frames(12);
  for (int f = 0; f < 12; ++f) {
    const Rigid3 pose = Turn(step_deg * f, Eigen::Vector3d(0.004 * f, 0, 0));
    std::vector<Eigen::Vector3d> seen;
    for (const auto& p : object) seen.push_back(pose * p);
    frames[static_cast<size_t>(f)].stereo = Observe(seen, desc);
    frames[static_cast<size_t>(f)].colors.assign(seen.size(), {0, 0, 0});
    cv::Mat image(120, 160, CV_8U);
    rng.fill(image, cv::RNG::UNIFORM, 0, 256);
    if (still_band) band.copyTo(image(cv::Rect(0, 0, band.cols, band.rows)));
    frames[static_cast<size_t>(f)].thumbnail = image;
  }
  return frames;
}

TEST(SceneMotion, AnObjectMovedInViewBeforeAStillRigIsAMovingObjectCapture) {
  const SceneReport held =
      AnalyseScene(HeldObject(1, true), cv::NORM_HAMMING, SceneOptions(), 2, nullptr);
  EXPECT_EQ(held.features_static, 0);
  EXPECT_GT(held.static_edge_fraction, 0.05);
  EXPECT_LT(held.static_edge_fraction, 0.3);
  EXPECT_GT(held.in_view_motion_fraction, 0.9);
  EXPECT_EQ(held.scene, SceneMode::kMovingObject);
  // The same motion without anything still in view: a rig moving past a still object.
  const SceneReport passing =
      AnalyseScene(HeldObject(1, false), cv::NORM_HAMMING, SceneOptions(), 2, nullptr);
  EXPECT_LT(passing.static_edge_fraction, 0.01);
  EXPECT_EQ(passing.scene, SceneMode::kStaticObject);
  // Turned 60 degrees between the frames compared: the views go round it (an orbit's).
  const SceneReport turned =
      AnalyseScene(HeldObject(10, true), cv::NORM_HAMMING, SceneOptions(), 2, nullptr);
  EXPECT_EQ(turned.in_view_motion_fraction, 0);
  EXPECT_EQ(turned.scene, SceneMode::kStaticObject);
}

}  // namespace
}  // namespace aerograsp
