#include "modeling/object_motion.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <opencv2/features2d.hpp>

#include "io/numeric.h"
#include "modeling/tracks.h"

namespace aerograsp {
namespace {

bool Explains(const Rigid3& b_from_a, const Eigen::Vector3d& pa, const Eigen::Vector3d& pb,
              const ObjectMotionOptions& o) {
  return (b_from_a * pa - pb).norm() <= o.tolerance_m + o.tolerance_depth_fraction * pb.z();
}

}  // namespace

ObjectMotion FindObjectMotion(const StereoFeatures& a, const StereoFeatures& b, int norm_type,
                              const ObjectMotionOptions& o) {
  ObjectMotion out;
  if (a.size_pairs() < 3 || b.size_pairs() < 3) return out;
  cv::BFMatcher matcher(norm_type, false);
  std::vector<std::vector<cv::DMatch>> ab, ba;
  matcher.knnMatch(a.descriptors, b.descriptors, ab, 2);
  matcher.knnMatch(b.descriptors, a.descriptors, ba, 1);
  std::vector<std::pair<int, int>> displaced;
  for (const auto& m : ab) {
    if (m.empty() || (m.size() > 1 && m[0].distance > o.ratio * m[1].distance)) continue;
    const int ka = m[0].queryIdx, kb = m[0].trainIdx;
    if (ba[static_cast<size_t>(kb)].empty() || ba[static_cast<size_t>(kb)][0].trainIdx != ka)
      continue;
    ++out.matches;
    const StereoMotion motion = MotionBetween(a, ka, b, kb);
    if (motion.left_px <= o.still_px && motion.disparity_px <= o.still_disparity_px) {
      ++out.still;
    } else {
      displaced.emplace_back(ka, kb);
    }
  }
  out.displaced = static_cast<int>(displaced.size());
  if (displaced.size() < 3) return out;

  auto pa = [&](const std::pair<int, int>& m) {
    return a.point_in_cam[static_cast<size_t>(m.first)];
  };
  auto pb = [&](const std::pair<int, int>& m) {
    return b.point_in_cam[static_cast<size_t>(m.second)];
  };
  auto fit = [&](const std::vector<std::pair<int, int>>& ms, Rigid3* T) {
    std::vector<Eigen::Vector3d> src, dst;
    for (const auto& m : ms) {
      src.push_back(pa(m));
      dst.push_back(pb(m));
    }
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    double scale = 1;
    if (!FitSimilarity(src, dst, false, &R, &t, &scale)) return false;
    T->linear() = R;
    T->translation() = t;
    return RotationAngleDeg(R, Eigen::Matrix3d::Identity()) <= o.max_turn_deg;
  };
  auto inliers_of = [&](const Rigid3& T) {
    std::vector<std::pair<int, int>> in;
    for (const auto& m : displaced) {
      if (Explains(T, pa(m), pb(m), o)) in.push_back(m);
    }
    return in;
  };

  std::mt19937 rng(o.seed);
  std::uniform_int_distribution<size_t> pick(0, displaced.size() - 1);
  Rigid3 best = Rigid3::Identity();
  size_t best_count = 0;
  for (int it = 0; it < o.iterations; ++it) {
    Rigid3 T;
    if (!fit({displaced[pick(rng)], displaced[pick(rng)], displaced[pick(rng)]}, &T)) continue;
    size_t count = 0;
    for (const auto& m : displaced) count += Explains(T, pa(m), pb(m), o);
    if (count > best_count) {
      best_count = count;
      best = T;
    }
  }
  if (best_count < 3) return out;
  out.inliers = inliers_of(best);
  Rigid3 refined;
  if (fit(out.inliers, &refined)) {
    std::vector<std::pair<int, int>> again = inliers_of(refined);
    if (again.size() >= out.inliers.size()) {
      best = refined;
      out.inliers = std::move(again);
    }
  }
  out.b_from_a = best;
  out.turn_deg = RotationAngleDeg(best.linear(), Eigen::Matrix3d::Identity());
  std::vector<double> shift;
  for (const auto& m : out.inliers) shift.push_back(MotionBetween(a, m.first, b, m.second).left_px);
  out.median_shift_px = Median(shift);
  return out;
}

}  // namespace aerograsp
