#include "modeling/build_stages.h"

#include <algorithm>
#include <ctime>
#include <filesystem>

#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include "io/error.h"
#include "io/image_file.h"
#include "io/options.h"
#include "io/progress.h"
#include "modeling/build.h"
#include "modeling/parallel.h"

namespace aerograsp {
namespace {

std::array<uint8_t, 3> SampleRgb(const cv::Mat& bgr, const cv::Point2f& p) {
  const int x = std::clamp(cvRound(p.x), 0, bgr.cols - 1),
            y = std::clamp(cvRound(p.y), 0, bgr.rows - 1);
  if (bgr.channels() == 1) {
    const uint8_t g = bgr.at<uint8_t>(y, x);
    return {g, g, g};
  }
  const cv::Vec3b c = bgr.at<cv::Vec3b>(y, x);
  return {c[2], c[1], c[0]};
}

// A mask rectified like its image: nearest neighbour, outside the source = ignore.
cv::Mat RectifyMask(const cv::Mat& mask, const cv::Mat& map_x, const cv::Mat& map_y) {
  cv::Mat out;
  cv::remap(mask, out, map_x, map_y, cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(0));
  return out;
}

bool MaskAllows(const cv::Mat& mask, const cv::Point2f& p) {
  if (mask.empty()) return true;
  const int x = cvRound(p.x), y = cvRound(p.y);
  if (x < 0 || y < 0 || x >= mask.cols || y >= mask.rows) return false;
  return mask.at<uint8_t>(y, x) != 0;
}

// Medoid descriptor of a track plus up to max-1 more that differ a lot from those chosen.
std::vector<int> RepresentativeDescriptors(const std::vector<cv::Mat>& d, int norm_type,
                                           int max_keep) {
  const size_t n = d.size();
  std::vector<std::vector<double>> dist(n, std::vector<double>(n, 0));
  for (size_t a = 0; a < n; ++a)
    for (size_t b = a + 1; b < n; ++b)
      dist[a][b] = dist[b][a] = DescriptorDistance(d[a], d[b], norm_type);
  size_t medoid = 0;
  double best = std::numeric_limits<double>::max();
  for (size_t a = 0; a < n; ++a) {
    double s = 0;
    for (size_t b = 0; b < n; ++b) s += dist[a][b];
    if (s < best) {
      best = s;
      medoid = a;
    }
  }
  std::vector<int> keep = {static_cast<int>(medoid)};
  const double far = norm_type == cv::NORM_HAMMING ? 0.2 * d[0].cols * 8 : 0.4;
  while (static_cast<int>(keep.size()) < max_keep) {
    int cand = -1;
    double cand_d = far;
    for (size_t a = 0; a < n; ++a) {
      double nearest = std::numeric_limits<double>::max();
      for (int k : keep) nearest = std::min(nearest, dist[a][static_cast<size_t>(k)]);
      if (nearest > cand_d) {
        cand_d = nearest;
        cand = static_cast<int>(a);
      }
    }
    if (cand < 0) break;
    keep.push_back(cand);
  }
  return keep;
}

std::string UtcNow() {
  const std::time_t now = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  return buf;
}

}  // namespace

double BuildSummary::Seconds(const std::string& stage) const {
  for (const auto& [name, seconds] : time_s)
    if (name == stage) return seconds;
  return 0.0;
}

nlohmann::json BuildSummary::ToJson() const {
  nlohmann::json j;
  j["frames_total"] = features.frames_total;
  j["frames_used"] = features.frames_used;
  j["features_per_frame"] = {{"left", features.left_per_frame},
                             {"right", features.right_per_frame}};
  j["stable_features"] = {{"total", features.stable_total},
                          {"per_frame", features.stable_per_frame}};
  j["masks"] = {{"frames", features.frames_masked}, {"features_removed", features.features_masked}};
  j["keyframes"] = keyframes.ToJson();
  j["keyframes"]["frames_extracted"] = features.frames_extracted;
  j["scene"] = {{"kind", ChoiceName(scene.scene)},
                {"decided", scene.decided_automatically ? "auto" : "set"},
                {"static_features", scene.features_static},
                {"static_fraction", scene.static_fraction},
                {"static_edge_fraction", scene.static_edge_fraction},
                {"in_view_motion_fraction", scene.in_view_motion_fraction}};
  j["pairs"] = {{"tried", matching.tried},
                {"verified", matching.verified},
                {"sequential", matching.sequential},
                {"loop", matching.loop}};
  j["frames_registered"] = tracks.frames_registered;
  j["tracks"] = {{"connected", tracks.stats.num_tracks_raw},
                 {"inconsistent", tracks.stats.num_inconsistent},
                 {"shorter_than_k", tracks.stats.num_short},
                 {"kept", tracks.stats.num_tracks},
                 {"k", tracks.k},
                 {"correlated_matches", tracks.stats.num_correlated_matches}};
  j["backend"] = {{"name", adjustment.backend}, {"report", adjustment.backend_report}};
  const BundleReport& ba = adjustment.report;
  j["bundle_adjustment"] = {{"mode", adjustment.mode},
                            {"rms_before_px", ba.rms_before_px},
                            {"rms_after_px", ba.rms_after_px},
                            {"iterations", ba.iterations},
                            {"observations", ba.num_observations},
                            {"removed_observations", ba.removed_observations},
                            {"termination", ba.termination},
                            {"points_dropped_for_error", adjustment.points_dropped_for_error}};
  j["scale"] = {{"stereo_rig", scale.stereo_rig ? nlohmann::json(1.0) : nlohmann::json(nullptr)},
                {"svd_fit", scale.svd_fit},
                {"svd_fit_frame", scale.svd_fit_frame},
                {"svd_fit_score_mm", scale.svd_fit_score_mm}};
  j["segmentation"] = {{"mode", segmentation.mode},
                       {"up_from", segmentation.up_from},
                       {"support_plane_points", segmentation.support_plane_points},
                       {"points_before", segmentation.points_before},
                       {"points_kept", segmentation.points_kept}};
  j["quality"] = quality.ToJson();
  j["points"] = model.points;
  j["descriptors"] = model.descriptors;
  j["bbox_mm"] = {model.bbox_mm.x(), model.bbox_mm.y(), model.bbox_mm.z()};
  nlohmann::json t = nlohmann::json::object();
  for (const auto& [stage, seconds] : time_s) t[stage] = seconds;
  j["time_s"] = t;
  return j;
}

// --- features -----------------------------------------------------------------------------------

FrameExtractor::FrameExtractor(const Capture& capture, std::vector<int> candidates,
                               const BuildOptions& options, int threads, Progress* progress)
    : capture_(capture),
      candidates_(std::move(candidates)),
      options_(options),
      threads_(threads),
      progress_(progress),
      rect_(RectifiedStereo::Compute(capture.calibration())),
      norm_type_(FeatureExtractor(options.features).norm_type()),
      extractors_(static_cast<size_t>(threads)) {}

FrameExtractor::~FrameExtractor() = default;

FrameExtractor::Extracted FrameExtractor::ExtractOne(int position,
                                                     FeatureExtractor* extractor) const {
  const StereoFrame frame =
      capture_.Read(static_cast<size_t>(candidates_[static_cast<size_t>(position)]));
  cv::Mat left_rect, right_rect;
  rect_.Rectify(frame.left, frame.right, &left_rect, &right_rect);
  const cv::Mat left_gray = Gray(left_rect), right_gray = Gray(right_rect);
  Extracted out;
  FrameFeatures& f = out.features;
  f.name = frame.name;
  f.stereo = ComputeStereoFeatures(left_gray, right_gray, rect_, *extractor, options_.stereo);
  f.stereo.left_keypoints.clear();
  for (const auto& p : f.stereo.left_px) f.colors.push_back(SampleRgb(left_rect, p));
  cv::resize(left_gray, f.thumbnail,
             cv::Size(160, std::max(1, 160 * left_gray.rows / left_gray.cols)), 0, 0,
             cv::INTER_AREA);
  if (!frame.left_mask.empty() || !frame.right_mask.empty()) {
    out.masked = true;
    const cv::Mat lm = frame.left_mask.empty()
                           ? cv::Mat()
                           : RectifyMask(frame.left_mask, rect_.map_left_x, rect_.map_left_y);
    const cv::Mat rm = frame.right_mask.empty()
                           ? cv::Mat()
                           : RectifyMask(frame.right_mask, rect_.map_right_x, rect_.map_right_y);
    std::vector<char> keep(f.stereo.size_pairs());
    for (size_t k = 0; k < keep.size(); ++k) {
      keep[k] = MaskAllows(lm, f.stereo.left_px[k]) && MaskAllows(rm, f.stereo.right_px[k]);
      out.removed_by_mask += !keep[k];
    }
    KeepFeatures(&f, keep);
  }
  ApplyStaticTest(position, &out);
  return out;
}

void FrameExtractor::ApplyStaticTest(int position, Extracted* e) const {
  if (!static_test_) return;
  std::vector<char> keep = static_test_->Flags(e->features, position);
  for (auto& k : keep) k = !k;
  e->moving = std::make_unique<FrameFeatures>(e->features);
  KeepFeatures(e->moving.get(), keep);
}

void FrameExtractor::RemoveStatic(std::shared_ptr<const StaticFeatureTest> test) {
  static_test_ = std::move(test);
  for (auto& [position, e] : frames_) ApplyStaticTest(position, &e);
}

void FrameExtractor::Extract(const std::vector<int>& todo, Progress* bar) {
  std::vector<Extracted> out(todo.size());
  // Cancellation is checked between frames.
  ParallelFor(todo.size(), threads_, bar, [&](size_t k, int worker) {
    CheckCancelled(progress_);
    auto& local = extractors_[static_cast<size_t>(worker)];
    if (!local) local = std::make_unique<FeatureExtractor>(options_.features);
    out[k] = ExtractOne(todo[k], local.get());
  });
  for (size_t k = 0; k < todo.size(); ++k) frames_[todo[k]] = std::move(out[k]);
}

void FrameExtractor::Prepare(const std::vector<int>& positions) {
  std::vector<int> todo;
  for (int p : positions) {
    if (p < 0 || p >= size())
      throw Error("FrameExtractor: no frame at position " + std::to_string(p));
    if (!frames_.count(p) && std::find(todo.begin(), todo.end(), p) == todo.end())
      todo.push_back(p);
  }
  Extract(todo, nullptr);  // The stage's bar belongs to the caller.
}

void FrameExtractor::PrepareAll() {
  std::vector<int> todo;
  for (int p = 0; p < size(); ++p)
    if (!frames_.count(p)) todo.push_back(p);
  BeginStage(progress_, "features", todo.size());
  Extract(todo, progress_);
}

const FrameFeatures& FrameExtractor::Frame(int position) {
  if (!frames_.count(position)) Prepare({position});
  const Extracted& e = frames_.at(position);
  return e.moving ? *e.moving : e.features;
}

FrameSet FrameExtractor::Take(const std::vector<int>& positions, FeatureStageSummary* summary) {
  Prepare(positions);
  FeatureStageSummary s;
  s.frames_total = static_cast<int>(capture_.size());
  s.frames_candidate = size();
  s.frames_extracted = extracted();
  FrameSet set;
  set.capture_path = capture_.path();
  set.rect = rect_;
  set.norm_type = norm_type_;
  size_t left = 0, right = 0;
  for (int p : positions) {
    Extracted& e = frames_.at(p);
    s.frames_masked += e.masked;
    s.features_masked += e.removed_by_mask;
    left += static_cast<size_t>(e.features.stereo.num_left);
    right += static_cast<size_t>(e.features.stereo.num_right);
    s.stable_total += static_cast<int>(e.features.stereo.size_pairs());
    set.indices.push_back(candidates_[static_cast<size_t>(p)]);
    set.frames.push_back(std::move(e.features));
  }
  frames_.clear();
  s.frames_used = static_cast<int>(set.frames.size());
  const double n = std::max<size_t>(1, set.frames.size());
  s.left_per_frame = left / n;
  s.right_per_frame = right / n;
  s.stable_per_frame = s.stable_total / n;
  if (summary) *summary = s;
  return set;
}

// --- scene --------------------------------------------------------------------------------------

TrackOptions MatchOptionsFor(SceneMode scene, const BuildOptions& options) {
  TrackOptions t = options.tracks;
  if (scene == SceneMode::kMovingObject) {
    t.min_motion_px = options.scene.static_px;
    t.min_motion_disparity_px = options.scene.static_disparity_px;
  }
  return t;
}

void RemoveStaticFeatures(const SceneReport& scene, const BuildOptions& options, FrameSet* set) {
  if (scene.scene != SceneMode::kMovingObject) return;
  size_t moving = 0;
  for (size_t f = 0; f < set->frames.size(); ++f) {
    std::vector<char> keep(scene.is_static[f].size());
    for (size_t k = 0; k < keep.size(); ++k) keep[k] = !scene.is_static[f][k];
    KeepFeatures(&set->frames[f], keep);
    moving += set->frames[f].stereo.size_pairs();
  }
  if (static_cast<int>(moving) < options.min_stable_features) {
    throw Error(set->capture_path + ": moving-object capture, but " +
                std::to_string(scene.features_static) + " of " +
                std::to_string(scene.features_total) + " features are static and only " +
                std::to_string(moving) + " move (need " +
                std::to_string(options.min_stable_features) +
                "): nothing moves before the still rig; to model a still scene from a still camera "
                "set --scene.mode static-object");
  }
}

// --- matching -----------------------------------------------------------------------------------

std::vector<PairMatches> MatchFrames(const FrameSet& set, const TrackOptions& options, int threads,
                                     Progress* progress, MatchingSummary* summary) {
  const int n = static_cast<int>(set.frames.size());
  std::vector<std::pair<int, int>> todo;
  for (int i = 0; i + 1 < n; ++i)
    for (int w = 1; w <= options.window && i + w < n; ++w) todo.emplace_back(i, i + w);
  const int loop = std::min(options.loop_frames, n / 3);
  for (int a = n - loop; a < n; ++a)
    for (int b = 0; b < loop; ++b)
      if (a - b > options.window) todo.emplace_back(b, a);
  std::vector<PairMatches> results(todo.size());
  std::vector<char> ok(todo.size(), 0);
  BeginStage(progress, "matching", todo.size());
  ParallelFor(todo.size(), threads, progress, [&](size_t k, int) {
    const auto [i, j] = todo[k];
    ok[k] = MatchFramePair(set.frames[static_cast<size_t>(i)], set.frames[static_cast<size_t>(j)],
                           i, j, set.rect, set.norm_type, options, &results[k]);
    results[k].loop = j - i > options.window;
  });
  std::vector<PairMatches> pairs;
  MatchingSummary s;
  s.tried = static_cast<int>(todo.size());
  for (size_t k = 0; k < todo.size(); ++k) {
    if (!ok[k]) continue;
    s.sequential += results[k].j == results[k].i + 1;
    s.loop += results[k].loop;
    pairs.push_back(std::move(results[k]));
  }
  s.verified = static_cast<int>(pairs.size());
  if (summary) *summary = s;
  return pairs;
}

// --- tracks -------------------------------------------------------------------------------------

LinkedFrames LinkTracks(const FrameSet& set, const std::vector<PairMatches>& pairs,
                        const TrackOptions& options, SceneMode scene, Progress* progress,
                        TrackStageSummary* summary) {
  BeginStage(progress, "tracks", 0);
  const int n = static_cast<int>(set.frames.size());
  LinkedFrames linked;
  linked.left_rect_from_world.assign(set.frames.size(), Rigid3::Identity());
  linked.registered.assign(set.frames.size(), 0);
  linked.registered[0] = 1;
  // Each frame's initial pose chained from the nearest verified earlier frame.
  for (int j = 1; j < n; ++j) {
    for (int back = 1; back <= options.window && !linked.registered[static_cast<size_t>(j)];
         ++back) {
      for (const auto& p : pairs) {
        if (p.j == j && p.i == j - back && linked.registered[static_cast<size_t>(p.i)]) {
          linked.left_rect_from_world[static_cast<size_t>(j)] =
              p.j_from_i * linked.left_rect_from_world[static_cast<size_t>(p.i)];
          linked.registered[static_cast<size_t>(j)] = 1;
          break;
        }
      }
    }
  }
  TrackStageSummary s;
  s.k = options.min_track_frames;
  for (int j = 0; j < n; ++j) {
    if (!linked.registered[static_cast<size_t>(j)])
      s.unlinked_frames.push_back(set.frames[static_cast<size_t>(j)].name);
  }
  if (!s.unlinked_frames.empty()) {
    std::string names;
    for (const auto& name : s.unlinked_frames) names += (names.empty() ? "" : ", ") + name;
    Message(progress,
            "warning: " + std::to_string(s.unlinked_frames.size()) +
                " frame(s) could not be linked to the previous ones and are left out: " + names);
  }
  std::vector<PairMatches> kept;
  std::vector<std::vector<std::pair<int, int>>> sequential(set.frames.size() - 1);
  for (const auto& p : pairs) {
    if (!linked.registered[static_cast<size_t>(p.i)] ||
        !linked.registered[static_cast<size_t>(p.j)])
      continue;
    if (p.j == p.i + 1) sequential[static_cast<size_t>(p.i)] = p.matches;
    kept.push_back(p);
  }
  for (const auto& [key, m] : CorrelateBackMatches(sequential)) {
    s.stats.num_correlated_matches += static_cast<int>(m.size());
  }
  linked.tracks = BuildTracks(set.frames, kept, options.min_track_frames, &s.stats);
  s.frames_registered = n - static_cast<int>(s.unlinked_frames.size());
  if (summary) *summary = s;
  if (linked.tracks.size() < 20) {
    throw Error(
        set.capture_path + ": only " + std::to_string(linked.tracks.size()) +
        " tracks seen in at least " + std::to_string(options.min_track_frames) +
        " frames; the frames overlap too little or the object needs more texture" +
        (scene == SceneMode::kMovingObject
             ? std::string(" (moving-object capture: matches that did not move were dropped; "
                           "a still camera over a still scene needs --scene.mode static-object)")
             : std::string()));
  }
  return linked;
}

// --- adjustment ---------------------------------------------------------------------------------

AdjustedPoints AdjustAndScale(const Capture& capture, const FrameSet& set, LinkedFrames* linked,
                              const BuildOptions& options, Progress* progress,
                              AdjustmentSummary* adjustment, ScaleSummary* scale) {
  BeginStage(progress, "bundle adjustment", 0);
  const auto& frames = set.frames;
  const auto& tracks = linked->tracks;
  AdjustedPoints out;
  BundleProblem& problem = out.problem;
  problem.f = set.rect.f;
  problem.cx = set.rect.cx;
  problem.cy = set.rect.cy;
  problem.baseline_m = set.rect.baseline_m;
  problem.left_rect_from_world = linked->left_rect_from_world;
  std::vector<std::vector<std::pair<int, Eigen::Vector3d>>> stereo_points(frames.size());
  // Keypoints found at a coarser scale are localised less precisely: their observations are
  // weighted by the finest keypoint size of the capture over their own.
  std::vector<float> sizes;
  for (const auto& fr : frames)
    sizes.insert(sizes.end(), fr.stereo.size.begin(), fr.stereo.size.end());
  std::nth_element(sizes.begin(), sizes.begin() + sizes.size() / 20, sizes.end());
  const double size_ref = std::max(1.0f, sizes[sizes.size() / 20]);
  for (size_t t = 0; t < tracks.size(); ++t) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const auto& [f, k] : tracks[t].observations) {
      const StereoFeatures& s = frames[static_cast<size_t>(f)].stereo;
      const size_t ks = static_cast<size_t>(k);
      sum += linked->left_rect_from_world[static_cast<size_t>(f)].inverse() * s.point_in_cam[ks];
      const double sigma = std::max(1.0, s.size[ks] / size_ref);
      problem.observations.push_back(
          {f, static_cast<int>(t), 0, s.left_px[ks].x, s.left_px[ks].y, sigma});
      problem.observations.push_back(
          {f, static_cast<int>(t), 1, s.right_px[ks].x, s.right_px[ks].y, sigma});
      stereo_points[static_cast<size_t>(f)].emplace_back(static_cast<int>(t), s.point_in_cam[ks]);
    }
    problem.point_in_world.push_back(sum / static_cast<double>(tracks[t].observations.size()));
  }
  const bool left_only = options.ba.mode == BundleMode::kLeftOnly;
  double normalisation = 1.0;
  if (left_only) {
    // The paper's route has no metric information: start from an arbitrary scale.
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const auto& p : problem.point_in_world) centroid += p;
    centroid /= static_cast<double>(problem.point_in_world.size());
    double mean_dist = 0;
    for (const auto& T : problem.left_rect_from_world)
      mean_dist += (T.inverse().translation() - centroid).norm();
    normalisation = 1.0 / (mean_dist / static_cast<double>(problem.left_rect_from_world.size()));
    for (auto& p : problem.point_in_world) p *= normalisation;
    for (auto& T : problem.left_rect_from_world) T.translation() *= normalisation;
  }
  AdjustmentSummary a;
  a.backend = ChoiceName(options.backend);
  a.mode = ChoiceName(options.ba.mode);
  a.report = options.backend == BuildBackend::kColmap
                 ? AdjustWithColmap(capture, set.rect, frames, tracks, set.indices, options.colmap,
                                    &problem, &a.backend_report, progress)
                 : AdjustBundle(&problem, options.ba, progress);
  // Frames the COLMAP backend could not register leave the model like unlinked ones.
  for (int f : a.backend_report.value("unregistered_frames", std::vector<int>())) {
    linked->registered[static_cast<size_t>(f)] = 0;
  }
  out.fit = FitScaleToStereo(problem, stereo_points);
  if (left_only) {
    for (auto& p : problem.point_in_world) p *= out.fit.scale;
    for (auto& T : problem.left_rect_from_world) T.translation() *= out.fit.scale;
  }
  ScaleSummary sc;
  sc.stereo_rig = !left_only;
  sc.svd_fit = left_only ? out.fit.scale / normalisation : out.fit.scale;
  sc.svd_fit_frame = out.fit.frame >= 0 ? frames[static_cast<size_t>(out.fit.frame)].name : "";
  sc.svd_fit_score_mm = 1000.0 * out.fit.score_m;

  // Points still seen in k frames after outlier removal.
  out.point_frames.resize(tracks.size());
  out.point_error_px.assign(tracks.size(), 0);
  std::vector<int> nobs(tracks.size(), 0);
  for (const auto& o : problem.observations) {
    if (!o.active) continue;
    const size_t p = static_cast<size_t>(o.point);
    out.point_error_px[p] += problem.ReprojectionError(o);
    ++nobs[p];
    auto& pf = out.point_frames[p];
    if (std::find(pf.begin(), pf.end(), o.frame) == pf.end()) pf.push_back(o.frame);
  }
  out.point_sigma_m.resize(tracks.size());
  {
    const std::vector<Eigen::Matrix3d> cov = PointCovariances(problem);
    for (size_t t = 0; t < tracks.size(); ++t) out.point_sigma_m[t] = LargestSigma(cov[t]);
  }
  for (size_t t = 0; t < tracks.size(); ++t) {
    out.point_error_px[t] /= std::max(1, nobs[t]);
    if (static_cast<int>(out.point_frames[t].size()) >= options.tracks.min_track_frames) {
      out.good_points.push_back(static_cast<int>(t));
    }
  }
  if (adjustment) *adjustment = a;
  if (scale) *scale = sc;
  return out;
}

// --- segmentation -------------------------------------------------------------------------------

SegmentationResult SegmentPoints(const FrameSet& set, const LinkedFrames& linked,
                                 const AdjustedPoints& adjusted, const BuildOptions& options,
                                 SceneMode scene, Progress* progress,
                                 SegmentationSummary* summary) {
  BeginStage(progress, "segmentation", 0);
  std::vector<Eigen::Vector3d> xyz;
  for (int t : adjusted.good_points)
    xyz.push_back(adjusted.problem.point_in_world[static_cast<size_t>(t)]);
  std::vector<Rigid3> cams;
  for (size_t f = 0; f < set.frames.size(); ++f) {
    if (linked.registered[f]) cams.push_back(adjusted.problem.left_rect_from_world[f]);
  }
  const SegmentationResult seg =
      SegmentObject(xyz, cams, options.segment, scene != SceneMode::kMovingObject);
  SegmentationSummary s;
  s.mode = ChoiceName(options.segment.mode);
  s.up_from = seg.up_source;
  s.support_plane_points = seg.plane_inliers;
  s.points_before = static_cast<int>(xyz.size());
  s.points_kept = seg.num_kept;
  if (summary) *summary = s;
  if (seg.num_kept < 30) {
    throw Error(
        set.capture_path + ": only " + std::to_string(seg.num_kept) +
        " model points remain after segmentation; check the crop box / segment options" +
        (scene == SceneMode::kStaticObject
             ? std::string(" (if the object moved before a still rig: --scene.mode moving-object)")
             : std::string()));
  }
  return seg;
}

// --- model --------------------------------------------------------------------------------------

void AssembleModel(const Capture& capture, const FrameSet& set, const LinkedFrames& linked,
                   const AdjustedPoints& adjusted, const SegmentationResult& seg,
                   const BuildOptions& options, BuildResult* result, ModelStageSummary* summary,
                   AdjustmentSummary* adjustment) {
  const auto& frames = set.frames;
  const auto& tracks = linked.tracks;
  const BundleProblem& problem = adjusted.problem;
  Model& model = result->model;
  model.name = options.name.empty() ? std::filesystem::path(capture.path()).filename().string()
                                    : options.name;
  model.features = options.features.ToConfig();
  model.camera = {set.rect.width, set.rect.height, set.rect.f,
                  set.rect.cx,    set.rect.cy,     set.rect.baseline_m};
  model.calibration = capture.calibration();
  cv::cv2eigen(cv::Mat(set.rect.left_rect_from_left_R), model.left_rect_from_left_R);
  cv::cv2eigen(cv::Mat(set.rect.right_rect_from_right_R), model.right_rect_from_right_R);
  const Rigid3 world_from_object = seg.object_from_world.inverse();
  std::vector<int> view_of_frame(frames.size(), -1);
  for (size_t f = 0; f < frames.size(); ++f) {
    if (!linked.registered[f]) continue;
    const size_t index = static_cast<size_t>(set.indices[f]);
    ModelingView v;
    v.name = frames[f].name;
    v.left_image = capture.LeftImageName(index);
    v.right_image = capture.RightImageName(index);
    v.left_rect_from_object = (problem.left_rect_from_world[f] * world_from_object).matrix();
    view_of_frame[f] = static_cast<int>(model.views.size());
    model.views.push_back(v);
    result->frame_indices.push_back(set.indices[f]);
    result->left_rect_from_world.push_back(problem.left_rect_from_world[f]);
  }
  result->object_from_world = seg.object_from_world;
  std::vector<std::vector<int>> obs_of_point(tracks.size());
  for (size_t k = 0; k < problem.observations.size(); ++k) {
    obs_of_point[static_cast<size_t>(problem.observations[k].point)].push_back(static_cast<int>(k));
  }
  std::vector<double> view_err_sum(model.views.size(), 0);
  std::vector<int> view_err_n(model.views.size(), 0);
  // Points with a large mean reprojection error help the segmentation and the object frame but
  // are left out of the model.
  int dropped_for_error = 0;
  for (size_t g = 0; g < adjusted.good_points.size(); ++g) {
    if (!seg.keep[g]) continue;
    const size_t t = static_cast<size_t>(adjusted.good_points[g]);
    if (adjusted.point_error_px[t] > options.max_point_error_px) {
      ++dropped_for_error;
      continue;
    }
    const uint32_t id = static_cast<uint32_t>(model.points_in_object.size());
    model.points_in_object.push_back(
        (seg.object_from_world * problem.point_in_world[t]).cast<float>());
    const auto& seen_in = adjusted.point_frames[t];
    std::vector<cv::Mat> descs;
    int r = 0, gsum = 0, b = 0, count = 0;
    for (const auto& [f, k] : tracks[t].observations) {
      if (std::find(seen_in.begin(), seen_in.end(), f) == seen_in.end()) continue;
      const FrameFeatures& fr = frames[static_cast<size_t>(f)];
      descs.push_back(fr.stereo.descriptors.row(k));
      const auto& c = fr.colors[static_cast<size_t>(k)];
      r += c[0];
      gsum += c[1];
      b += c[2];
      ++count;
    }
    model.colors.push_back({static_cast<uint8_t>(r / count), static_cast<uint8_t>(gsum / count),
                            static_cast<uint8_t>(b / count)});
    model.observation_counts.push_back(static_cast<uint32_t>(seen_in.size()));
    model.point_sigma_m.push_back(static_cast<float>(
        std::min(adjusted.point_sigma_m[t], Model::kMaxPointDistanceM)));  // Finite.
    for (int d :
         RepresentativeDescriptors(descs, set.norm_type, options.max_descriptors_per_point)) {
      model.descriptors.push_back(descs[static_cast<size_t>(d)]);
      model.descriptor_point.push_back(id);
    }
    for (int k : obs_of_point[t]) {
      const auto& o = problem.observations[static_cast<size_t>(k)];
      if (!o.active) continue;
      const int view = view_of_frame[static_cast<size_t>(o.frame)];
      view_err_sum[static_cast<size_t>(view)] += problem.ReprojectionError(o);
      ++view_err_n[static_cast<size_t>(view)];
      if (options.keep_observations) {
        model.observations.push_back({id, static_cast<uint32_t>(view),
                                      static_cast<uint8_t>(o.camera), static_cast<float>(o.x),
                                      static_cast<float>(o.y)});
      }
    }
  }
  for (size_t v = 0; v < model.views.size(); ++v) {
    model.views[v].num_observations = view_err_n[v];
    model.views[v].mean_reprojection_error_px =
        view_err_n[v] ? view_err_sum[v] / view_err_n[v] : 0.0;
  }
  // The extent of the points the model keeps (not those dropped for their error), lone strays
  // left out.
  ObjectExtent(model.points_in_object, options.segment, &model.bbox_min_in_object,
               &model.bbox_max_in_object);
  OptionRegistry registry;
  BuildOptions copy = options;
  copy.Register(&registry);
  model.build_options = registry.ToJson();
  model.tool_version = AEROGRASP_VERSION;
  // Absolute, so that the model finds its capture from any working directory.
  model.capture_path = std::filesystem::absolute(capture.path()).lexically_normal().string();
  model.created_utc = UtcNow();
  if (adjustment) adjustment->points_dropped_for_error = dropped_for_error;
  if (summary) {
    summary->points = static_cast<int>(model.points_in_object.size());
    summary->descriptors = model.descriptors.rows;
    summary->bbox_mm = 1000 * (model.bbox_max_in_object - model.bbox_min_in_object);
  }
}

}  // namespace aerograsp
