// The quality report and the scene analysis on hand-made inputs with known answers.
#include "modeling/quality.h"

#include <cmath>

#include <gtest/gtest.h>

#include "modeling/scene_motion.h"

namespace aerograsp {
namespace {

// A model whose views look at the origin from `n` directions at one elevation, over `span_deg` of
// azimuth, each observing point 0 (and point v + 1).
Model ViewsAround(int n, double span_deg, double elevation_deg) {
  Model m;
  m.bbox_min_in_object = Eigen::Vector3d(-0.05, -0.05, -0.05);
  m.bbox_max_in_object = Eigen::Vector3d(0.05, 0.05, 0.05);
  m.points_in_object.assign(static_cast<size_t>(n + 1), Eigen::Vector3f::Zero());
  for (int k = 0; k < n; ++k) {
    const double az = (n > 1 ? span_deg * k / (n - 1) : 0.0) * M_PI / 180,
                 el = elevation_deg * M_PI / 180;
    const Eigen::Vector3d centre = 0.5 * Eigen::Vector3d(std::cos(el) * std::cos(az),
                                                         std::cos(el) * std::sin(az), std::sin(el));
    const Eigen::Vector3d z = -centre.normalized();
    const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
    Eigen::Matrix3d object_R_cam;
    object_R_cam << x, z.cross(x), z;
    ModelingView v;
    v.left_rect_from_object.topLeftCorner<3, 3>() = object_R_cam.transpose();
    v.left_rect_from_object.topRightCorner<3, 1>() = -object_R_cam.transpose() * centre;
    m.views.push_back(v);
    m.observations.push_back({0, static_cast<uint32_t>(k), 0, 0.f, 0.f});
    m.observations.push_back({static_cast<uint32_t>(k + 1), static_cast<uint32_t>(k), 0, 0.f, 0.f});
  }
  return m;
}

TEST(Quality, AFullOrbitCoversEveryAzimuthCellOfItsElevationBand) {
  const BuildQuality q =
      AssessModel(ViewsAround(48, 352.5, 35), 0.7, {1.0, 1.001, 0.999}, "support plane", {});
  EXPECT_NEAR(q.azimuth_span_deg, 352.5, 0.1);
  EXPECT_NEAR(q.elevation_min_deg, 35, 1e-6);
  EXPECT_NEAR(q.view_spread_deg, 55, 0.5);  // 90 - 35 deg from the mean (straight up).
  // Elevation band 30-60 deg: (sin 60 - sin 30) / 2 of the sphere.
  EXPECT_NEAR(q.sphere_fraction, (std::sin(M_PI / 3) - 0.5) / 2, 1e-9);
  int cells = 0;
  for (int v : q.views_per_cell) cells += v > 0;
  EXPECT_EQ(cells, BuildQuality::kAzimuthBins);
  // Point 0 is seen from every cell, each other point from one: 4 + 1 per cell.
  EXPECT_EQ(q.points_per_cell[4 * BuildQuality::kAzimuthBins + 0], 5);
  EXPECT_NEAR(q.scale_spread_percent, 148.26 * 0.001, 1e-6);
  EXPECT_TRUE(q.problems.empty());
  const BuildQuality back = BuildQuality::FromJson(q.ToJson());
  EXPECT_EQ(back.points_per_cell, q.points_per_cell);
  EXPECT_DOUBLE_EQ(back.azimuth_span_deg, q.azimuth_span_deg);
  EXPECT_NE(q.Summary().find("verdict      ok"), std::string::npos);
}

TEST(Quality, StraightApproachShortArcsDisagreeingScalesAndRoomSizedModelsAreProblems) {
  const BuildQuality still = AssessModel(ViewsAround(10, 4, 30), 0.7, {}, "support plane", {});
  ASSERT_EQ(still.problems.size(), 1u);
  EXPECT_NE(still.problems[0].find("barely turn around the object"), std::string::npos);
  const BuildQuality arc = AssessModel(ViewsAround(10, 40, 30), 0.7, {}, "camera orbit", {});
  ASSERT_EQ(arc.problems.size(), 1u);
  EXPECT_NE(arc.problems[0].find("only 40 deg of azimuth"), std::string::npos);
  // The same arc with a support plane is fine.
  EXPECT_TRUE(AssessModel(ViewsAround(10, 40, 30), 0.7, {}, "support plane", {}).problems.empty());
  const BuildQuality scales =
      AssessModel(ViewsAround(48, 350, 35), 0.7, {1.0, 1.1, 0.9, 1.05, 0.95}, "support plane", {});
  ASSERT_EQ(scales.problems.size(), 1u);
  EXPECT_NE(scales.problems[0].find("disagree on the metric scale"), std::string::npos);
  Model room = ViewsAround(48, 350, 35);
  room.bbox_max_in_object = Eigen::Vector3d(1.5, 0.05, 0.05);
  const BuildQuality big = AssessModel(room, 0.7, {}, "support plane", {});
  ASSERT_EQ(big.problems.size(), 1u);
  EXPECT_NE(big.problems[0].find("holds the room"), std::string::npos);
}

// Frames whose features are (a) all at fixed pixels, (b) all moving: static and moving-object
// decisions, and KeepFeatures keeps every per-feature array in step.
TEST(SceneMotion, FeaturesAtFixedPixelsAreStaticAndMakeAMovingObjectCapture) {
  std::vector<FrameFeatures> still(12), moving(12);
  cv::RNG rng(3);
  cv::Mat desc(40, 32, CV_8U);
  rng.fill(desc, cv::RNG::UNIFORM, 0, 256);
  for (int f = 0; f < 12; ++f) {
    for (auto* frames : {&still, &moving}) {
      FrameFeatures& fr = (*frames)[static_cast<size_t>(f)];
      const float shift = frames == &moving ? 6.0f * f : 0.0f;
      for (int k = 0; k < 40; ++k) {
        const cv::Point2f l(20.0f + 11 * k + shift, 30.0f + 7 * (k % 9));
        fr.stereo.left_px.push_back(l);
        fr.stereo.right_px.push_back(l - cv::Point2f(25, 0));
        fr.stereo.size.push_back(7);
        fr.stereo.point_in_cam.emplace_back(k, 0, 1);
        fr.colors.push_back({1, 2, static_cast<uint8_t>(k)});
      }
      fr.stereo.descriptors = desc.clone();
      fr.stereo.right_descriptors = desc.clone();
    }
  }
  const SceneReport a = AnalyseScene(still, cv::NORM_HAMMING, SceneOptions(), 2, nullptr);
  EXPECT_EQ(a.scene, SceneMode::kMovingObject);
  EXPECT_EQ(a.features_static, 12 * 40);
  const SceneReport b = AnalyseScene(moving, cv::NORM_HAMMING, SceneOptions(), 2, nullptr);
  EXPECT_EQ(b.scene, SceneMode::kStaticObject);
  EXPECT_EQ(b.features_static, 0);
  SceneOptions set;
  set.mode = SceneMode::kMovingObject;
  EXPECT_EQ(AnalyseScene(moving, cv::NORM_HAMMING, set, 1, nullptr).scene,
            SceneMode::kMovingObject);

  std::vector<char> keep(40, 0);
  for (int k = 0; k < 40; k += 3) keep[static_cast<size_t>(k)] = 1;
  FrameFeatures fr = still[0];
  KeepFeatures(&fr, keep);
  ASSERT_EQ(fr.stereo.size_pairs(), 14u);
  EXPECT_EQ(fr.stereo.descriptors.rows, 14);
  EXPECT_EQ(fr.colors.size(), 14u);
  EXPECT_EQ(fr.colors[5][2], 15);
  EXPECT_EQ(fr.stereo.point_in_cam[5].x(), 15);
  EXPECT_EQ(cv::norm(fr.stereo.descriptors.row(5), desc.row(15), cv::NORM_HAMMING), 0);
}

}  // namespace
}  // namespace aerograsp
