// Segmentation of an object turned before a still rig (modeling/segmentation.h): a box whose top
// holds most points, standing on a weakly textured board that holds a few percent of them, seen
// from the side by cameras looking down at 50 degrees.
#include "modeling/segmentation.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

namespace aerograsp {
namespace {

// Camera looking at `target` from `centre`, level (image x horizontal in the world's x-y plane).
Rigid3 LookAt(const Eigen::Vector3d& centre, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - centre).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d world_R_cam;
  world_R_cam << x, y, z;
  Rigid3 world_from_cam = Rigid3::Identity();
  world_from_cam.linear() = world_R_cam;
  world_from_cam.translation() = centre;
  return world_from_cam.inverse();
}

struct BoxOnBoard {
  std::vector<Eigen::Vector3d> points;
  std::vector<char> on_box;
  std::vector<Rigid3> left_rect_from_world;
};

// A 160 x 68 x 80 mm box (long side along world x) on a board (z = 0) of radius 0.15 m, the
// scene then tilted by 10 degrees about x (the board held tilted); cameras 0.4 m away.
BoxOnBoard MakeScene() {
  BoxOnBoard s;
  cv::RNG rng(4);
  auto add = [&](const Eigen::Vector3d& p, bool box) {
    s.points.push_back(
        p + Eigen::Vector3d(rng.gaussian(0.0005), rng.gaussian(0.0005), rng.gaussian(0.0005)));
    s.on_box.push_back(box);
  };
  for (int k = 0; k < 1200; ++k)
    add({rng.uniform(-0.08, 0.08), rng.uniform(-0.034, 0.034), 0.08}, true);
  for (int k = 0; k < 200; ++k)
    add({rng.uniform(-0.08, 0.08), -0.034, rng.uniform(0.0, 0.08)}, true);
  for (int k = 0; k < 50; ++k) {
    const double r = rng.uniform(0.06, 0.15), a = rng.uniform(0.0, 2 * M_PI);
    add({r * std::cos(a), r * std::sin(a), 0}, false);
  }
  // A stray match far below the board.
  add({0.3, -0.2, -0.25}, false);
  const Eigen::Matrix3d tilt =
      Eigen::AngleAxisd(10 * M_PI / 180, Eigen::Vector3d::UnitX()).toRotationMatrix();
  for (auto& p : s.points) p = tilt * p;
  for (int v = 0; v < 12; ++v) {
    const double azimuth = (-90 + 1.5 * v) * M_PI / 180, elevation = 50 * M_PI / 180;
    const Eigen::Vector3d centre(0.4 * std::cos(elevation) * std::cos(azimuth),
                                 0.4 * std::cos(elevation) * std::sin(azimuth),
                                 0.4 * std::sin(elevation));
    s.left_rect_from_world.push_back(LookAt(centre, Eigen::Vector3d(0, 0, 0.04)));
  }
  return s;
}

TEST(Segmentation, AFewBoardPointsUnderAnObjectTurnedBeforeAStillRigAreItsSupport) {
  const BoxOnBoard s = MakeScene();
  const SegmentationResult r =
      SegmentObject(s.points, s.left_rect_from_world, SegmentOptions(), false);
  ASSERT_TRUE(r.plane_found) << r.up_source;
  EXPECT_EQ(r.up_source, "support plane");
  EXPECT_GE(r.plane_inliers, 45);
  // Up is the board's normal, not the images' up (60 degrees from it).
  const Eigen::Vector3d normal =
      Eigen::AngleAxisd(10 * M_PI / 180, Eigen::Vector3d::UnitX()).toRotationMatrix() *
      Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d up = r.object_from_world.inverse().linear().col(2);
  EXPECT_GT(up.dot(normal), std::cos(1 * M_PI / 180));
  int board_kept = 0, box_kept = 0;
  for (size_t i = 0; i < s.points.size(); ++i) (s.on_box[i] ? box_kept : board_kept) += r.keep[i];
  EXPECT_EQ(board_kept, 0);
  EXPECT_GT(box_kept, 1350);
  // The extent is the box's.
  const Eigen::Vector3d size = r.bbox_max_in_object - r.bbox_min_in_object;
  EXPECT_NEAR(size.x(), 0.160, 0.004);
  EXPECT_NEAR(size.y(), 0.068, 0.004);
  EXPECT_NEAR(size.z(), 0.080, 0.004);
}

TEST(Segmentation, ObjectExtentIgnoresLonePoints) {
  std::vector<Eigen::Vector3f> pts;
  for (int k = 0; k <= 100; ++k) pts.emplace_back(0.001f * k, 0.0f, 0.05f);
  pts.emplace_back(0.05f, 0.0f, 0.2f);  // 150 mm above the others.
  Eigen::Vector3d lo, hi;
  ObjectExtent(pts, SegmentOptions(), &lo, &hi);
  EXPECT_NEAR(hi.x() - lo.x(), 0.1, 1e-6);
  EXPECT_NEAR(hi.z(), 0.05, 1e-6);
  EXPECT_EQ(lo.z(), 0.0) << "the base is at z = 0";
  SegmentOptions none;
  none.mode = SegmentMode::kNone;
  ObjectExtent(pts, none, &lo, &hi);
  EXPECT_NEAR(hi.z(), 0.2, 1e-6) << "outside the auto mode every point counts";
}

}  // namespace
}  // namespace aerograsp
