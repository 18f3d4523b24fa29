#include "modeling/scene_motion.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <unordered_map>

#include <opencv2/imgproc.hpp>

#include "io/capture.h"
#include "io/error.h"
#include "io/numeric.h"
#include "io/options.h"
#include "io/progress.h"
#include "modeling/object_motion.h"
#include "modeling/parallel.h"

namespace aerograsp {
namespace {

// Stable features of one frame bucketed by left pixel, for radius look-ups.
class PixelGrid {
 public:
  PixelGrid(const StereoFeatures& s, double cell) : s_(s), cell_(cell) {
    for (size_t k = 0; k < s.size_pairs(); ++k)
      cells_[Key(s.left_px[k].x, s.left_px[k].y)].push_back(static_cast<int>(k));
  }

  // Index of the feature nearest to feature `k` of `query` within `radius` in the left image,
  // whose disparity differs by at most `disparity_tol` and whose descriptor distance is at most
  // `max_distance`; -1 when none.
  int FindStatic(const StereoFeatures& query, int k, double radius, double disparity_tol,
                 double max_distance, int norm_type) const {
    int best = -1;
    double best_d = radius;
    const cv::Point2f& q = query.left_px[static_cast<size_t>(k)];
    const int cx = Cell(q.x), cy = Cell(q.y);
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        const auto it = cells_.find(Pack(cx + dx, cy + dy));
        if (it == cells_.end()) continue;
        for (int j : it->second) {
          const StereoMotion motion = MotionBetween(query, k, s_, j);
          if (motion.left_px > best_d || motion.disparity_px > disparity_tol) continue;
          if (DescriptorDistance(query.descriptors.row(k), s_.descriptors.row(j), norm_type) >
              max_distance)
            continue;
          best_d = motion.left_px;
          best = j;
        }
      }
    }
    return best;
  }

 private:
  int Cell(float v) const { return static_cast<int>(std::floor(v / cell_)); }
  static int64_t Pack(int x, int y) {
    return (static_cast<int64_t>(x) << 32) ^ static_cast<uint32_t>(y);
  }
  int64_t Key(float x, float y) const { return Pack(Cell(x), Cell(y)); }

  const StereoFeatures& s_;
  double cell_;
  std::unordered_map<int64_t, std::vector<int>> cells_;
};

// Fraction of the strong-gradient pixels of `a` that `b` keeps: the same normalised grey level,
// gradient and 5x5 neighbourhood.
double StillEdgeFraction(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty() || a.size() != b.size()) return 0;
  auto normalised = [](const cv::Mat& image) {
    cv::Mat f;
    image.convertTo(f, CV_32F);
    cv::Scalar mean, sd;
    cv::meanStdDev(f, mean, sd);
    return cv::Mat((f - mean[0]) / std::max(1.0, sd[0]));
  };
  const cv::Mat fa = normalised(a), fb = normalised(b);
  cv::Mat ax, ay, bx, by, diff, local_diff;
  cv::Sobel(fa, ax, CV_32F, 1, 0);
  cv::Sobel(fa, ay, CV_32F, 0, 1);
  cv::Sobel(fb, bx, CV_32F, 1, 0);
  cv::Sobel(fb, by, CV_32F, 0, 1);
  diff = cv::abs(fa - fb);
  cv::blur(diff, local_diff, cv::Size(5, 5));
  int strong = 0, still = 0;
  for (int y = 2; y + 2 < a.rows; ++y) {
    for (int x = 2; x + 2 < a.cols; ++x) {
      const float gx = ax.at<float>(y, x), gy = ay.at<float>(y, x);
      const float g = std::hypot(gx, gy);
      if (g < 1.0f) continue;
      ++strong;
      const float change = std::hypot(gx - bx.at<float>(y, x), gy - by.at<float>(y, x));
      still +=
          diff.at<float>(y, x) < 0.15f && local_diff.at<float>(y, x) < 0.15f && change < 0.3f * g;
    }
  }
  return strong ? double(still) / strong : 0.0;
}

// Grey left image of capture frame `index`, 160 px wide (the size of the frames' thumbnails).
cv::Mat LeftThumbnail(const Capture& capture, int index) {
  const cv::Mat left = capture.Read(static_cast<size_t>(index)).left;
  cv::Mat grey, small;
  if (left.channels() == 3) {
    cv::cvtColor(left, grey, cv::COLOR_BGR2GRAY);
  } else {
    grey = left;
  }
  cv::resize(grey, small, cv::Size(160, std::max(1, 160 * grey.rows / grey.cols)), 0, 0,
             cv::INTER_AREA);
  return small;
}

}  // namespace

bool SceneOptions::Check(std::string* error) const {
  if (!CheckRegistered(*this, error)) return false;
  if (min_static_probes > probes) {
    if (error) *error = "scene.min_static_probes must not exceed scene.probes";
    return false;
  }
  return true;
}

void SceneOptions::Register(OptionRegistry* r) {
  r->AddChoice("scene.mode", &mode,
               "Kind of capture: the rig moves around a still object, or the object moves before "
               "a still rig (turntable, by hand); auto decides from the static features");
  r->Add("scene.probes", &probes, "Probe frames spread over the capture for the static test")
      .Range(2, 100);
  r->Add("scene.probe_gap", &probe_gap, "Probe frames this close to the tested frame are not used")
      .Range(0, 1000);
  r->Add("scene.static_px", &static_px, "Largest pixel change of a static feature, px")
      .Range(0.1, 20);
  r->Add("scene.static_disparity_px", &static_disparity_px,
         "Largest disparity change of a static feature, px")
      .Range(0.1, 20);
  r->Add("scene.min_static_probes", &min_static_probes,
         "A static feature recurs in at least this many probe frames")
      .Range(1, 100);
  r->Add("scene.min_static_fraction", &min_static_fraction,
         "... and in at least this fraction of them")
      .Range(0, 1);
  r->Add("scene.moving_fraction", &moving_fraction,
         "auto: the object moves when at least this fraction of the features is static")
      .Range(0, 1);
  r->Add("scene.moving_edge_fraction", &moving_edge_fraction,
         "auto: ... or when at least this fraction of the image edges stays still")
      .Range(0, 1);
  r->Add("scene.in_view_edge_fraction", &in_view_edge_fraction,
         "auto: ... or when at least this fraction of the edges stays still and the object moves "
         "in view")
      .Range(0, 1);
  r->Add("scene.in_view_motion_fraction", &in_view_motion_fraction,
         "auto: the object moves in view when this fraction of the features reappears moved, "
         "under one rigid motion, in frames half the capture apart")
      .Range(0, 1);
  r->Add("scene.in_view_max_turn_deg", &in_view_max_turn_deg,
         "auto: ... turning at most this much (the object keeps facing the rig), deg")
      .Range(0.1, 180);
}

struct StaticFeatureTest::Impl {
  std::vector<FrameFeatures> probes;
  std::vector<int> positions;
  std::vector<std::unique_ptr<PixelGrid>> grids;
  int norm_type = 0;
  SceneOptions options;
};

StaticFeatureTest::StaticFeatureTest(const std::vector<FrameFeatures>& probes,
                                     std::vector<int> positions, int norm_type,
                                     const SceneOptions& options)
    : impl_(std::make_unique<Impl>()) {
  impl_->probes = probes;
  impl_->positions = std::move(positions);
  impl_->norm_type = norm_type;
  impl_->options = options;
  for (const auto& p : impl_->probes)
    impl_->grids.push_back(std::make_unique<PixelGrid>(p.stereo, 4.0));
}

StaticFeatureTest::~StaticFeatureTest() = default;

std::vector<char> StaticFeatureTest::Flags(const FrameFeatures& frame, int position) const {
  const SceneOptions& options = impl_->options;
  const StereoFeatures& s = frame.stereo;
  std::vector<char> flags(s.size_pairs(), 0);
  std::vector<const PixelGrid*> eligible;
  for (size_t q = 0; q < impl_->positions.size(); ++q) {
    if (std::abs(impl_->positions[q] - position) > options.probe_gap)
      eligible.push_back(impl_->grids[q].get());
  }
  const int need =
      std::max(options.min_static_probes,
               static_cast<int>(std::ceil(options.min_static_fraction * eligible.size())));
  if (static_cast<int>(eligible.size()) < need) return flags;
  const double max_distance = impl_->norm_type == cv::NORM_HAMMING ? 64.0 : 0.5;
  for (size_t k = 0; k < s.size_pairs(); ++k) {
    int hits = 0;
    for (size_t q = 0; q < eligible.size() && hits < need; ++q) {
      // Stop early once the remaining probes cannot reach `need`.
      if (hits + static_cast<int>(eligible.size() - q) < need) break;
      hits +=
          eligible[q]->FindStatic(s, static_cast<int>(k), options.static_px,
                                  options.static_disparity_px, max_distance, impl_->norm_type) >= 0;
    }
    flags[k] = hits >= need;
  }
  return flags;
}

std::vector<int> SpreadPositions(int n, int count) {
  count = std::min(count, n);
  std::vector<int> positions;
  for (int p = 0; p < count; ++p) {
    const int f =
        static_cast<int>(std::lround((n - 1) * (count > 1 ? double(p) / (count - 1) : 0.0)));
    if (positions.empty() || positions.back() != f) positions.push_back(f);
  }
  return positions;
}

SceneReport AnalyseScene(const std::vector<FrameFeatures>& frames, int norm_type,
                         const SceneOptions& options, int threads, Progress* progress,
                         const Capture* capture, const std::vector<int>* frame_indices) {
  SceneReport report;
  const int n = static_cast<int>(frames.size());
  report.is_static.resize(frames.size());
  for (size_t f = 0; f < frames.size(); ++f) {
    report.is_static[f].assign(frames[f].stereo.size_pairs(), 0);
    report.features_total += static_cast<int>(frames[f].stereo.size_pairs());
  }
  if (options.mode == SceneMode::kStaticObject || n < 3) {
    report.scene = options.mode == SceneMode::kMovingObject ? SceneMode::kMovingObject
                                                            : SceneMode::kStaticObject;
    report.decided_automatically = options.mode == SceneMode::kAuto;
    return report;
  }
  const std::vector<int> probes = SpreadPositions(n, options.probes);
  std::vector<FrameFeatures> probe_frames;
  for (int f : probes) probe_frames.push_back(frames[static_cast<size_t>(f)]);
  const StaticFeatureTest test(probe_frames, probes, norm_type, options);
  BeginStage(progress, "scene", frames.size());
  ParallelFor(frames.size(), threads, progress, [&](size_t f, int) {
    report.is_static[f] = test.Flags(frames[f], static_cast<int>(f));
  });
  for (const auto& v : report.is_static)
    report.features_static += static_cast<int>(std::count(v.begin(), v.end(), 1));
  report.static_fraction =
      report.features_total ? double(report.features_static) / report.features_total : 0.0;
  // Pairs of frames far apart (the first half against the second): still edges, on the cameras'
  // whole left images when the capture is given, and the motion of what moved.
  std::vector<std::pair<int, int>> pairs;
  for (int k = 0; k < n / 2; k += std::max(1, n / 16)) pairs.emplace_back(k, k + n / 2);
  report.edges_from_full_view = capture && frame_indices && frame_indices->size() == frames.size();
  std::map<int, cv::Mat> full_view;
  if (report.edges_from_full_view) {
    for (const auto& [a, b] : pairs) {
      full_view[a] = cv::Mat();
      full_view[b] = cv::Mat();
    }
    for (auto& [f, image] : full_view)
      image = LeftThumbnail(*capture, (*frame_indices)[static_cast<size_t>(f)]);
  }
  std::vector<double> still(pairs.size()), in_view(pairs.size());
  ObjectMotionOptions motion_options;
  motion_options.still_px = options.static_px;
  motion_options.still_disparity_px = options.static_disparity_px;
  motion_options.max_turn_deg = options.in_view_max_turn_deg;
  ParallelFor(pairs.size(), threads, nullptr, [&](size_t k, int) {
    const auto [a, b] = pairs[k];
    still[k] = report.edges_from_full_view
                   ? StillEdgeFraction(full_view.at(a), full_view.at(b))
                   : StillEdgeFraction(frames[static_cast<size_t>(a)].thumbnail,
                                       frames[static_cast<size_t>(b)].thumbnail);
    const StereoFeatures& fa = frames[static_cast<size_t>(a)].stereo;
    const StereoFeatures& fb = frames[static_cast<size_t>(b)].stereo;
    const ObjectMotion m = FindObjectMotion(fa, fb, norm_type, motion_options);
    const size_t fewer = std::min(fa.size_pairs(), fb.size_pairs());
    if (fewer > 0 && m.median_shift_px >= 3 * options.static_px) {
      in_view[k] = double(m.inliers.size()) / static_cast<double>(fewer);
    }
  });
  report.static_edge_fraction = Median(still);
  report.in_view_motion_fraction = Median(in_view);
  if (options.mode == SceneMode::kAuto) {
    const bool room = report.static_fraction >= options.moving_fraction ||
                      report.static_edge_fraction >= options.moving_edge_fraction;
    const bool in_view_motion = report.static_edge_fraction >= options.in_view_edge_fraction &&
                                report.in_view_motion_fraction >= options.in_view_motion_fraction;
    report.scene = room || in_view_motion ? SceneMode::kMovingObject : SceneMode::kStaticObject;
  } else {
    report.scene = options.mode;
    report.decided_automatically = false;
  }
  return report;
}

void KeepFeatures(FrameFeatures* frame, const std::vector<char>& keep) {
  StereoFeatures& s = frame->stereo;
  if (keep.size() != s.size_pairs())
    throw Error("KeepFeatures: mask size does not match the features");
  auto filter = [&](auto& v) {
    if (v.size() != keep.size()) return;
    size_t out = 0;
    for (size_t k = 0; k < keep.size(); ++k) {
      if (keep[k]) v[out++] = v[k];
    }
    v.resize(out);
  };
  auto filter_rows = [&](cv::Mat& m) {
    if (m.rows != static_cast<int>(keep.size())) return;
    cv::Mat kept;
    for (size_t k = 0; k < keep.size(); ++k) {
      if (keep[k]) kept.push_back(m.row(static_cast<int>(k)));
    }
    if (kept.empty()) kept = cv::Mat(0, m.cols, m.type());
    m = kept;
  };
  filter(s.left_px);
  filter(s.right_px);
  filter(s.size);
  filter(s.point_in_cam);
  filter(s.left_index);
  filter(s.right_index);
  filter(s.refined);
  filter(frame->colors);
  filter_rows(s.descriptors);
  filter_rows(s.right_descriptors);
}

}  // namespace aerograsp
