// `aerograsp build` on real stereo frames (EuRoC V1_01, ../shared/data): the model is metric.
#include <filesystem>
#include <map>
#include <random>

#include <gtest/gtest.h>

#include "modeling/build.h"

namespace aerograsp {
namespace {

const char* kEuroc = "../shared/data/euroc_v1_01_micro";

TEST(BuildModelEuroc, ModelIsMetricAndCameraNearlyStatic) {
  if (!std::filesystem::exists(kEuroc)) GTEST_SKIP() << kEuroc << " is absent (shared data)";
  auto capture = Capture::Open(kEuroc);
  BuildOptions options;
  options.frame_step = 3;
  options.segment.mode = SegmentMode::kNone;  // A room, not an object on a table.
  // The camera is (nearly) still over a still room: to auto that is a moving-object capture with
  // nothing moving, and to the quality report views that do not turn around an object. Both are
  // right; this test wants the room itself.
  options.scene.mode = SceneMode::kStaticObject;
  options.quality.allow_partial = true;
  options.keyframes.mode =
      KeyframeMode::kAll;  // A still camera: no frame adds viewpoint, and this test wants them all.
  const BuildResult r = BuildModel(*capture, options, nullptr);
  const Model& m = r.model;
  ASSERT_GT(m.num_points(), 500u);

  // Distances between model points against distances triangulated directly from each view's own
  // left/right pixels (disparity), independent of the adjustment.
  std::vector<std::vector<std::pair<uint32_t, Eigen::Vector3d>>> per_view(m.views.size());
  std::map<std::pair<uint32_t, uint32_t>, cv::Point2f> left, right;
  for (const auto& o : m.observations) {
    (o.camera == 0 ? left : right)[{o.point, o.view}] = cv::Point2f(o.x, o.y);
  }
  for (const auto& [key, pl] : left) {
    auto it = right.find(key);
    if (it == right.end()) continue;
    const double d = pl.x - it->second.x;
    if (d < 1.0) continue;
    const double z = m.camera.f * m.camera.baseline_m / d;
    per_view[key.second].emplace_back(
        key.first,
        Eigen::Vector3d((pl.x - m.camera.cx) * z / m.camera.f,
                        (0.5 * (pl.y + it->second.y) - m.camera.cy) * z / m.camera.f, z));
  }
  std::vector<double> ratios;
  std::mt19937 rng(3);
  for (const auto& v : per_view) {
    if (v.size() < 10) continue;
    std::uniform_int_distribution<size_t> pick(0, v.size() - 1);
    for (int k = 0; k < 200; ++k) {
      const auto& a = v[pick(rng)];
      const auto& b = v[pick(rng)];
      if (a.second.z() > 3.0 || b.second.z() > 3.0) continue;  // Well-conditioned depths only.
      const double stereo = (a.second - b.second).norm();
      if (stereo < 0.3) continue;
      const double model =
          (m.points_in_object[a.first] - m.points_in_object[b.first]).cast<double>().norm();
      ratios.push_back(model / stereo);
    }
  }
  ASSERT_GT(ratios.size(), 500u);
  std::sort(ratios.begin(), ratios.end());
  const double median = ratios[ratios.size() / 2];
  std::printf("EuRoC: %zu points, median model/stereo distance ratio %.5f over %zu pairs\n",
              m.num_points(), median, ratios.size());
  EXPECT_NEAR(median, 1.0, 0.01);

  // The vehicle stands on the ground: the camera moves about 2 mm over these frames.
  double max_motion = 0;
  const Eigen::Vector3d c0 = r.left_rect_from_world[0].inverse().translation();
  for (const auto& T : r.left_rect_from_world)
    max_motion = std::max(max_motion, (T.inverse().translation() - c0).norm());
  std::printf("EuRoC: largest camera displacement from the first frame %.2f mm\n",
              1e3 * max_motion);
  EXPECT_LT(max_motion, 0.01);
  EXPECT_EQ(r.summary.tracks.frames_registered, r.summary.features.frames_used);
}

}  // namespace
}  // namespace aerograsp
