// Accuracy of `aerograsp build` against rendered ground truth (issue: offline modeling).
#include "modeling/build.h"

#include <filesystem>

#include <gtest/gtest.h>

#include "io/error.h"
#include "io/rectify.h"
#include "modeling/synth/synth.h"

namespace aerograsp {
namespace {

struct OrbitFixture {
  std::string dir;
  std::unique_ptr<SynthRenderer> renderer;
  std::unique_ptr<Capture> capture;
};

// One 48-frame 1280x720 orbit, rendered once for the whole test binary.
const OrbitFixture& Orbit() {
  static OrbitFixture* f = [] {
    auto* fx = new OrbitFixture;
    SynthOptions o;
    o.kind = "model";
    o.frames = 48;
    fx->dir = testing::TempDir() + "/aerograsp_build_test_orbit";
    std::filesystem::remove_all(fx->dir);
    RenderSynthCapture(o, fx->dir, true, nullptr);
    fx->renderer = std::make_unique<SynthRenderer>(o);
    fx->capture = Capture::Open(fx->dir);
    return fx;
  }();
  return *f;
}

Eigen::Isometry3d ToIso(const cv::Matx44d& m) {
  Eigen::Matrix4d e;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) e(r, c) = m(r, c);
  return Eigen::Isometry3d(e);
}

struct Accuracy {
  double trajectory_rms_m = 0;
  double scale_error = 0;
  double median_surface_m = 0;
  double max_surface_m = 0;
  double frame_translation_m = 0;
  double frame_rotation_deg = 0;
};

Accuracy Measure(const OrbitFixture& f, const BuildResult& r) {
  const RectifiedStereo rect = RectifiedStereo::Compute(f.capture->calibration());
  const Eigen::Isometry3d left_from_rect = ToIso(rect.LeftFromLeftRect());
  Accuracy a;
  // Camera centres: ours in the world frame, the truth in the object frame.
  std::vector<Eigen::Vector3d> ours, truth;
  for (size_t k = 0; k < r.cam_from_world.size(); ++k) {
    const Eigen::Isometry3d left_from_world = left_from_rect * r.cam_from_world[k];
    ours.push_back(left_from_world.inverse().translation());
    truth.push_back(f.renderer->frame(static_cast<size_t>(r.frame_indices[k])).left_from_object.inverse().translation());
  }
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  double s = 1;
  EXPECT_TRUE(FitSimilarity(ours, truth, false, &R, &t, &s));
  double sum = 0;
  for (size_t k = 0; k < ours.size(); ++k) sum += (R * ours[k] + t - truth[k]).squaredNorm();
  a.trajectory_rms_m = std::sqrt(sum / ours.size());
  FitSimilarity(ours, truth, true, &R, &t, &s);
  a.scale_error = std::abs(s - 1.0);

  // The true object frame seen from our world (through frame 0's true pose).
  const Eigen::Isometry3d gt_object_from_world =
      f.renderer->frame(static_cast<size_t>(r.frame_indices[0])).left_from_object.inverse() *
      left_from_rect * r.cam_from_world[0];
  std::vector<double> dist;
  const Eigen::Isometry3d world_from_object = r.object_from_world.inverse();
  for (const auto& p : r.model.points_in_object) {
    const Eigen::Vector3d p_gt = gt_object_from_world * (world_from_object * p.cast<double>());
    dist.push_back(DistanceToObjectSurface(f.renderer->object(), p_gt));
    if (getenv("AEROGRASP_DEBUG") && dist.back() > 0.003) {
      std::printf("far point %.1f %.1f %.1f mm  d=%.2f mm obs=%u\n", 1e3 * p_gt.x(), 1e3 * p_gt.y(),
                  1e3 * p_gt.z(), 1e3 * dist.back(), r.model.observation_counts[dist.size() - 1]);
    }
  }
  if (getenv("AEROGRASP_DEBUG")) {
    std::vector<double> err_sum(r.model.num_points(), 0), err_max(r.model.num_points(), 0);
    std::vector<int> cnt(r.model.num_points(), 0);
    for (const auto& o : r.model.observations) {
      const Eigen::Matrix4d& T = r.model.views[o.view].cam_from_object;
      Eigen::Vector3d p = (T * r.model.points_in_object[o.point].cast<double>().homogeneous()).head<3>();
      if (o.camera == 1) p.x() -= r.model.camera.baseline_m;
      const double u = r.model.camera.f * p.x() / p.z() + r.model.camera.cx;
      const double v = r.model.camera.f * p.y() / p.z() + r.model.camera.cy;
      const double e = std::hypot(u - o.x, v - o.y);
      err_sum[o.point] += e; err_max[o.point] = std::max(err_max[o.point], e); cnt[o.point]++;
    }
    double far_mean = 0, near_mean = 0, far_max = 0, near_max = 0; int nf = 0, nn = 0;
    for (size_t i = 0; i < dist.size(); ++i) {
      const double m = err_sum[i] / std::max(1, cnt[i]);
      if (dist[i] > 0.003) { far_mean += m; far_max += err_max[i]; ++nf; } else { near_mean += m; near_max += err_max[i]; ++nn; }
    }
    std::printf("mean reproj: far %.3f (max %.3f) near %.3f (max %.3f)\n", far_mean / nf, far_max / nf, near_mean / nn, near_max / nn);
  }
  std::sort(dist.begin(), dist.end());
  a.median_surface_m = dist[dist.size() / 2];
  a.max_surface_m = dist.back();

  // Object frame: identity up to the box's symmetry (a half turn about z).
  const Eigen::Isometry3d gt_from_ours = gt_object_from_world * world_from_object;
  a.frame_translation_m = gt_from_ours.translation().norm();
  const Eigen::Matrix3d half_turn = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  a.frame_rotation_deg = std::min(RotationAngleDeg(gt_from_ours.linear(), Eigen::Matrix3d::Identity()),
                                  RotationAngleDeg(gt_from_ours.linear(), half_turn));
  std::printf("object frame offset (gt frame) %.2f %.2f %.2f mm; points >2mm %d >3mm %d of %zu\n",
              1e3 * gt_from_ours.translation().x(), 1e3 * gt_from_ours.translation().y(),
              1e3 * gt_from_ours.translation().z(),
              static_cast<int>(std::count_if(dist.begin(), dist.end(), [](double d) { return d > 0.002; })),
              static_cast<int>(std::count_if(dist.begin(), dist.end(), [](double d) { return d > 0.003; })),
              dist.size());
  std::printf("trajectory rms %.3f mm, scale error %.4f %%, surface median %.3f mm max %.3f mm, "
              "object frame %.3f mm %.3f deg\n",
              1e3 * a.trajectory_rms_m, 100 * a.scale_error, 1e3 * a.median_surface_m,
              1e3 * a.max_surface_m, 1e3 * a.frame_translation_m, a.frame_rotation_deg);
  return a;
}

TEST(BuildModel, StereoOrbitIsMetricAndAccurate) {
  const OrbitFixture& f = Orbit();
  BuildOptions options;
  const BuildResult r = BuildModel(*f.capture, options, nullptr);
  std::printf("%s\n", r.summary.dump().c_str());
  EXPECT_EQ(r.cam_from_world.size(), 48u) << "every frame registered";
  const Accuracy a = Measure(f, r);
  EXPECT_LT(a.trajectory_rms_m, 0.002);
  EXPECT_LT(a.scale_error, 0.003);
  EXPECT_LT(a.median_surface_m, 0.001);
  EXPECT_LT(a.max_surface_m, 0.005);
  EXPECT_LT(a.frame_translation_m, 0.002);
  EXPECT_LT(a.frame_rotation_deg, 1.0);
  EXPECT_GT(r.model.num_points(), 300u);
  EXPECT_NEAR(r.summary["scale"]["svd_fit"].get<double>(), 1.0, 0.01);
}

TEST(BuildModel, LeftOnlyWithSvdScaleLandsWithinOnePercent) {
  const OrbitFixture& f = Orbit();
  BuildOptions options;
  options.ba.mode = "left-only";
  const BuildResult r = BuildModel(*f.capture, options, nullptr);
  const Accuracy a = Measure(f, r);
  EXPECT_LT(a.scale_error, 0.01);
  EXPECT_LT(a.median_surface_m, 0.002);
}

TEST(BuildModel, TexturelessObjectIsRefusedClearly) {
  SynthOptions o;
  o.kind = "model";
  o.object = "plainbox";
  o.frames = 12;
  o.width = 640;
  o.height = 360;
  const std::string dir = testing::TempDir() + "/aerograsp_build_test_plain";
  std::filesystem::remove_all(dir);
  RenderSynthCapture(o, dir, true, nullptr);
  auto capture = Capture::Open(dir);
  try {
    BuildModel(*capture, BuildOptions(), nullptr);
    FAIL() << "a plain white box must not give a model";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("too few stable features"), std::string::npos) << msg;
    EXPECT_NE(msg.find("needs texture"), std::string::npos) << msg;
  }
}

}  // namespace
}  // namespace aerograsp
