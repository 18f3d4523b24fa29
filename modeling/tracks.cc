#include "modeling/tracks.h"

#include <algorithm>
#include <numeric>
#include <unordered_map>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/features2d.hpp>

#include "io/options.h"

namespace aerograsp {

bool TrackOptions::Check(std::string* error) const { return CheckRegistered(*this, error); }

void TrackOptions::Register(OptionRegistry* r) {
  r->Add("tracks.ratio", &ratio, "Lowe ratio for frame-to-frame matching").Range(0.1, 1.0);
  r->Add("tracks.window", &window, "Match frames up to this many apart (1 = sequential only)")
      .Range(1, 10);
  r->Add("tracks.loop_frames", &loop_frames,
         "Loop closure: match the last N frames with the first N (0 = off)")
      .Range(0, 20);
  r->Add("tracks.ransac_reproj_px", &ransac_reproj_px, "PnP RANSAC threshold for pair checks, px")
      .Range(0.2, 20);
  r->Add("tracks.min_pair_inliers", &min_pair_inliers, "Fewest inliers for a frame pair to count")
      .Min(6);
  r->Add("tracks.min_track_frames", &min_track_frames,
         "Drop tracks seen in fewer frames (paper: k = 3)")
      .Range(2, 100);
}

StereoMotion MotionBetween(const StereoFeatures& a, int ka, const StereoFeatures& b, int kb) {
  const cv::Point2f& la = a.left_px[static_cast<size_t>(ka)];
  const cv::Point2f& lb = b.left_px[static_cast<size_t>(kb)];
  const float da = la.x - a.right_px[static_cast<size_t>(ka)].x;
  const float db = lb.x - b.right_px[static_cast<size_t>(kb)].x;
  return {std::hypot(la.x - lb.x, la.y - lb.y), std::abs(da - db)};
}

bool MatchFramePair(const FrameFeatures& fi, const FrameFeatures& fj, int i, int j,
                    const RectifiedStereo& rect, int norm_type, const TrackOptions& o,
                    PairMatches* out) {
  *out = PairMatches();
  out->i = i;
  out->j = j;
  const StereoFeatures& a = fi.stereo;
  const StereoFeatures& b = fj.stereo;
  if (a.size_pairs() < 6 || b.size_pairs() < 6) return false;

  cv::BFMatcher matcher(norm_type, false);
  std::vector<std::vector<cv::DMatch>> ab, ba;
  matcher.knnMatch(a.descriptors, b.descriptors, ab, 2);
  matcher.knnMatch(b.descriptors, a.descriptors, ba, 1);
  std::vector<std::pair<int, int>> candidates;
  for (const auto& m : ab) {
    if (m.empty()) continue;
    if (m.size() > 1 && m[0].distance > o.ratio * m[1].distance) continue;
    const int qi = m[0].queryIdx, tj = m[0].trainIdx;
    if (ba[static_cast<size_t>(tj)].empty() || ba[static_cast<size_t>(tj)][0].trainIdx != qi)
      continue;
    if (o.min_motion_px > 0) {
      const StereoMotion motion = MotionBetween(a, qi, b, tj);
      if (motion.left_px < o.min_motion_px && motion.disparity_px < o.min_motion_disparity_px)
        continue;
    }
    candidates.emplace_back(qi, tj);
  }
  if (static_cast<int>(candidates.size()) < o.min_pair_inliers) return false;

  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (const auto& [qi, tj] : candidates) {
    const Eigen::Vector3d& p = a.point_in_cam[static_cast<size_t>(qi)];
    object.emplace_back(p.x(), p.y(), p.z());
    image.emplace_back(b.left_px[static_cast<size_t>(tj)]);
  }
  const cv::Mat K(rect.K());
  cv::Mat rvec, tvec;
  std::vector<int> inliers;
  const bool ok =
      cv::solvePnPRansac(object, image, K, cv::noArray(), rvec, tvec, false, 300,
                         static_cast<float>(o.ransac_reproj_px), 0.999, inliers, cv::SOLVEPNP_AP3P);
  if (!ok || static_cast<int>(inliers.size()) < o.min_pair_inliers) return false;
  std::vector<cv::Point3d> in_obj;
  std::vector<cv::Point2d> in_img;
  for (int k : inliers) {
    in_obj.push_back(object[static_cast<size_t>(k)]);
    in_img.push_back(image[static_cast<size_t>(k)]);
  }
  cv::solvePnP(in_obj, in_img, K, cv::noArray(), rvec, tvec, true, cv::SOLVEPNP_ITERATIVE);

  cv::Matx33d Rcv;
  cv::Rodrigues(rvec, Rcv);
  Eigen::Matrix3d R;
  cv::cv2eigen(Rcv, R);
  const Eigen::Vector3d t(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  // Keep matches that reproject into both images of frame j.
  const double tol = o.ransac_reproj_px * 1.5;
  for (size_t k = 0; k < candidates.size(); ++k) {
    const auto [qi, tj] = candidates[k];
    const Eigen::Vector3d p = R * a.point_in_cam[static_cast<size_t>(qi)] + t;
    if (p.z() <= 0) continue;
    const cv::Point2f& ul = b.left_px[static_cast<size_t>(tj)];
    const cv::Point2f& ur = b.right_px[static_cast<size_t>(tj)];
    const double xl = rect.f * p.x() / p.z() + rect.cx, yl = rect.f * p.y() / p.z() + rect.cy;
    const double xr = rect.f * (p.x() - rect.baseline_m) / p.z() + rect.cx;
    if (std::hypot(xl - ul.x, yl - ul.y) > tol || std::hypot(xr - ur.x, yl - ur.y) > tol) continue;
    out->matches.emplace_back(qi, tj);
  }
  if (static_cast<int>(out->matches.size()) < o.min_pair_inliers) {
    out->matches.clear();
    return false;
  }
  out->j_from_i.linear() = R;
  out->j_from_i.translation() = t;
  return true;
}

std::map<std::pair<int, int>, std::vector<std::pair<int, int>>> CorrelateBackMatches(
    const std::vector<std::vector<std::pair<int, int>>>& sequential) {
  std::map<std::pair<int, int>, std::vector<std::pair<int, int>>> m;
  const int K = static_cast<int>(sequential.size()) + 1;  // Frames.
  std::vector<std::unordered_map<int, int>> next(sequential.size());
  for (size_t i = 0; i < sequential.size(); ++i) {
    m[{static_cast<int>(i), static_cast<int>(i) + 1}] = sequential[i];
    for (const auto& [a, b] : sequential[i]) next[i][a] = b;
  }
  for (int offset = 2; offset < K; ++offset) {
    for (int i = 0; i < K - offset; ++i) {
      const int j = i + offset;
      const auto& prev = m[{i, j - 1}];
      std::vector<std::pair<int, int>> out;
      const auto& step = next[static_cast<size_t>(j - 1)];
      for (const auto& [a, b] : prev) {
        auto it = step.find(b);
        if (it != step.end()) out.emplace_back(a, it->second);
      }
      if (!out.empty()) m[{i, j}] = std::move(out);
    }
  }
  return m;
}

namespace {

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int Find(int x) {
    while (parent[static_cast<size_t>(x)] != x) {
      parent[static_cast<size_t>(x)] = parent[static_cast<size_t>(parent[static_cast<size_t>(x)])];
      x = parent[static_cast<size_t>(x)];
    }
    return x;
  }
  void Union(int a, int b) {
    a = Find(a);
    b = Find(b);
    if (a != b) parent[static_cast<size_t>(std::max(a, b))] = std::min(a, b);
  }
};

}  // namespace

std::vector<Track> BuildTracks(const std::vector<FrameFeatures>& frames,
                               const std::vector<PairMatches>& pairs, int min_track_frames,
                               TrackStats* stats) {
  std::vector<int> offset(frames.size() + 1, 0);
  for (size_t f = 0; f < frames.size(); ++f) {
    offset[f + 1] = offset[f] + static_cast<int>(frames[f].stereo.size_pairs());
  }
  UnionFind uf(static_cast<size_t>(offset.back()));
  for (const PairMatches& p : pairs) {
    for (const auto& [a, b] : p.matches)
      uf.Union(offset[static_cast<size_t>(p.i)] + a, offset[static_cast<size_t>(p.j)] + b);
  }
  std::map<int, Track> by_root;
  for (size_t f = 0; f < frames.size(); ++f) {
    for (int k = 0; k < static_cast<int>(frames[f].stereo.size_pairs()); ++k) {
      by_root[uf.Find(offset[f] + k)].observations.emplace_back(static_cast<int>(f), k);
    }
  }
  TrackStats s;
  std::vector<Track> tracks;
  for (auto& [root, track] : by_root) {
    if (track.observations.size() < 2) continue;
    ++s.num_tracks_raw;
    bool consistent = true;
    for (size_t k = 1; k < track.observations.size(); ++k) {
      if (track.observations[k].first == track.observations[k - 1].first) consistent = false;
    }
    if (!consistent) {
      ++s.num_inconsistent;
      continue;
    }
    if (static_cast<int>(track.observations.size()) < min_track_frames) {
      ++s.num_short;
      continue;
    }
    tracks.push_back(std::move(track));
  }
  s.num_tracks = static_cast<int>(tracks.size());
  if (stats) {
    const int correlated = stats->num_correlated_matches;
    *stats = s;
    stats->num_correlated_matches = correlated;
  }
  return tracks;
}

}  // namespace aerograsp
