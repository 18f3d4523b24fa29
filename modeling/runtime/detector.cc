// The detector's public API (detector.h) and the per-frame search: for each model its window
// (SearchWindow), the stereo features shared by models of one feature type and window, the stereo
// search (DetectModel, detect_model.cc), the one-camera fallbacks (one_camera.cc) and the
// full-frame retry.
#include "modeling/runtime/detector.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include <opencv2/core/utility.hpp>
#include <opencv2/flann.hpp>
#include <opencv2/imgproc.hpp>

#include "io/capture.h"
#include "io/error.h"
#include "io/image_file.h"
#include "io/options.h"
#include "io/progress.h"
#include "modeling/runtime/detector_impl.h"

namespace aerograsp {
namespace {

std::string FeatureKey(const FeatureOptions& options) {
  FeatureOptions copy = options;
  OptionRegistry registry;
  copy.Register(&registry);
  return registry.ToJson().dump();
}

// Per row of a remap table (CV_16SC2: integer x, y; or CV_32FC2), the input rows [first, last)
// it reads: its smallest and largest y, and the row below for the bilinear interpolation.
std::vector<cv::Vec2i> SourceRows(const cv::Mat& map, int input_rows) {
  std::vector<cv::Vec2i> rows(static_cast<size_t>(map.rows));
  for (int r = 0; r < map.rows; ++r) {
    int lo = input_rows, hi = 0;
    for (int c = 0; c < map.cols; ++c) {
      const int y = map.type() == CV_16SC2
                        ? map.at<cv::Vec2s>(r, c)[1]
                        : static_cast<int>(std::floor(map.at<cv::Vec2f>(r, c)[1]));
      lo = std::min(lo, y);
      hi = std::max(hi, y + 2);
    }
    rows[static_cast<size_t>(r)] = {std::clamp(lo, 0, input_rows), std::clamp(hi, 0, input_rows)};
  }
  return rows;
}
}  // namespace

std::string Detector::Impl::SearchKey(const std::string& feature_key, const cv::Rect& window,
                                      const StereoMatchOptions& stereo) {
  std::ostringstream key;
  key << feature_key << "|" << window.x << "," << window.y << "," << window.width << ","
      << window.height << "|" << stereo.min_depth_m << "," << stereo.max_depth_m;
  return key.str();
}

bool DetectOptions::Check(std::string* error) const {
  return detector.Check(error) && stereo.Check(error) && arm.Check(error);
}

void DetectOptions::Register(OptionRegistry* registry) {
  detector.Register(registry);
  stereo.Register(registry);
  arm.Register(registry);
}

Detector::Detector(std::vector<Model> models, const StereoCalibration& calibration,
                   const DetectorOptions& options, const StereoMatchOptions& stereo_options,
                   const ArmOptions& arm_options)
    : impl_(std::make_unique<Impl>()) {
  std::string error;
  if (!options.Check(&error)) throw Error("detector options: " + error);
  if (!stereo_options.Check(&error)) throw Error("detector options: " + error);
  if (!arm_options.Check(&error)) throw Error("detector options: " + error);
  if (models.empty()) throw Error("detector: no model given");
  calibration.Validate();
  Impl& d = *impl_;
  d.models = std::move(models);
  d.options = options;
  d.stereo_options = stereo_options;
  d.arm_options = arm_options;
  d.rectified = RectifiedStereo::Compute(calibration);
  for (int c = 0; c < 2; ++c) {
    const cv::Mat& map = c == 0 ? d.rectified.map_left_x : d.rectified.map_right_x;
    d.source_rows[c] = SourceRows(map, d.rectified.height);
  }
  d.left_from_left_rect = ToEigen(d.rectified.LeftFromLeftRect());
  d.arm_from_camera = arm_options.ArmFromCamera();
  d.pinhole = {d.rectified.f, d.rectified.cx, d.rectified.cy, d.rectified.baseline_m};
  d.full = cv::Rect(0, 0, d.rectified.width, d.rectified.height);

  std::map<std::string, std::shared_ptr<FeatureExtractor>> extractors;
  for (const Model& model : d.models) d.states.push_back(d.MakeModelState(model, &extractors));
}

Detector::Impl::ModelState Detector::Impl::MakeModelState(
    const Model& model,
    std::map<std::string, std::shared_ptr<FeatureExtractor>>* extractors) const {
  const std::string who = "model '" + model.name + "'";
  if (model.num_points() < 4) throw Error(who + " has fewer than 4 points");
  if (model.descriptors.empty() ||
      model.descriptors.rows != static_cast<int>(model.descriptor_point.size())) {
    throw Error(who + " has no descriptors or descriptor_point does not match them");
  }
  ModelState s;
  FeatureOptions fo = FeatureOptions::FromConfig(model.features);
  if (options.max_features > 0) fo.max_features = options.max_features;
  s.feature_key = FeatureKey(fo);
  auto& extractor = (*extractors)[s.feature_key];
  if (!extractor) extractor = std::make_shared<FeatureExtractor>(fo);
  s.extractor = extractor;
  s.window_extractor = extractor;
  s.window_feature_key = s.feature_key;
  if (options.window_max_features > 0 && options.window_max_features < fo.max_features) {
    FeatureOptions window_fo = fo;
    window_fo.max_features = options.window_max_features;
    s.window_feature_key = FeatureKey(window_fo);
    auto& window_extractor = (*extractors)[s.window_feature_key];
    if (!window_extractor) window_extractor = std::make_shared<FeatureExtractor>(window_fo);
    s.window_extractor = window_extractor;
  }
  const bool binary = extractor->binary();
  if (binary != (model.descriptors.type() == CV_8U)) {
    throw Error(who + ": descriptors of type " + std::to_string(model.descriptors.type()) +
                " do not fit its feature type " + fo.type);
  }
  const bool flann = options.matcher == MatcherKind::kFlann;
  // A FLANN index cannot be cloned, so each matcher is made (and trained) on its own.
  auto make_matcher = [&]() -> cv::Ptr<cv::DescriptorMatcher> {
    if (!flann) return cv::makePtr<cv::BFMatcher>(extractor->norm_type());
    if (binary) {
      return cv::makePtr<cv::FlannBasedMatcher>(cv::makePtr<cv::flann::LshIndexParams>(12, 20, 2),
                                                cv::makePtr<cv::flann::SearchParams>(32));
    }
    return cv::makePtr<cv::FlannBasedMatcher>(cv::makePtr<cv::flann::KDTreeIndexParams>(4),
                                              cv::makePtr<cv::flann::SearchParams>(64));
  };
  s.binary = binary;
  if (binary && !flann && model.descriptors.cols % 8 == 0) {
    s.hamming_model = model.descriptors.clone();
    s.hamming_words = model.descriptors.cols / 8;
  }
  if (fo.detector() == "orb") s.base_size = 31;
  s.point_descriptors.resize(model.num_points());
  for (int i = 0; i < model.descriptors.rows; ++i) {
    const uint32_t point = model.descriptor_point[i];
    if (point >= model.num_points()) {
      throw Error(who + ": descriptor " + std::to_string(i) + " names point " +
                  std::to_string(point) + " of " + std::to_string(model.num_points()));
    }
    s.point_descriptors[point].push_back(i);
  }
  // Float descriptors are matched unit-normalised, in the units of the L2 bounds; the model's
  // own descriptors stay as they are.
  s.guided_descriptors = binary ? model.descriptors : UnitRows(model.descriptors);
  s.matcher = make_matcher();
  s.right_matcher = make_matcher();
  for (auto* matcher : {&s.matcher, &s.right_matcher}) {
    (*matcher)->add(std::vector<cv::Mat>{s.guided_descriptors});
    (*matcher)->train();
  }
  // Several descriptors per point: look further for the best of another point.
  s.knn = model.descriptors.rows > static_cast<int>(model.num_points()) ? 4 : 2;

  Eigen::Vector3d lo = model.bbox_min_in_object, hi = model.bbox_max_in_object;
  if (!((hi - lo).array() > 0).all()) {
    lo = hi = model.points_in_object[0].cast<double>();
    for (const auto& p : model.points_in_object) {
      lo = lo.cwiseMin(p.cast<double>());
      hi = hi.cwiseMax(p.cast<double>());
    }
  }
  std::vector<Eigen::Vector3d> corners_in_object;
  for (int i = 0; i < 8; ++i) {
    corners_in_object.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(),
                                   i & 4 ? hi.z() : lo.z());
  }
  s.search = SearchWindow(std::move(corners_in_object), full, pinhole);
  return s;
}

Detector::~Detector() = default;

const RectifiedStereo& Detector::rectified() const { return impl_->rectified; }
const std::vector<Model>& Detector::models() const { return impl_->models; }
const DetectorOptions& Detector::options() const { return impl_->options; }

void Detector::Reset() {
  for (auto& s : impl_->states) s.search.Reset();
}

bool Detector::NextSearchIsWholeFrame() const {
  if (!impl_->options.moving_window) return true;
  for (const auto& s : impl_->states) {
    if (s.search.tracked()) return false;
  }
  return true;
}

PrecomputedFeatures Detector::ExtractWholeFrame(const cv::Mat& left_rect,
                                                const cv::Mat& right_rect) const {
  // Reads only what the constructor set (extractors, rectification, options).
  const Impl& d = *impl_;
  PrecomputedFeatures out;
  for (const auto& s : d.states) {
    const std::string key = Impl::SearchKey(s.feature_key, d.full, d.stereo_options);
    bool have = false;
    for (const auto& e : out.entries) have = have || e.key == key;
    if (have) continue;
    PrecomputedFeatures::Entry e;
    e.key = key;
    e.features = ComputeStereoFeatures(left_rect, right_rect, d.rectified, *s.extractor,
                                       d.stereo_options, cv::Rect(), &e.timings,
                                       /*defer_subpixel=*/true);
    out.entries.push_back(std::move(e));
  }
  return out;
}

FrameDetections Detector::Process(const StereoFrame& frame) {
  return Process(frame.name, frame.left, frame.right);
}

FrameDetections Detector::Process(const std::string& name, const cv::Mat& left,
                                  const cv::Mat& right) {
  return Process(name, left, right, impl_->has_time ? impl_->last_time + 1 : 0);
}

FrameDetections Detector::Process(const std::string& name, const cv::Mat& left,
                                  const cv::Mat& right, double timestamp_s) {
  Stopwatch clock;
  FrameImages images;
  if (impl_->options.rectify_window) {  // Converted and rectified as the searches need it.
    CheckSizes(name, left, right);
    images.rectified = &impl_->rectified;
    images.source_rows = impl_->source_rows;
    images.input[0] = &left;
    images.input[1] = &right;
  } else {
    Rectify(name, left, right, &images.left_rect, &images.right_rect);
  }
  const double prepare_ms = clock.ElapsedMs();
  FrameDetections out = ProcessImages(name, &images, timestamp_s, nullptr);
  out.rectify_ms = prepare_ms + out.rectify_ms;
  out.total_ms = clock.ElapsedMs();
  return out;
}

// Rows rectified beyond a searched window, for the filters of the feature detectors (ORB's
// 31-pixel patches and FAST border, the blur before it) that read past a region's edge.
constexpr int kRectifyMarginPx = 64;

namespace {

// Grows the band [*lo, *hi) of rows done to cover [y0, y1), calling do_rows(a, b) for each run
// of new rows (the band stays contiguous: what lies above it and what lies below).
template <typename F>
void ExtendBand(int y0, int y1, int* lo, int* hi, F do_rows) {
  if (y1 <= y0 || (*lo <= y0 && y1 <= *hi)) return;
  if (*lo == *hi) {  // Nothing yet.
    do_rows(y0, y1);
    *lo = y0, *hi = y1;
    return;
  }
  if (y0 < *lo) do_rows(y0, *lo), *lo = y0;
  if (y1 > *hi) do_rows(*hi, y1), *hi = y1;
}

}  // namespace

void Detector::FrameImages::Ensure(int camera, int y0, int y1) {
  if (!rectified) return;  // Given whole.
  Stopwatch clock;
  cv::Mat* out = camera == 0 ? &left_rect : &right_rect;
  ExtendBand(std::max(0, y0), std::min(rectified->height, y1), &lo[camera], &hi[camera],
             [&](int a, int b) {
               // The input rows these rows read, in grey.
               int s0 = rectified->height, s1 = 0;
               for (int y = a; y < b; ++y) {
                 s0 = std::min(s0, source_rows[camera][static_cast<size_t>(y)][0]);
                 s1 = std::max(s1, source_rows[camera][static_cast<size_t>(y)][1]);
               }
               EnsureGray(camera, s0, s1);
               rectified->RectifyRows(camera, gray[camera], a, b, out);
             });
  ms += clock.ElapsedMs();
}

void Detector::FrameImages::EnsureGray(int camera, int y0, int y1) {
  const cv::Mat& in = *input[camera];
  cv::Mat& g = gray[camera];
  if (in.channels() == 1) {  // Already grey: used as it is.
    g = in;
    return;
  }
  if (g.empty()) g.create(in.rows, in.cols, CV_8UC1);
  ExtendBand(std::max(0, y0), std::min(in.rows, y1), &gray_lo[camera], &gray_hi[camera],
             [&](int a, int b) {
               cv::Mat rows = g.rowRange(a, b);
               GrayInto(in.rowRange(a, b), &rows);
             });
}

void Detector::CheckSizes(const std::string& name, const cv::Mat& left,
                          const cv::Mat& right) const {
  const RectifiedStereo& r = impl_->rectified;
  for (const cv::Mat* image : {&left, &right}) {
    if (image->empty() || image->cols != r.width || image->rows != r.height) {
      std::ostringstream m;
      m << "frame " << name << ": " << (image == &left ? "left" : "right") << " image is "
        << image->cols << "x" << image->rows << ", the calibration expects " << r.width << "x"
        << r.height;
      throw Error(m.str());
    }
  }
}

void Detector::Rectify(const std::string& name, const cv::Mat& left, const cv::Mat& right,
                       cv::Mat* left_rect, cv::Mat* right_rect) const {
  CheckSizes(name, left, right);
  impl_->rectified.Rectify(Gray(left), Gray(right), left_rect, right_rect);
}

FrameDetections Detector::ProcessRectified(const std::string& name, const cv::Mat& left_rect,
                                           const cv::Mat& right_rect) {
  return ProcessRectified(name, left_rect, right_rect, impl_->has_time ? impl_->last_time + 1 : 0);
}

FrameDetections Detector::ProcessRectified(const std::string& name, const cv::Mat& left_rect,
                                           const cv::Mat& right_rect, double timestamp_s,
                                           PrecomputedFeatures* precomputed) {
  const Impl& d = *impl_;
  if (left_rect.type() != CV_8UC1 || right_rect.type() != CV_8UC1 ||
      left_rect.size() != right_rect.size() || left_rect.cols != d.rectified.width ||
      left_rect.rows != d.rectified.height) {
    throw Error("frame " + name + ": rectified images must be grey (CV_8UC1) and of the " +
                "rectified size " + std::to_string(d.rectified.width) + "x" +
                std::to_string(d.rectified.height));
  }
  FrameImages images;
  images.left_rect = left_rect;
  images.right_rect = right_rect;
  return ProcessImages(name, &images, timestamp_s, precomputed);
}

FrameDetections Detector::ProcessImages(const std::string& name, FrameImages* images,
                                        double timestamp_s, PrecomputedFeatures* precomputed) {
  Impl& d = *impl_;
  Stopwatch clock;
  if (!std::isfinite(timestamp_s)) {
    throw Error("frame " + name + ": timestamp " + std::to_string(timestamp_s) +
                " is not a finite number of seconds");
  }
  // A time that does not increase: nothing can be predicted from the last frames.
  if (d.has_time && !(timestamp_s > d.last_time)) Reset();
  d.has_time = true;
  d.last_time = timestamp_s;
  FrameDetections out;
  out.frame = name;
  out.timestamp_s = timestamp_s;
  // Stereo features shared by models of the same feature type and window (and those computed
  // ahead).
  Impl::FeatureCache cache;
  if (precomputed) {
    for (auto& e : precomputed->entries) {
      cache[e.key] = Impl::CachedFeatures{std::move(e.features), e.timings, false};
    }
    precomputed->entries.clear();
  }
  for (size_t m = 0; m < d.models.size(); ++m) {
    SearchWindow& search = d.states[m].search;
    Stopwatch model_clock;
    search.Predict(timestamp_s, d.options);
    // The window, then (when that fails) the whole frame in the same frame.
    const cv::Rect window = d.options.moving_window ? search.window() : d.full;
    const bool retry = window != d.full && d.options.retry_full_frame;
    Detection det = d.SearchModel(m, window, !retry, images, &cache);
    if (!det.found && retry) {
      const DetectionTimings windowed = det.time;
      det = d.SearchModel(m, d.full, true, images, &cache);
      det.time.features_ms += windowed.features_ms;
      det.time.stereo_ms += windowed.stereo_ms;
      det.time.matching_ms += windowed.matching_ms;
      det.time.pnp_ms += windowed.pnp_ms;
    }
    det.time.total_ms = model_clock.ElapsedMs();
    search.Update(det.found, det.left_rect_from_object, timestamp_s);
    out.detections.push_back(std::move(det));
  }
  out.rectify_ms = images->ms;
  out.total_ms = clock.ElapsedMs();
  return out;
}

Detection Detector::Impl::SearchModel(size_t m, const cv::Rect& window, bool last,
                                      FrameImages* images, FeatureCache* cache) const {
  const ModelState& s = states[m];
  const bool whole = window == full;
  // Inside a window the stereo pairs are searched in the last pose's depth range only (`band`).
  StereoMatchOptions stereo = stereo_options;
  bool band = false;
  if (!whole && s.search.max_depth_m() > 0) {
    stereo.min_depth_m = std::max(stereo.min_depth_m, s.search.min_depth_m());
    stereo.max_depth_m = std::min(stereo.max_depth_m, s.search.max_depth_m());
    band = true;
    if (stereo.max_depth_m <= stereo.min_depth_m) stereo = stereo_options, band = false;
  }
  // The rows this search reads: the window's, plus a margin for the detectors' filters (they
  // read past a region's edge) and, in the right image, the stereo row tolerance.
  const int margin = kRectifyMarginPx;
  const int pad_y = static_cast<int>(std::ceil(stereo.max_row_diff_px)) + 2;
  images->Ensure(0, window.y - margin, window.y + window.height + margin);
  images->Ensure(1, window.y - pad_y - margin, window.y + window.height + pad_y + margin);
  const cv::Mat& left_rect = images->left_rect;
  const cv::Mat& right_rect = images->right_rect;
  // The stereo features of this search, computed once per frame.
  const std::string key = SearchKey(whole ? s.feature_key : s.window_feature_key, window, stereo);
  auto it = cache->find(key);
  if (it == cache->end()) {
    CachedFeatures c;
    c.features = ComputeStereoFeatures(left_rect, right_rect, rectified,
                                       whole ? *s.extractor : *s.window_extractor, stereo,
                                       whole ? cv::Rect() : window, &c.timings,
                                       /*defer_subpixel=*/true);
    it = cache->emplace(key, std::move(c)).first;
  }
  const bool computed = !it->second.reported;
  it->second.reported = true;
  // The stereo search.
  PointMatches pair_matches;
  Detection det = DetectModel(m, it->second.features, left_rect, right_rect, &pair_matches);
  // The one-camera fallbacks, also after a weak stereo detection (fewer inliers than the fallback
  // needs): a view the right camera barely sees can give a few stereo inliers and many more in
  // one image.
  const bool weak = det.found && det.inliers < options.left_only_min_inliers;
  if ((!det.found || weak) && last && (options.left_only || options.right_only)) {
    RunOneCameraFallbacks(m, it->second.features, pair_matches, &det);
  }
  // A pose whose object reaches out of the searched depth range contradicts the search: its
  // stereo pairs were cut to that range (the object moved farther in depth than the range
  // allows), so the pose rests on pairs at the wrong depth. Searched again in full instead.
  if (det.found && band &&
      !s.search.ObjectWithinDepths(det.left_rect_from_object, stereo.min_depth_m,
                                   stereo.max_depth_m)) {
    det.found = false;
    det.grasps.clear();
    det.inlier_px.clear();
  }
  det.window = window;
  if (computed) {
    det.time.features_ms = it->second.timings.features_ms;
    det.time.stereo_ms = it->second.timings.matching_ms;
  }
  return det;
}

void Detector::Impl::RunOneCameraFallbacks(size_t m, const StereoFeatures& f,
                                           const PointMatches& pair_matches, Detection* det) const {
  const bool use_left = options.left_only, use_right = options.right_only;
  // The left and the right camera's fallbacks, at once when both run.
  Detection one[2];
  auto run_one = [&](int k) { one[k] = DetectModelOneCamera(m, f, pair_matches, k == 1); };
  if (use_left && use_right) {
    cv::parallel_for_(
        cv::Range(0, 2),
        [&](const cv::Range& r) {
          for (int k = r.start; k < r.end; ++k) run_one(k);
        },
        2);
  } else {
    if (use_left) run_one(0);
    if (use_right && !one[0].found) run_one(1);
  }
  Detection* found = one[0].found ? &one[0] : one[1].found ? &one[1] : nullptr;
  if (found && det->found && found->inliers <= det->inliers) found = nullptr;
  // Wall time: the longer of the two when they ran at once, their sum otherwise.
  const bool together = use_left && use_right;
  const double matching_ms = together ? std::max(one[0].time.matching_ms, one[1].time.matching_ms)
                                      : one[0].time.matching_ms + one[1].time.matching_ms;
  const double pnp_ms = together ? std::max(one[0].time.pnp_ms, one[1].time.pnp_ms)
                                 : one[0].time.pnp_ms + one[1].time.pnp_ms;
  if (found) {
    found->candidates = det->candidates;
    found->stereo_features = det->stereo_features;
    found->candidate_px = std::move(det->candidate_px);
    found->candidate_size = std::move(det->candidate_size);
    found->stereo_px = std::move(det->stereo_px);
    found->time = det->time;
    *det = std::move(*found);
  }
  det->time.matching_ms += matching_ms;
  det->time.pnp_ms += pnp_ms;
}

}  // namespace aerograsp
