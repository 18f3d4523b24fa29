#include "modeling/runtime/stereo_features.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include "io/error.h"
#include "io/options.h"
#include "io/progress.h"
#include "modeling/runtime/hamming.h"

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

namespace aerograsp {
namespace {

// Sub-pixel corner refinement; a point that moves more than a pixel keeps its position.
void RefineSubpixel(const cv::Mat& gray, std::vector<cv::Point2f>* pts) {
  if (pts->empty()) return;
  const std::vector<cv::Point2f> before = *pts;
  cv::cornerSubPix(gray, *pts, cv::Size(3, 3), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 10, 0.01));
  for (size_t i = 0; i < pts->size(); ++i) {
    const cv::Point2f d = (*pts)[i] - before[i];
    if (d.dot(d) > 1.0f) (*pts)[i] = before[i];
  }
}

// Disparity of a rectified pair to sub-pixel precision: 1D Lucas-Kanade of the right image's
// patch along the row against the left one (7x7, zero-mean: robust to a gain offset between the
// cameras), started from the corners' disparity. False when it does not converge or moves more
// than 1.5 px from the start.
bool RefineDisparity(const cv::Mat& left, const cv::Mat& right, const cv::Point2f& pl,
                     const cv::Point2f& pr, float* disparity) {
  constexpr int kHalf = 3, kSide = 2 * kHalf + 1;
  if (pl.x < kHalf + 2 || pl.y < kHalf + 2 || pl.x > left.cols - kHalf - 3 ||
      pl.y > left.rows - kHalf - 3) {
    return false;
  }
  cv::Mat lp;
  cv::getRectSubPix(left, cv::Size(kSide, kSide), pl, lp, CV_32F);
  lp -= cv::mean(lp)[0];
  const float d0 = pl.x - pr.x;
  float d = d0;
  for (int iter = 0; iter < 10; ++iter) {
    const cv::Point2f at(pl.x - d, pl.y);
    if (at.x < kHalf + 2 || at.x > right.cols - kHalf - 3) return false;
    cv::Mat rp;  // One extra column each side for the gradient.
    cv::getRectSubPix(right, cv::Size(kSide + 2, kSide), at, rp, CV_32F);
    const double mean = cv::mean(rp(cv::Rect(1, 0, kSide, kSide)))[0];
    double jtj = 0, jtr = 0;
    for (int y = 0; y < kSide; ++y) {
      const float* r = rp.ptr<float>(y);
      const float* l = lp.ptr<float>(y);
      for (int x = 0; x < kSide; ++x) {
        const double gx = 0.5 * (r[x + 2] - r[x]);  // d(residual)/dd = -gx.
        const double residual = r[x + 1] - mean - l[x];
        jtj += gx * gx;
        jtr += gx * residual;
      }
    }
    if (jtj < 1e-6) return false;
    const double step = jtr / jtj;  // residual(d + step) ~ residual - gx * step.
    d += static_cast<float>(step);
    if (std::abs(d - d0) > 1.5f) return false;
    if (std::abs(step) < 0.01) {
      *disparity = d;
      return true;
    }
  }
  return false;
}

// Runs `a` and `b` on OpenCV's thread pool, one worker each, and returns when both are done.
template <typename A, typename B>
void InParallel(const A& a, const B& b) {
  cv::parallel_for_(
      cv::Range(0, 2),
      [&](const cv::Range& range) {
        for (int i = range.start; i < range.end; ++i) i == 0 ? a() : b();
      },
      2);
}

// The stereo point of a rectified pair, in the rectified left camera frame.
Eigen::Vector3d Triangulate(const cv::Point2f& pl, const cv::Point2f& pr,
                            const RectifiedStereo& rect) {
  const double z = rect.f * rect.baseline_m / (pl.x - pr.x);
  const double y = 0.5 * (pl.y + pr.y);
  return {(pl.x - rect.cx) * z / rect.f, (y - rect.cy) * z / rect.f, z};
}

// Whether a pair (moved by the sub-pixel refinement) still fits the row and disparity limits.
bool WithinStereoLimits(const cv::Point2f& pl, const cv::Point2f& pr, const RectifiedStereo& rect,
                        const StereoMatchOptions& o) {
  const double fb = rect.f * rect.baseline_m;
  const double disparity = pl.x - pr.x;
  return std::abs(pl.y - pr.y) <= o.max_row_diff_px && disparity >= fb / o.max_depth_m &&
         disparity <= fb / o.min_depth_m;
}

// Refines both pixels of every kept pair, drops pairs that now break the row or disparity limits
// and triangulates the rest again.
void RefinePairsSubpixel(const cv::Mat& left, const cv::Mat& right, const RectifiedStereo& rect,
                         const StereoMatchOptions& o, StereoFeatures* f) {
  InParallel([&] { RefineSubpixel(left, &f->left_px); },
             [&] { RefineSubpixel(right, &f->right_px); });
  StereoFeatures kept;
  kept.num_left = f->num_left;
  kept.num_right = f->num_right;
  for (size_t i = 0; i < f->size_pairs(); ++i) {
    const cv::Point2f pl = f->left_px[i], pr = f->right_px[i];
    if (!WithinStereoLimits(pl, pr, rect, o)) continue;
    kept.left_px.push_back(pl);
    kept.right_px.push_back(pr);
    kept.size.push_back(f->size[i]);
    kept.point_in_cam.push_back(Triangulate(pl, pr, rect));
    kept.descriptors.push_back(f->descriptors.row(static_cast<int>(i)));
    kept.right_descriptors.push_back(f->right_descriptors.row(static_cast<int>(i)));
    kept.left_index.push_back(f->left_index[i]);
    kept.right_index.push_back(f->right_index[i]);
  }
  *f = std::move(kept);
}

bool IntegerDetector(const std::string& name) {
  return name == "fast" || name == "orb" || name == "gftt" || name == "brisk";
}

}  // namespace

bool StereoMatchOptions::Check(std::string* error) const {
  if (!CheckRegistered(*this, error)) return false;
  if (max_depth_m <= min_depth_m) {
    if (error) *error = "stereo.min_depth_m must be below stereo.max_depth_m";
    return false;
  }
  return true;
}

void StereoMatchOptions::Register(OptionRegistry* r) {
  r->Add("stereo.max_row_diff_px", &max_row_diff_px, "Largest row difference of a stereo pair, px")
      .Range(0.1, 20);
  r->Add("stereo.min_depth_m", &min_depth_m, "Nearest depth of a stereo pair, m").Min(0.01);
  r->Add("stereo.max_depth_m", &max_depth_m, "Farthest depth of a stereo pair, m").Min(0.02);
  r->Add("stereo.ratio", &ratio, "Lowe ratio test for left/right matching").Range(0.1, 1.0);
  r->Add("stereo.max_hamming", &max_hamming, "Largest Hamming distance of binary descriptors")
      .Range(1, 512);
  r->Add("stereo.max_l2", &max_l2, "Largest L2 distance of unit-normalised float descriptors")
      .Range(0.01, 2.0);
  r->Add("stereo.mutual", &mutual, "Keep only mutual best left/right matches");
  r->Add("stereo.subpixel", &subpixel,
         "Refine integer keypoint positions (FAST/ORB/GFTT/BRISK) to sub-pixel");
}

void ExtractBoth(const FeatureExtractor& extractor, const cv::Mat& left, const cv::Rect& left_roi,
                 const cv::Mat& right, const cv::Rect& right_roi,
                 std::vector<cv::KeyPoint>* left_keypoints, cv::Mat* left_descriptors,
                 std::vector<cv::KeyPoint>* right_keypoints, cv::Mat* right_descriptors) {
  InParallel([&] { extractor.Extract(left, left_roi, left_keypoints, left_descriptors); },
             [&] { extractor.Extract(right, right_roi, right_keypoints, right_descriptors); });
}

double DescriptorDistance(const cv::Mat& a, const cv::Mat& b, int norm_type) {
  if (norm_type == cv::NORM_HAMMING) return cv::norm(a, b, cv::NORM_HAMMING);
  const double na = cv::norm(a), nb = cv::norm(b);
  if (na <= 0 || nb <= 0) return 2.0;
  return cv::norm(a / na, b / nb, cv::NORM_L2);
}

StereoFeatures MatchStereo(const std::vector<cv::KeyPoint>& left_kp, const cv::Mat& left_desc,
                           const std::vector<cv::KeyPoint>& right_kp, const cv::Mat& right_desc,
                           const RectifiedStereo& rect, const StereoMatchOptions& o,
                           int norm_type) {
  StereoFeatures out;
  out.num_left = static_cast<int>(left_kp.size());
  out.num_right = static_cast<int>(right_kp.size());
  if (left_kp.empty() || right_kp.empty()) return out;

  const double fb = rect.f * rect.baseline_m;
  const double d_min = fb / o.max_depth_m, d_max = fb / o.min_depth_m;
  const double max_dist = norm_type == cv::NORM_HAMMING ? o.max_hamming : o.max_l2;

  // Normalised float descriptors so L2 thresholds do not depend on the descriptor's scale.
  cv::Mat ld = left_desc, rd = right_desc;
  if (norm_type != cv::NORM_HAMMING) {
    ld = left_desc.clone();
    rd = right_desc.clone();
    for (int i = 0; i < ld.rows; ++i) cv::normalize(ld.row(i), ld.row(i));
    for (int i = 0; i < rd.rows; ++i) cv::normalize(rd.row(i), rd.row(i));
  }
  const bool bytes_hamming = norm_type == cv::NORM_HAMMING && ld.type() == CV_8U &&
                             rd.type() == CV_8U && ld.cols == rd.cols;
  auto dist = [&](int l, int r) -> double {
    if (bytes_hamming) return HammingDistance(ld.ptr<uint8_t>(l), rd.ptr<uint8_t>(r), ld.cols);
    return norm_type == cv::NORM_HAMMING ? cv::norm(ld.row(l), rd.row(r), cv::NORM_HAMMING)
                                         : cv::norm(ld.row(l), rd.row(r), cv::NORM_L2);
  };

  // Right keypoints sorted by row for band queries.
  std::vector<int> by_y(right_kp.size());
  for (size_t i = 0; i < by_y.size(); ++i) by_y[i] = static_cast<int>(i);
  std::sort(by_y.begin(), by_y.end(),
            [&](int a, int b) { return right_kp[a].pt.y < right_kp[b].pt.y; });
  std::vector<float> ys(by_y.size());
  for (size_t i = 0; i < by_y.size(); ++i) ys[i] = right_kp[by_y[i]].pt.y;

  const int nl = static_cast<int>(left_kp.size()), nr = static_cast<int>(right_kp.size());
  std::vector<int> best_r(nl, -1);
  std::vector<double> best_r_dist(nl, 0);
  // The left keypoints in two halves on two workers, each with its own best left match per right
  // keypoint; merged so that ties go to the lower left index, as one loop would.
  constexpr int kParts = 2;
  std::vector<int> part_best_l[kParts];
  std::vector<double> part_best_dist[kParts];
  auto match_half = [&](int part) {
    std::vector<int>& best_l_for_r = part_best_l[part];
    std::vector<double>& best_l_dist = part_best_dist[part];
    best_l_for_r.assign(nr, -1);
    best_l_dist.assign(nr, std::numeric_limits<double>::max());
    const int l_begin = nl * part / kParts, l_end = nl * (part + 1) / kParts;
    for (int l = l_begin; l < l_end; ++l) {
      const cv::Point2f& p = left_kp[l].pt;
      auto lo = std::lower_bound(ys.begin(), ys.end(), p.y - o.max_row_diff_px);
      auto hi = std::upper_bound(ys.begin(), ys.end(), p.y + o.max_row_diff_px);
      double d1 = std::numeric_limits<double>::max(), d2 = d1;
      int r1 = -1;
      for (auto it = lo; it != hi; ++it) {
        const int r = by_y[static_cast<size_t>(it - ys.begin())];
        const double disparity = p.x - right_kp[r].pt.x;
        if (disparity < d_min || disparity > d_max) continue;
        const double d = dist(l, r);
        if (d < best_l_dist[r]) {
          best_l_dist[r] = d;
          best_l_for_r[r] = l;
        }
        if (d < d1) {
          d2 = d1;
          d1 = d;
          r1 = r;
        } else if (d < d2) {
          d2 = d;
        }
      }
      if (r1 < 0 || d1 > max_dist) continue;
      if (d2 < std::numeric_limits<double>::max() && d1 > o.ratio * d2) continue;
      best_r[l] = r1;
      best_r_dist[l] = d1;
    }
  };
  InParallel([&] { match_half(0); }, [&] { match_half(1); });
  std::vector<int> best_l_for_r = std::move(part_best_l[0]);
  for (int part = 1; part < kParts; ++part) {
    for (int r = 0; r < nr; ++r) {
      if (part_best_dist[part][r] < part_best_dist[0][r]) {
        part_best_dist[0][r] = part_best_dist[part][r];
        best_l_for_r[r] = part_best_l[part][r];
      }
    }
  }

  for (int l = 0; l < nl; ++l) {
    const int r = best_r[l];
    if (r < 0) continue;
    if (o.mutual && best_l_for_r[r] != l) continue;
    const cv::Point2f pl = left_kp[l].pt, pr = right_kp[r].pt;
    out.left_px.push_back(pl);
    out.right_px.push_back(pr);
    out.size.push_back(left_kp[l].size);
    out.point_in_cam.push_back(Triangulate(pl, pr, rect));
    out.descriptors.push_back(left_desc.row(l));
    out.right_descriptors.push_back(right_desc.row(r));
    out.left_index.push_back(l);
    out.right_index.push_back(r);
  }
  return out;
}

StereoFeatures ComputeStereoFeatures(const cv::Mat& left, const cv::Mat& right,
                                     const RectifiedStereo& rect, const FeatureExtractor& extractor,
                                     const StereoMatchOptions& o, const cv::Rect& roi,
                                     StereoTimings* timings, bool defer_subpixel) {
  Stopwatch clock;
  std::vector<cv::KeyPoint> lk, rk;
  cv::Mat ldesc, rdesc;
  cv::Rect right_roi;
  if (roi.area() > 0) {
    // A right feature of a left one inside `roi` lies between the disparities of the depth
    // limits, plus the row tolerance and a few pixels for the descriptor's support.
    const double fb = rect.f * rect.baseline_m;
    const int d_max = static_cast<int>(std::ceil(fb / o.min_depth_m));
    const int d_min = std::max(0, static_cast<int>(std::floor(fb / o.max_depth_m)) - 4);
    const int pad_y = static_cast<int>(std::ceil(o.max_row_diff_px)) + 2;
    right_roi = cv::Rect(cv::Point(roi.x - d_max, roi.y - pad_y),
                         cv::Point(roi.x + roi.width - d_min, roi.y + roi.height + pad_y)) &
                cv::Rect(0, 0, right.cols, right.rows);
  }
  ExtractBoth(extractor, left, roi, right, right_roi, &lk, &ldesc, &rk, &rdesc);
  const double extract_ms = clock.ElapsedMs();
  clock.Restart();
  StereoFeatures out = MatchStereo(lk, ldesc, rk, rdesc, rect, o, extractor.norm_type());
  double refine_ms = 0;
  if (o.subpixel && IntegerDetector(extractor.options().detector()) && defer_subpixel) {
    out.refined.assign(out.size_pairs(), 0);
  } else if (o.subpixel && IntegerDetector(extractor.options().detector())) {
    // Only the kept pairs are refined (a fraction of the keypoints: cornerSubPix on every
    // keypoint cost as much as the stereo matching); pairs that leave the stereo constraints
    // after the refinement are dropped and the others triangulated again.
    Stopwatch refine_clock;
    RefinePairsSubpixel(left, right, rect, o, &out);
    refine_ms = refine_clock.ElapsedMs();
  }
  out.left_keypoints = std::move(lk);
  out.left_keypoint_descriptors = ldesc;
  out.right_keypoints = std::move(rk);
  out.right_keypoint_descriptors = rdesc;
  if (timings) {
    timings->features_ms = extract_ms + refine_ms;  // The refinement counts as feature work.
    timings->matching_ms = clock.ElapsedMs() - refine_ms;
  }
  return out;
}

void RefineStereoPairs(const cv::Mat& left, const cv::Mat& right, const RectifiedStereo& rect,
                       const StereoMatchOptions& o, const std::vector<int>& indices,
                       StereoFeatures* f, bool refine_disparity) {
  if (f->refined.empty()) return;
  std::vector<int> pending;
  std::vector<cv::Point2f> pl, pr;
  for (int i : indices) {
    if (i < 0 || i >= static_cast<int>(f->refined.size()) || f->refined[i]) continue;
    f->refined[i] = 1;
    pending.push_back(i);
    pl.push_back(f->left_px[i]);
    pr.push_back(f->right_px[i]);
  }
  if (pending.empty()) return;
  RefineSubpixel(left, &pl);
  RefineSubpixel(right, &pr);
  for (size_t k = 0; k < pending.size(); ++k) {
    float d;
    bool aligned = false;
    if (refine_disparity && RefineDisparity(left, right, pl[k], pr[k], &d)) {
      // Both corners locate the feature; the disparity places the right one relative to the left.
      pl[k].x = 0.5f * (pl[k].x + pr[k].x + d);
      pr[k].x = pl[k].x - d;
      aligned = true;
    }
    if (!WithinStereoLimits(pl[k], pr[k], rect, o)) continue;
    const int i = pending[k];
    if (aligned) f->refined[i] = 2;
    f->left_px[i] = pl[k];
    f->right_px[i] = pr[k];
    f->point_in_cam[i] = Triangulate(pl[k], pr[k], rect);
  }
}

}  // namespace aerograsp
