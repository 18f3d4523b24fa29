#include "modeling/testing/build_accuracy.h"
#include "io/numeric.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include <gtest/gtest.h>

#include "io/matrix.h"
#include "io/rectify.h"
#include "modeling/geometry.h"

namespace aerograsp {
namespace {

Eigen::Isometry3d ToIso(const cv::Matx44d& m) { return Eigen::Isometry3d(ToEigen(m)); }

}  // namespace

std::unique_ptr<RenderedCapture> RenderCapture(const SynthOptions& options,
                                               const std::string& name) {
  auto out = std::make_unique<RenderedCapture>();
  out->dir = testing::TempDir() + "/" + name;
  std::filesystem::remove_all(out->dir);
  RenderSynthCapture(options, out->dir, true, nullptr);
  out->renderer = std::make_unique<SynthRenderer>(options);
  out->capture = Capture::Open(out->dir);
  return out;
}

BuildAccuracy MeasureBuild(const RenderedCapture& f, const BuildResult& r,
                           const std::string& label) {
  const RectifiedStereo rect = RectifiedStereo::Compute(f.capture->calibration());
  const Eigen::Isometry3d left_from_left_rect = ToIso(rect.LeftFromLeftRect());
  BuildAccuracy a;
  std::vector<Eigen::Vector3d> ours, truth;
  for (size_t k = 0; k < r.left_rect_from_world.size(); ++k) {
    ours.push_back((left_from_left_rect * r.left_rect_from_world[k]).inverse().translation());
    truth.push_back(f.renderer->frame(static_cast<size_t>(r.frame_indices[k]))
                        .left_from_object.inverse()
                        .translation());
  }
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  double s = 1;
  EXPECT_TRUE(FitSimilarity(ours, truth, false, &R, &t, &s));
  double sum = 0;
  for (size_t k = 0; k < ours.size(); ++k) sum += (R * ours[k] + t - truth[k]).squaredNorm();
  a.trajectory_rms_m = std::sqrt(sum / static_cast<double>(std::max<size_t>(1, ours.size())));
  FitSimilarity(ours, truth, true, &R, &t, &s);
  a.scale_error = std::abs(s - 1.0);

  // The true object frame seen from our world, through the first view's true pose.
  const Eigen::Isometry3d gt_object_from_world =
      f.renderer->frame(static_cast<size_t>(r.frame_indices[0])).left_from_object.inverse() *
      left_from_left_rect * r.left_rect_from_world[0];
  const Eigen::Isometry3d world_from_object = r.object_from_world.inverse();
  std::vector<double> dist, sigma;
  int within2 = 0, within3 = 0;
  for (size_t i = 0; i < r.model.points_in_object.size(); ++i) {
    const Eigen::Vector3d p = r.model.points_in_object[i].cast<double>();
    dist.push_back(DistanceToObjectSurface(f.renderer->object(),
                                           gt_object_from_world * (world_from_object * p)));
    a.points_over_2mm += dist.back() > 0.002;
    a.points_over_3mm += dist.back() > 0.003;
    if (i < r.model.point_sigma_m.size()) {
      sigma.push_back(r.model.point_sigma_m[i]);
      within2 += dist.back() <= 2 * sigma.back();
      within3 += dist.back() <= 3 * sigma.back();
    }
  }
  if (!sigma.empty()) {
    a.points_within_2_sigma = within2 / static_cast<double>(sigma.size());
    a.points_within_3_sigma = within3 / static_cast<double>(sigma.size());
    a.median_sigma_m = Median(sigma);
  }
  std::sort(dist.begin(), dist.end());
  a.median_surface_m = dist.empty() ? 1.0 : dist[dist.size() / 2];
  a.max_surface_m = dist.empty() ? 1.0 : dist.back();

  const Eigen::Isometry3d gt_from_ours = gt_object_from_world * world_from_object;
  a.frame_translation_m = gt_from_ours.translation().norm();
  const Eigen::Matrix3d half_turn = Eigen::Vector3d(-1, -1, 1).asDiagonal();
  a.frame_rotation_deg =
      std::min(RotationAngleDeg(gt_from_ours.linear(), Eigen::Matrix3d::Identity()),
               RotationAngleDeg(gt_from_ours.linear(), half_turn));
  std::printf(
      "%-28s trajectory rms %.3f mm, scale error %.4f %%, surface median %.3f mm max %.3f mm "
      "(%d > 2 mm, %d > 3 mm of %zu; point sigma median %.3f mm, %.1f %% within 2 sigma, %.1f %% "
      "within 3), object frame %.3f mm %.3f deg, %zu frames\n",
      label.c_str(), 1e3 * a.trajectory_rms_m, 100 * a.scale_error, 1e3 * a.median_surface_m,
      1e3 * a.max_surface_m, a.points_over_2mm, a.points_over_3mm, dist.size(),
      1e3 * a.median_sigma_m, 100 * a.points_within_2_sigma, 100 * a.points_within_3_sigma,
      1e3 * a.frame_translation_m, a.frame_rotation_deg, r.left_rect_from_world.size());
  return a;
}

}  // namespace aerograsp
