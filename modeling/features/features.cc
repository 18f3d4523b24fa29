#include "modeling/features/features.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>

#include <opencv2/imgproc.hpp>

#include "io/error.h"
#include "io/options.h"
#include "modeling/features/brief.h"
#include "modeling/features/daisy.h"
#include "modeling/features/sift_fast.h"
#ifdef AEROGRASP_WITH_SURF
#include "modeling/features/surf.h"
#endif

namespace aerograsp {
namespace {

struct FactoryTable {
  std::mutex mutex;
  std::map<std::string, FeatureFactory> detectors;
  std::map<std::string, FeatureFactory> descriptors;
};

void RegisterBuiltins(FactoryTable* t);

FactoryTable& Table() {
  static FactoryTable* table = [] {
    auto* t = new FactoryTable;
    RegisterBuiltins(t);
    return t;
  }();
  return *table;
}

cv::Ptr<cv::Feature2D> MakeOrb(const FeatureOptions& o) {
  return cv::ORB::create(2 * o.max_features, static_cast<float>(o.pyramid_scale), o.pyramid_levels,
                         31, 0, 2, cv::ORB::HARRIS_SCORE, 31, o.fast_threshold);
}
cv::Ptr<cv::Feature2D> MakeSift(const FeatureOptions& o) {
  return cv::SIFT::create(2 * o.max_features, 3, o.sift_contrast);
}
cv::Ptr<cv::Feature2D> MakeAkaze(const FeatureOptions& o) {
  return cv::AKAZE::create(cv::AKAZE::DESCRIPTOR_MLDB, 0, 3, static_cast<float>(o.akaze_threshold));
}
cv::Ptr<cv::Feature2D> MakeBrisk(const FeatureOptions& o) {
  return cv::BRISK::create(o.fast_threshold + 10, 3);
}

void RegisterBuiltins(FactoryTable* t) {
  t->detectors["fast"] = [](const FeatureOptions& o) -> cv::Ptr<cv::Feature2D> {
    return cv::FastFeatureDetector::create(o.fast_threshold, true);
  };
  t->detectors["gftt"] = [](const FeatureOptions& o) -> cv::Ptr<cv::Feature2D> {
    return cv::GFTTDetector::create(2 * o.max_features, 0.01, 5, 3, false);
  };
  t->detectors["orb"] = MakeOrb;
  t->detectors["sift"] = MakeSift;
  t->detectors["akaze"] = MakeAkaze;
  t->detectors["brisk"] = MakeBrisk;
  t->descriptors["orb"] = MakeOrb;
  // OpenCV's SIFT describes only its own keypoints (sift+sift); keypoints of single-scale detectors
  // get the project's fast SIFT descriptor, interchangeable with it
  // (modeling/features/sift_fast.h).
  t->descriptors["sift"] = [](const FeatureOptions& o) -> cv::Ptr<cv::Feature2D> {
    if (o.detector() == "sift") return MakeSift(o);
    return SiftFastDescriptor::create();
  };
  t->descriptors["akaze"] = MakeAkaze;
  t->descriptors["brisk"] = MakeBrisk;
  // The project's own descriptors and SURF (modeling/features/{brief,daisy,surf}.h).
  t->descriptors["brief"] = [](const FeatureOptions&) -> cv::Ptr<cv::Feature2D> {
    return BriefDescriptor::create();
  };
  t->descriptors["daisy"] = [](const FeatureOptions&) -> cv::Ptr<cv::Feature2D> {
    return DaisyDescriptor::create();
  };
#ifdef AEROGRASP_WITH_SURF
  for (const bool upright : {false, true}) {
    const FeatureFactory surf = [upright](const FeatureOptions& o) -> cv::Ptr<cv::Feature2D> {
      SurfOptions so;
      so.hessian_threshold = o.surf_hessian;
      so.upright = upright;
      return Surf::create(so);
    };
    t->detectors[upright ? "surf_upright" : "surf"] = surf;
    t->descriptors[upright ? "surf_upright" : "surf"] = surf;
  }
#endif
}

FeatureFactory Lookup(const std::string& name, bool detector) {
  FactoryTable& t = Table();
  std::lock_guard<std::mutex> lock(t.mutex);
  auto& map = detector ? t.detectors : t.descriptors;
  auto it = map.find(name);
  if (it == map.end()) return nullptr;
  return it->second;
}

std::vector<std::string> Names(bool detector) {
  FactoryTable& t = Table();
  std::lock_guard<std::mutex> lock(t.mutex);
  std::vector<std::string> out;
  for (const auto& [name, f] : detector ? t.detectors : t.descriptors) out.push_back(name);
  return out;
}

std::string JoinNames(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

// Intensity-centroid orientation (degrees) in a circular patch, as ORB computes it.
float IntensityCentroidAngle(const cv::Mat& gray, const cv::Point2f& pt, int radius) {
  const int cx = cvRound(pt.x), cy = cvRound(pt.y);
  double m01 = 0, m10 = 0;
  for (int v = -radius; v <= radius; ++v) {
    const int y = cy + v;
    if (y < 0 || y >= gray.rows) continue;
    const int span = static_cast<int>(std::sqrt(double(radius * radius - v * v)));
    const uint8_t* row = gray.ptr<uint8_t>(y);
    for (int u = -span; u <= span; ++u) {
      const int x = cx + u;
      if (x < 0 || x >= gray.cols) continue;
      m10 += u * row[x];
      m01 += v * row[x];
    }
  }
  float angle = static_cast<float>(std::atan2(m01, m10) * 180.0 / CV_PI);
  return angle < 0 ? angle + 360.f : angle;
}

}  // namespace

bool FeatureOptions::Check(std::string* error) const {
  if (!CheckRegistered(*this, error)) return false;
  auto fail = [error](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (!Lookup(detector(), true)) {
    return fail("features.type: unknown detector '" + detector() +
                "' (known: " + JoinNames(DetectorNames()) + ")");
  }
  if (!Lookup(descriptor(), false)) {
    return fail("features.type: unknown descriptor '" + descriptor() +
                "' (known: " + JoinNames(DescriptorNames()) + ")");
  }
  return true;
}

void FeatureOptions::Register(OptionRegistry* r) {
  r->Add("features.type", &type,
         "Feature type DETECTOR+DESCRIPTOR (detectors: fast, gftt, orb, sift, akaze, brisk, surf, "
         "surf_upright; descriptors: orb, sift, akaze, brisk, brief, daisy, surf, surf_upright)");
  r->Add("features.max_features", &max_features, "Most keypoints kept per image").Min(10);
  r->Add("features.grid_cells", &grid_cells, "Grid columns for the spatially even selection")
      .Range(1, 64);
  r->Add("features.fast_threshold", &fast_threshold, "FAST/ORB/BRISK corner threshold")
      .Range(1, 255);
  r->Add("features.pyramid_levels", &pyramid_levels, "ORB/SURF pyramid levels").Range(1, 16);
  r->Add("features.pyramid_scale", &pyramid_scale, "ORB pyramid scale factor").Range(1.01, 2.0);
  r->Add("features.sift_contrast", &sift_contrast, "SIFT contrast threshold").Range(0.001, 0.5);
  r->Add("features.akaze_threshold", &akaze_threshold, "AKAZE detector threshold").Min(1e-6);
  r->Add("features.surf_hessian", &surf_hessian, "SURF Hessian threshold").Min(1);
}

std::string FeatureOptions::detector() const {
  const auto plus = type.find('+');
  return plus == std::string::npos ? type : type.substr(0, plus);
}

std::string FeatureOptions::descriptor() const {
  const auto plus = type.find('+');
  return plus == std::string::npos ? type : type.substr(plus + 1);
}

FeatureConfig FeatureOptions::ToConfig() const {
  FeatureConfig c;
  c.detector = detector();
  c.descriptor = descriptor();
  OptionRegistry r;
  FeatureOptions copy = *this;
  copy.Register(&r);
  c.parameters = r.ToJson()["features"];
  return c;
}

FeatureOptions FeatureOptions::FromConfig(const FeatureConfig& config) {
  FeatureOptions o;
  OptionRegistry r;
  o.Register(&r);
  if (config.parameters.is_object() && !config.parameters.empty()) {
    r.FromJson(nlohmann::json{{"features", config.parameters}}, "model feature configuration");
  }
  o.type = config.detector + "+" + config.descriptor;
  return o;
}

void RegisterDetector(const std::string& name, FeatureFactory factory) {
  FactoryTable& t = Table();
  std::lock_guard<std::mutex> lock(t.mutex);
  t.detectors[name] = std::move(factory);
}

void RegisterDescriptor(const std::string& name, FeatureFactory factory) {
  FactoryTable& t = Table();
  std::lock_guard<std::mutex> lock(t.mutex);
  t.descriptors[name] = std::move(factory);
}

std::vector<std::string> DetectorNames() { return Names(true); }
std::vector<std::string> DescriptorNames() { return Names(false); }

FeatureExtractor::FeatureExtractor(const FeatureOptions& options) : options_(options) {
  std::string error;
  if (!options_.Check(&error)) throw Error(error);
  detector_ = Lookup(options_.detector(), true)(options_);
  same_family_ = options_.detector() == options_.descriptor();
  descriptor_ = same_family_ ? detector_ : Lookup(options_.descriptor(), false)(options_);
  if (!detector_ || !descriptor_) throw Error("features: cannot create " + options_.type);
  norm_type_ = descriptor_->defaultNorm() == cv::NORM_L2 ? cv::NORM_L2 : cv::NORM_HAMMING;
  needs_orientation_ = options_.detector() == "fast" || options_.detector() == "gftt";
}

void SelectEvenly(std::vector<cv::KeyPoint>* keypoints, const cv::Size& size, int cells,
                  int max_count) {
  if (static_cast<int>(keypoints->size()) <= max_count) return;
  const int cols = std::max(1, cells);
  const int rows =
      std::max(1, static_cast<int>(std::lround(cols * double(size.height) / size.width)));
  const double cw = double(size.width) / cols, ch = double(size.height) / rows;
  std::vector<int> order(keypoints->size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return (*keypoints)[a].response > (*keypoints)[b].response;
  });
  const int quota = (max_count + cols * rows - 1) / (cols * rows);
  std::vector<int> per_cell(static_cast<size_t>(cols * rows), 0);
  std::vector<char> taken(keypoints->size(), 0);
  int count = 0;
  for (int idx : order) {
    if (count >= max_count) break;
    const auto& p = (*keypoints)[idx].pt;
    const int cx = std::clamp(static_cast<int>(p.x / cw), 0, cols - 1);
    const int cy = std::clamp(static_cast<int>(p.y / ch), 0, rows - 1);
    int& n = per_cell[static_cast<size_t>(cy * cols + cx)];
    if (n < quota) {
      ++n;
      taken[idx] = 1;
      ++count;
    }
  }
  for (int idx : order) {
    if (count >= max_count) break;
    if (!taken[idx]) {
      taken[idx] = 1;
      ++count;
    }
  }
  std::vector<cv::KeyPoint> kept;
  kept.reserve(static_cast<size_t>(count));
  for (int idx : order) {
    if (taken[idx]) kept.push_back((*keypoints)[idx]);
  }
  keypoints->swap(kept);
}

void FeatureExtractor::Extract(const cv::Mat& gray_in, const cv::Rect& roi_in,
                               std::vector<cv::KeyPoint>* keypoints, cv::Mat* descriptors) const {
  cv::Mat gray = gray_in;
  if (gray.channels() != 1) cv::cvtColor(gray_in, gray, cv::COLOR_BGR2GRAY);
  const cv::Rect full(0, 0, gray.cols, gray.rows);
  const cv::Rect roi = roi_in.area() > 0 ? (roi_in & full) : full;
  keypoints->clear();
  *descriptors = cv::Mat();
  if (roi.width < 16 || roi.height < 16) return;
  const cv::Mat view = gray(roi);

  if (same_family_) {
    cv::Mat all;
    detector_->detectAndCompute(view, cv::noArray(), *keypoints, all);
    if (keypoints->empty()) return;
    for (size_t i = 0; i < keypoints->size(); ++i) (*keypoints)[i].class_id = static_cast<int>(i);
    SelectEvenly(keypoints, roi.size(), options_.grid_cells, options_.max_features);
    descriptors->create(static_cast<int>(keypoints->size()), all.cols, all.type());
    for (size_t i = 0; i < keypoints->size(); ++i) {
      all.row((*keypoints)[i].class_id).copyTo(descriptors->row(static_cast<int>(i)));
    }
  } else {
    detector_->detect(view, *keypoints);
    SelectEvenly(keypoints, roi.size(), options_.grid_cells, options_.max_features);
    for (auto& kp : *keypoints) {
      if (needs_orientation_ || kp.angle < 0) kp.angle = IntensityCentroidAngle(view, kp.pt, 15);
      kp.octave = 0;
      kp.class_id = 0;
      if (kp.size <= 0) kp.size = 7.f;
    }
    if (keypoints->empty()) return;
    descriptor_->compute(view, *keypoints, *descriptors);
  }
  for (auto& kp : *keypoints) {
    kp.pt.x += static_cast<float>(roi.x);
    kp.pt.y += static_cast<float>(roi.y);
  }
}

}  // namespace aerograsp
