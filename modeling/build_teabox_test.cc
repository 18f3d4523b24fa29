// The real tea-box recording (../shared/data/visp_teabox_stereo: a tea box on a board turned and
// tilted by hand before a still, verged rig; two H.264 videos), read as shipped and built from
// every second frame with the default options. The scene analysis finds it is a moving-object
// capture, the segmentation stands the box on its board and keeps the box alone, and the model is
// found in every frame of the recording at the model's own poses of the same frames.
//
// The box, measured on the rig: 159 x 67 mm on top (its four top corners picked in the rectified
// left images of frames 0 and 40 and put on the model's top plane: 158-160 x 66-68 mm), 80 mm high
// (the model's top plane above its support plane). ViSP's own model of the box is 165 x 68 x 80 mm.
#include <algorithm>
#include <cmath>
#include <map>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "io/capture.h"
#include "io/testing/test_util.h"
#include "modeling/build.h"
#include "modeling/runtime/detector.h"

namespace aerograsp {
namespace {

TEST(BuildTeaBox, ModelOfTheBoxAloneFromEverySecondFrameIsFoundInEveryFrameAtItsOwnPoses) {
  REQUIRE_SHARED_DATA("visp_teabox_stereo");
  const auto capture = Capture::Open((testing_util::SharedData() / "visp_teabox_stereo").string());
  ASSERT_EQ(capture->size(), 121u);
  BuildOptions options;
  options.frame_step = 2;
  options.keyframes.mode = KeyframeMode::kAll;  // Every second frame, as the recording comes.
  const BuildResult r = BuildModel(*capture, options, nullptr);
  // Measured: no static feature (the rectified view shows no room), 6 % of the edges of the whole
  // left images still (the floor), 38 % of the features moved in view (at least 20 % needed).
  EXPECT_EQ(r.summary.scene.scene, SceneMode::kMovingObject);
  EXPECT_TRUE(r.summary.scene.decided_automatically);
  EXPECT_GT(r.summary.scene.in_view_motion_fraction, 0.25);
  EXPECT_EQ(r.model.views.size(), 61u) << "every used frame registered";
  EXPECT_GT(r.model.num_points(), 1000u);
  EXPECT_LT(r.quality.scale_spread_percent, 1.0);
  EXPECT_TRUE(r.quality.problems.empty());

  // Up from the board, whose few points (measured 69) hold the box: the rig looks down on it at
  // about 50 degrees.
  EXPECT_EQ(r.quality.up_source, "support plane");
  EXPECT_GT(r.summary.segmentation.support_plane_points, 30);
  EXPECT_GT(r.quality.elevation_min_deg, 40);
  EXPECT_LT(r.quality.elevation_max_deg, 65);
  // The box alone: points of the board (which reaches 150 mm from the box's centre), of the floor
  // or of a hand would stretch the extent by centimetres. Measured 148.0 x 74.7 x 86.2 mm. The
  // length falls short because the top's last 11 mm at one end is a plain dark band without
  // features; width and height are the box's plus the depth noise of its outermost points (a few
  // tracks seen in only 3-5 frames, 5-8 mm in front of the front face and above the top).
  const Eigen::Vector3d extent = r.quality.extent_m;
  EXPECT_NEAR(extent.x(), 0.159 - 0.011, 0.006) << "length";
  EXPECT_NEAR(extent.y(), 0.067, 0.009) << "width";
  EXPECT_NEAR(extent.z(), 0.080, 0.009) << "height";

  std::map<std::string, Eigen::Matrix4d> own;
  for (const ModelingView& v : r.model.views) own[v.name] = v.left_rect_from_object;
  Detector detector({r.model}, capture->calibration());
  int found = 0;
  std::vector<double> dt_mm, dr_deg;
  for (size_t i = 0; i < capture->size(); ++i) {
    const FrameDetections d = detector.Process(capture->Read(i));
    ASSERT_EQ(d.detections.size(), 1u);
    if (!d.detections[0].found) continue;
    ++found;
    const auto it = own.find(d.frame);
    if (it == own.end()) continue;
    const Eigen::Matrix4d E = it->second.inverse() * d.detections[0].left_rect_from_object;
    dt_mm.push_back(1000 * (d.detections[0].left_rect_from_object.topRightCorner<3, 1>() -
                            it->second.topRightCorner<3, 1>())
                               .norm());
    dr_deg.push_back(Eigen::AngleAxisd(Eigen::Matrix3d(E.topLeftCorner<3, 3>())).angle() * 180 /
                     M_PI);
  }
  EXPECT_EQ(found, 121) << "found in every frame";
  ASSERT_EQ(dt_mm.size(), 61u);
  std::sort(dt_mm.begin(), dt_mm.end());
  std::sort(dr_deg.begin(), dr_deg.end());
  std::printf(
      "tea box: %zu points, extent %.1f x %.1f x %.1f mm, found in %d frames, pose agreement "
      "median %.2f mm / %.2f deg, largest %.2f mm / %.2f deg\n",
      r.model.num_points(), 1000 * extent.x(), 1000 * extent.y(), 1000 * extent.z(), found,
      dt_mm[dt_mm.size() / 2], dr_deg[dr_deg.size() / 2], dt_mm.back(), dr_deg.back());
  EXPECT_LT(dt_mm[dt_mm.size() / 2], 3.0);
  EXPECT_LT(dr_deg[dr_deg.size() / 2], 1.5);
  EXPECT_LT(dt_mm.back(), 10.0);
  EXPECT_LT(dr_deg.back(), 5.0);
}

}  // namespace
}  // namespace aerograsp
