// Stereo-filtered features against the renderer's truth: the pairs on the object triangulate onto
// its surface (more closely with the disparity refined by patch alignment), and the bookkeeping
// that ties pairs to the left keypoints (left_index, the kept descriptors, every left keypoint's
// descriptor) is consistent.
#include "modeling/runtime/stereo_features.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include "io/rectify.h"
#include "modeling/synth/synth.h"

namespace aerograsp {
namespace {

// Depth (rectified left camera) where the ray through left pixel `px` enters the box, or 0.
double TrueDepth(const SynthObject& box, const Eigen::Matrix4d& object_from_left_rect,
                 const RectifiedStereo& rect, const cv::Point2f& px) {
  const Eigen::Vector3d dir_in_rect((px.x - rect.cx) / rect.f, (px.y - rect.cy) / rect.f, 1.0);
  const Eigen::Vector3d origin = object_from_left_rect.block<3, 1>(0, 3);
  const Eigen::Vector3d dir = object_from_left_rect.block<3, 3>(0, 0) * dir_in_rect;
  const Eigen::Vector3d lo = box.Centre() - 0.5 * box.size_m, hi = box.Centre() + 0.5 * box.size_m;
  double enter = 0, leave = 1e9;  // Slabs, in units of dir (= rectified depth).
  for (int a = 0; a < 3; ++a) {
    if (std::abs(dir[a]) < 1e-12) {
      if (origin[a] < lo[a] || origin[a] > hi[a]) return 0;
      continue;
    }
    double t0 = (lo[a] - origin[a]) / dir[a], t1 = (hi[a] - origin[a]) / dir[a];
    if (t0 > t1) std::swap(t0, t1);
    enter = std::max(enter, t0);
    leave = std::min(leave, t1);
  }
  return enter < leave ? enter : 0;
}

TEST(StereoFeatures, PairsOnTheObjectLieOnItsSurface) {
  SynthOptions so;
  so.kind = SynthKind::kRandom;
  so.frames = 4;
  so.width = 960;
  so.height = 540;
  so.seed = 21;
  so.occluded_ratio = 0;
  so.absent_ratio = 0;
  const SynthRenderer renderer(so);
  const RectifiedStereo rect = RectifiedStereo::Compute(renderer.calibration());
  cv::Matx44d left_from_left_rect_cv = rect.LeftFromLeftRect();
  Eigen::Matrix4d left_from_left_rect;
  cv::cv2eigen(cv::Mat(left_from_left_rect_cv), left_from_left_rect);
  FeatureOptions fo;
  fo.type = "orb+orb";
  const FeatureExtractor extractor(fo);
  const StereoMatchOptions options;
  std::vector<double> surface_mm, refined_mm, aligned_mm;
  std::vector<double> refined_disparity_px, aligned_disparity_px;
  for (size_t i = 0; i < renderer.size(); ++i) {
    const SynthStereoImages images = renderer.RenderFrame(i);
    cv::Mat left, right, left_gray, right_gray, labels;
    rect.Rectify(images.left, images.right, &left, &right);
    cv::cvtColor(left, left_gray, cv::COLOR_BGR2GRAY);
    cv::cvtColor(right, right_gray, cv::COLOR_BGR2GRAY);
    rect.RectifyLeft(images.left_labels, &labels);  // Nearest would be exact; edges are skipped.
    const StereoFeatures f = ComputeStereoFeatures(left_gray, right_gray, rect, extractor, options,
                                                   {}, nullptr, /*defer_subpixel=*/true);
    // The same pairs with their sub-pixel refinement (what the detector does for the pairs it
    // uses).
    StereoFeatures refined = f;
    std::vector<int> every(f.size_pairs());
    for (size_t q = 0; q < every.size(); ++q) every[q] = static_cast<int>(q);
    RefineStereoPairs(left_gray, right_gray, rect, options, every, &refined);
    // And with the disparity refined by patch alignment (the detector's default).
    StereoFeatures aligned = f;
    RefineStereoPairs(left_gray, right_gray, rect, options, every, &aligned,
                      /*refine_disparity=*/true);
    ASSERT_GT(f.size_pairs(), 50u) << "frame " << i;
    // Bookkeeping: one descriptor row per left keypoint; each pair points back at its keypoint
    // and carries that keypoint's descriptor.
    ASSERT_EQ(f.left_keypoint_descriptors.rows, static_cast<int>(f.left_keypoints.size()));
    ASSERT_EQ(f.left_index.size(), f.size_pairs());
    std::vector<int> seen(f.left_keypoints.size(), 0);
    for (size_t q = 0; q < f.size_pairs(); ++q) {
      const int k = f.left_index[q];
      ASSERT_GE(k, 0);
      ASSERT_LT(k, static_cast<int>(f.left_keypoints.size()));
      EXPECT_EQ(++seen[static_cast<size_t>(k)], 1) << "keypoint " << k << " in two pairs";
      EXPECT_EQ(f.left_keypoints[static_cast<size_t>(k)].pt, f.left_px[q]);
      EXPECT_EQ(cv::norm(f.descriptors.row(static_cast<int>(q)), f.left_keypoint_descriptors.row(k),
                         cv::NORM_HAMMING),
                0);
    }
    // Geometry: pairs well inside the object's silhouette triangulate onto its surface.
    const Eigen::Matrix4d object_from_left_rect =
        renderer.frame(i).left_from_object.matrix().inverse() * left_from_left_rect;
    for (size_t q = 0; q < f.size_pairs(); ++q) {
      const cv::Point px(cvRound(f.left_px[q].x), cvRound(f.left_px[q].y));
      bool inside = true;
      for (int dy = -3; dy <= 3 && inside; ++dy) {
        for (int dx = -3; dx <= 3 && inside; ++dx) {
          const cv::Point p = px + cv::Point(dx, dy);
          inside = p.inside(cv::Rect(0, 0, labels.cols, labels.rows)) &&
                   labels.at<uint8_t>(p) == kSynthObject;
        }
      }
      if (!inside) continue;
      auto surface = [&](const Eigen::Vector3d& point_in_cam) {
        const Eigen::Vector3d point_in_object =
            object_from_left_rect.block<3, 3>(0, 0) * point_in_cam +
            object_from_left_rect.block<3, 1>(0, 3);
        return 1000 * DistanceToObjectSurface(renderer.object(), point_in_object);
      };
      surface_mm.push_back(surface(f.point_in_cam[q]));
      refined_mm.push_back(surface(refined.point_in_cam[q]));
      aligned_mm.push_back(surface(aligned.point_in_cam[q]));
      // Disparity against the true depth at the pair's left pixel.
      const double fb = rect.f * rect.baseline_m;
      for (const auto& [features, errors] : {std::make_pair(&refined, &refined_disparity_px),
                                             std::make_pair(&aligned, &aligned_disparity_px)}) {
        const double z =
            TrueDepth(renderer.object(), object_from_left_rect, rect, features->left_px[q]);
        if (z <= 0) continue;
        errors->push_back(features->left_px[q].x - features->right_px[q].x - fb / z);
      }
    }
  }
  ASSERT_GT(surface_mm.size(), 40u);
  auto quantile = [](std::vector<double> v, double q) {
    std::sort(v.begin(), v.end());
    return v[static_cast<size_t>(q * static_cast<double>(v.size() - 1))];
  };
  const double median = quantile(surface_mm, 0.5), p90 = quantile(surface_mm, 0.9);
  const double refined_median = quantile(refined_mm, 0.5), refined_p90 = quantile(refined_mm, 0.9);
  const double aligned_median = quantile(aligned_mm, 0.5), aligned_p90 = quantile(aligned_mm, 0.9);
  std::printf(
      "%zu pairs on the object, distance to its surface: integer pixels median %.2f mm, "
      "90th percentile %.2f mm; refined %.2f mm, %.2f mm; disparity aligned %.2f mm, %.2f mm\n",
      surface_mm.size(), median, p90, refined_median, refined_p90, aligned_median, aligned_p90);
  // ORB pixels at 0.3-1.0 m: a pixel of disparity is 3-16 mm of depth there. Measured: 3.50 /
  // 11.6 mm with integer pixels and 3.52 / 11.9 mm after cv::cornerSubPix in both images, which
  // does not sharpen the depth (each image is refined on its own).
  EXPECT_LT(median, 5.0);
  EXPECT_LT(p90, 20.0);
  EXPECT_LT(refined_median, 5.0);
  EXPECT_LT(refined_p90, 20.0);
  // Disparity error: 1.4826 x the median absolute deviation (a robust sigma).
  auto sigma = [&](const std::vector<double>& e) {
    const double centre = quantile(e, 0.5);
    std::vector<double> deviation;
    for (double x : e) deviation.push_back(std::abs(x - centre));
    return 1.4826 * quantile(deviation, 0.5);
  };
  ASSERT_GT(aligned_disparity_px.size(), 40u);
  const double refined_sigma = sigma(refined_disparity_px);
  const double aligned_sigma = sigma(aligned_disparity_px);
  std::printf("disparity error (robust sigma): corners %.3f px, aligned %.3f px (median %.3f px)\n",
              refined_sigma, aligned_sigma, quantile(aligned_disparity_px, 0.5));
  // The disparity aligned along the row: measured 0.79 / 4.2 mm, so at least 3x sharper.
  EXPECT_LT(aligned_median, 1.2);
  EXPECT_LT(aligned_p90, 7.0);
  EXPECT_LT(aligned_median, refined_median / 3);
  // Measured: 0.71 px from the corners (two corners of 0.5 px each: 0.71), 0.14 px aligned; the
  // detector's refinement weights aligned disparities by that (detect.disparity_noise_px).
  EXPECT_LT(aligned_sigma, 0.25);
  EXPECT_LT(aligned_sigma, refined_sigma / 3);
  EXPECT_LT(std::abs(quantile(aligned_disparity_px, 0.5)), 0.1);  // No bias.
}

}  // namespace
}  // namespace aerograsp
