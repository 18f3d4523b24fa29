// `aerograsp bench features CAPTURE [--sizes 640x480,1280x720] [--frames N] [--csv FILE]`: the
// paper's Table 1 on any capture. For every detector (FAST, SIFT, SURF) x descriptor (SIFT, BRIEF,
// rBRIEF = ORB's, SURF, DAISY) pair, and for AKAZE, BRISK and ORB with their own detectors, the
// mean time of one stereo frame's feature stage: detection + description in both rectified images
// + stereo matching and filtering (ComputeStereoFeatures), at each image size. Frames are
// rectified at the capture's native size and the rectified pair is then resized to each size; the
// rectified camera is scaled with it (the x focal length sets the disparity range), so the stereo
// filter sees the same geometry at every size. Printed as Markdown laid out like Table 1 (rows
// descriptors, columns detector x size) plus the mean stereo pairs kept; --csv writes one line per
// pair and size, --json the same numbers. `--sift-descriptor` instead compares the SIFT descriptor
// alone on the left images: OpenCV's cv::SIFT::compute against the project's single-scale one
// (modeling/features/sift_fast.h) on 500/1000/2000 FAST keypoints, in thread CPU ms per image,
// single-threaded, the minimum of repeated runs.
#include <time.h>

#include <algorithm>
#include <iomanip>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "app/cli_options.h"
#include "app/command.h"
#include "io/capture.h"
#include "io/error.h"
#include "io/options.h"
#include "io/progress.h"
#include "io/rectify.h"
#include "modeling/features/features.h"
#include "modeling/features/sift_fast.h"
#include "modeling/runtime/stereo_features.h"

namespace aerograsp {
namespace {

struct BenchFeaturesState {
  std::string capture_path;
  std::string sizes = "640x480,1280x720";
  int frames = 5;
  std::string csv;
  bool sift_descriptor = false;
  CaptureOptions capture;
  FeatureOptions features;
  StereoMatchOptions stereo;
  OptionRegistry registry;
  std::unique_ptr<CliOptions> cli;
};

struct Cell {
  std::string detector, descriptor;
  cv::Size size;
  double features_ms = 0, matching_ms = 0, total_ms = 0;
  double left_keypoints = 0, pairs = 0;
};

std::vector<cv::Size> ParseSizes(const std::string& text) {
  std::vector<cv::Size> sizes;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    int w = 0, h = 0;
    ParseImageSize(item, "--sizes", &w, &h, 64, 8192);
    sizes.emplace_back(w, h);
  }
  if (sizes.empty()) throw UsageError("--sizes: no size given (e.g. 640x480,1280x720)");
  return sizes;
}

std::string SizeName(const cv::Size& s) {
  return std::to_string(s.width) + "x" + std::to_string(s.height);
}

// The rectified camera of the native pair, scaled to `size` (images resized, maps not used).
RectifiedStereo Scaled(const RectifiedStereo& native, const cv::Size& size) {
  RectifiedStereo r;
  const double sx = double(size.width) / native.width, sy = double(size.height) / native.height;
  r.width = size.width;
  r.height = size.height;
  r.f = native.f * sx;
  r.cx = (native.cx + 0.5) * sx - 0.5;
  r.cy = (native.cy + 0.5) * sy - 0.5;
  r.baseline_m = native.baseline_m;
  r.left_rect_from_left_R = native.left_rect_from_left_R;
  r.right_rect_from_right_R = native.right_rect_from_right_R;
  return r;
}

double ThreadCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

// OpenCV's SIFT descriptor against the project's on the same FAST keypoints (octave 0, size 7,
// random angles), one thread, minimum over the images and 5 repetitions of thread CPU time.
int BenchSiftDescriptor(const std::vector<cv::Size>& sizes,
                        const std::vector<std::vector<std::pair<cv::Mat, cv::Mat>>>& pairs,
                        CommandContext& context) {
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  const auto opencv = cv::SIFT::create();
  const auto ours = SiftFastDescriptor::create();
  std::ostringstream t;
  t << "\nSIFT descriptor only (left images), thread CPU ms per image, one thread, minimum of "
    << pairs[0].size() << " image(s) x 5 runs\n\n| size | keypoints | OpenCV SIFT compute | "
    << "aerograsp SIFT | speed-up | mean cosine |\n|---|---|---|---|---|---|\n";
  nlohmann::json json = nlohmann::json::array();
  for (size_t k = 0; k < sizes.size(); ++k) {
    for (const int count : {500, 1000, 2000}) {
      double best_cv = 1e30, best_ours = 1e30, cosine = 0;
      int described = 0;
      for (const auto& [left, right] : pairs[k]) {
        // The highest FAST threshold that finds enough corners.
        std::vector<cv::KeyPoint> kp;
        for (const int threshold : {20, 10, 5, 2, 1}) {
          cv::FastFeatureDetector::create(threshold, true)->detect(left, kp);
          if (static_cast<int>(kp.size()) >= count) break;
        }
        SelectEvenly(&kp, left.size(), 8, count);
        cv::RNG rng(1);
        for (auto& p : kp) {
          p.octave = 0;
          p.size = 7.f;
          p.angle = rng.uniform(0.f, 360.f);
        }
        described = static_cast<int>(kp.size());
        cv::Mat d_cv, d_ours;
        for (int rep = 0; rep < 5; ++rep) {
          std::vector<cv::KeyPoint> a = kp, b = kp;
          double t0 = ThreadCpuMs();
          opencv->compute(left, a, d_cv);
          best_cv = std::min(best_cv, ThreadCpuMs() - t0);
          t0 = ThreadCpuMs();
          ours->compute(left, b, d_ours);
          best_ours = std::min(best_ours, ThreadCpuMs() - t0);
        }
        double c = 0;
        for (int i = 0; i < d_cv.rows; ++i) {
          c += d_cv.row(i).dot(d_ours.row(i)) /
               std::max(1e-9, cv::norm(d_cv.row(i)) * cv::norm(d_ours.row(i)));
        }
        cosine = d_cv.rows ? c / d_cv.rows : 0;
      }
      t << "| " << SizeName(sizes[k]) << " | " << described << " | " << std::fixed
        << std::setprecision(2) << best_cv << " | " << best_ours << " | " << std::setprecision(1)
        << best_cv / std::max(best_ours, 1e-6) << "x | " << std::setprecision(6) << cosine
        << " |\n";
      json.push_back({{"width", sizes[k].width},
                      {"height", sizes[k].height},
                      {"keypoints", described},
                      {"opencv_ms", best_cv},
                      {"aerograsp_ms", best_ours},
                      {"mean_cosine", cosine}});
    }
  }
  cv::setNumThreads(threads);
  context.Print(t.str());
  context.EmitJson(nlohmann::json{{"sift_descriptor", json}});
  return 0;
}

// Rectified grey pairs of the first `n` frames at each size (pairs[size index][frame]).
using SizedPairs = std::vector<std::vector<std::pair<cv::Mat, cv::Mat>>>;

// The first `n` frames, rectified at the native size, then resized to each of `sizes`.
SizedPairs PreparePairs(const Capture& capture, const RectifiedStereo& native,
                        const std::vector<cv::Size>& sizes, size_t n) {
  SizedPairs pairs(sizes.size());
  for (size_t i = 0; i < n; ++i) {
    const StereoFrame f = capture.Read(i);
    cv::Mat lg = f.left, rg = f.right, lr, rr;
    if (lg.channels() == 3) cv::cvtColor(f.left, lg, cv::COLOR_BGR2GRAY);
    if (rg.channels() == 3) cv::cvtColor(f.right, rg, cv::COLOR_BGR2GRAY);
    native.Rectify(lg, rg, &lr, &rr);
    for (size_t k = 0; k < sizes.size(); ++k) {
      cv::Mat l, r;
      const int interp = sizes[k].area() < lr.size().area() ? cv::INTER_AREA : cv::INTER_LINEAR;
      cv::resize(lr, l, sizes[k], 0, 0, interp);
      cv::resize(rr, r, sizes[k], 0, 0, interp);
      pairs[k].emplace_back(l, r);
    }
  }
  return pairs;
}

// Table 1's layout: detector columns, descriptor rows (label each), the own-detector extras,
// and every feature type measured ("detector+descriptor").
struct TableLayout {
  std::vector<std::string> detectors;
  std::vector<std::pair<std::string, std::string>> rows, extras;
  std::vector<std::string> types;
};

// The layout; without SURF built (with a warning) its column and row are left out.
TableLayout MakeLayout(CommandContext& context) {
  const auto has = [](const std::vector<std::string>& names, const std::string& name) {
    return std::find(names.begin(), names.end(), name) != names.end();
  };
  TableLayout l;
  l.detectors = {"fast", "sift", "surf"};
  l.rows = {{"sift", "SIFT descriptor"},
            {"brief", "BRIEF descriptor"},
            {"orb", "rBRIEF descriptor"},
            {"surf", "SURF descriptor"},
            {"daisy", "DAISY descriptor"}};
  if (!has(DetectorNames(), "surf")) {
    context.Warn("SURF is not built (AEROGRASP_WITH_SURF=OFF): its column and row are left out");
    l.detectors.pop_back();
    l.rows.erase(l.rows.begin() + 3);
  }
  l.extras = {{"akaze", "AKAZE (own detector)"},
              {"brisk", "BRISK (own detector)"},
              {"orb", "ORB (own detector)"}};
  for (const auto& [desc, label] : l.rows) {
    for (const std::string& det : l.detectors) l.types.push_back(det + "+" + desc);
  }
  for (const auto& [name, label] : l.extras) l.types.push_back(name + "+" + name);
  return l;
}

// (type, size index) -> its mean timings and counts.
using Cells = std::map<std::pair<std::string, int>, Cell>;

// Every type at every size: one untimed pass, then the mean over the frames.
Cells MeasureCells(const BenchFeaturesState& s, const std::vector<std::string>& types,
                   const std::vector<cv::Size>& sizes, const RectifiedStereo& native,
                   const SizedPairs& pairs, Progress* progress) {
  if (progress) progress->BeginStage("bench features", types.size() * sizes.size());
  Cells cells;
  size_t done = 0;
  for (const std::string& type : types) {
    FeatureOptions fo = s.features;
    fo.type = type;
    const FeatureExtractor extractor(fo);
    for (size_t k = 0; k < sizes.size(); ++k) {
      CheckCancelled(progress);
      const RectifiedStereo rect = Scaled(native, sizes[k]);
      Cell c;
      c.detector = fo.detector();
      c.descriptor = fo.descriptor();
      c.size = sizes[k];
      // One untimed pass on the first frame (allocations, lazy initialisation).
      ComputeStereoFeatures(pairs[k][0].first, pairs[k][0].second, rect, extractor, s.stereo);
      for (const auto& [left, right] : pairs[k]) {
        StereoTimings t;
        Stopwatch clock;
        const StereoFeatures sf =
            ComputeStereoFeatures(left, right, rect, extractor, s.stereo, cv::Rect(), &t);
        c.total_ms += clock.ElapsedMs();
        c.features_ms += t.features_ms;
        c.matching_ms += t.matching_ms;
        c.left_keypoints += sf.num_left;
        c.pairs += static_cast<double>(sf.size_pairs());
      }
      const double m = static_cast<double>(pairs[k].size());
      for (double* v : {&c.total_ms, &c.features_ms, &c.matching_ms, &c.left_keypoints, &c.pairs}) {
        *v /= m;
      }
      cells[{type, static_cast<int>(k)}] = c;
      if (progress) progress->Advance(++done);
    }
  }

  return cells;
}

// The Markdown tables, laid out like the paper's Table 1, then the extras and the pairs kept.
std::string MarkdownTables(const BenchFeaturesState& s, size_t n, const RectifiedStereo& native,
                           const TableLayout& layout, const std::vector<cv::Size>& sizes,
                           Cells& cells) {
  const std::vector<std::string>& detectors = layout.detectors;
  const auto& rows = layout.rows;
  const auto& extras = layout.extras;
  std::ostringstream t;
  t << "\nFeature detection + description (both images) + stereo matching and filtering, mean of "
    << n << " frame(s) of " << s.capture_path << " (" << native.width << "x" << native.height
    << " rectified, then resized), at most " << s.features.max_features
    << " keypoints per image\n\n";
  auto header = [&](std::ostream& o) {
    o << "| |";
    for (const std::string& det : detectors) {
      for (const cv::Size& size : sizes) {
        std::string name = det;
        std::transform(name.begin(), name.end(), name.begin(), ::toupper);
        o << " " << name << " detector " << SizeName(size) << " |";
      }
    }
    o << "\n|---|";
    for (size_t i = 0; i < detectors.size() * sizes.size(); ++i) o << "---|";
    o << "\n";
  };
  auto body = [&](std::ostream& o, bool seconds) {
    o << std::fixed << std::setprecision(seconds ? 3 : 0);
    for (const auto& [desc, label] : rows) {
      o << "| " << label << " |";
      for (const std::string& det : detectors) {
        for (size_t k = 0; k < sizes.size(); ++k) {
          const Cell& c = cells[{det + "+" + desc, static_cast<int>(k)}];
          if (seconds) {
            o << " " << c.total_ms / 1000.0 << " s |";
          } else {
            o << " " << c.pairs << " |";
          }
        }
      }
      o << "\n";
    }
  };
  header(t);
  body(t, true);
  t << "\nOwn detector + descriptor (extra rows)\n\n| |";
  for (const cv::Size& size : sizes) t << " " << SizeName(size) << " |";
  t << " pairs kept |\n|---|";
  for (size_t k = 0; k <= sizes.size(); ++k) t << "---|";
  t << "\n";
  for (const auto& [name, label] : extras) {
    t << "| " << label << " |" << std::setprecision(3);
    for (size_t k = 0; k < sizes.size(); ++k) {
      t << " " << cells[{name + "+" + name, static_cast<int>(k)}].total_ms / 1000.0 << " s |";
    }
    t << std::setprecision(0);
    for (size_t k = 0; k < sizes.size(); ++k) {
      t << (k ? " / " : " ") << cells[{name + "+" + name, static_cast<int>(k)}].pairs;
    }
    t << " |\n";
  }
  t << "\nMean stereo pairs kept per frame\n\n";
  header(t);
  body(t, false);
  return t.str();
}

// The measurements as --csv lines and the JSON summary.
void WriteCsvAndJson(const BenchFeaturesState& s, size_t n, const std::vector<std::string>& types,
                     const std::vector<cv::Size>& sizes, Cells& cells, CommandContext& context) {
  std::ostringstream csv;
  csv << "detector,descriptor,width,height,frames,features_ms,matching_ms,total_ms,left_keypoints,"
         "pairs\n";
  nlohmann::json json = {{"capture", s.capture_path},
                         {"frames", n},
                         {"max_features", s.features.max_features},
                         {"cells", nlohmann::json::array()}};
  for (const std::string& type : types) {
    for (size_t k = 0; k < sizes.size(); ++k) {
      const Cell& c = cells[{type, static_cast<int>(k)}];
      csv << c.detector << "," << c.descriptor << "," << c.size.width << "," << c.size.height << ","
          << n << "," << std::setprecision(4) << c.features_ms << "," << c.matching_ms << ","
          << c.total_ms << "," << std::setprecision(1) << c.left_keypoints << "," << c.pairs
          << "\n";
      json["cells"].push_back({{"detector", c.detector},
                               {"descriptor", c.descriptor},
                               {"width", c.size.width},
                               {"height", c.size.height},
                               {"features_ms", c.features_ms},
                               {"matching_ms", c.matching_ms},
                               {"total_ms", c.total_ms},
                               {"left_keypoints", c.left_keypoints},
                               {"pairs", c.pairs}});
    }
  }
  if (!s.csv.empty()) {
    WriteFileAtomic(s.csv, csv.str());
    context.Print("wrote " + s.csv + "\n");
  }
  context.EmitJson(json);
}

// `bench features`: the capture's frames prepared at each size, every feature type measured,
// then the tables, the CSV and the JSON.
int RunBenchFeatures(BenchFeaturesState& s, CommandContext& context) {
  s.cli->Apply();
  if (s.cli->wrote_config()) return 0;
  std::string error;
  if (!s.stereo.Check(&error)) throw UsageError(error);
  const std::vector<cv::Size> sizes = ParseSizes(s.sizes);
  const auto capture = Capture::Open(s.capture_path, s.capture);
  const size_t n = s.frames > 0 ? std::min<size_t>(s.frames, capture->size()) : capture->size();
  if (n == 0) throw Error("bench features: the capture " + s.capture_path + " has no frames");
  const RectifiedStereo native = RectifiedStereo::Compute(capture->calibration());
  const SizedPairs pairs = PreparePairs(*capture, native, sizes, n);
  if (s.sift_descriptor) return BenchSiftDescriptor(sizes, pairs, context);

  const TableLayout layout = MakeLayout(context);
  Cells cells = MeasureCells(s, layout.types, sizes, native, pairs, context.progress());
  context.Print(MarkdownTables(s, n, native, layout, sizes, cells));
  WriteCsvAndJson(s, n, layout.types, sizes, cells, context);
  return 0;
}

}  // namespace

void RegisterBenchFeaturesCommand(CLI::App& bench, RunFunction* run) {
  auto state = std::make_shared<BenchFeaturesState>();
  CLI::App* cmd = bench.add_subcommand(
      "features",
      "Paper Table 1: feature + stereo-filter time per detector x descriptor and image size "
      "(features.type is ignored: every pair is measured)");
  cmd->add_option("CAPTURE", state->capture_path, "Capture folder")->required()->type_name("PATH");
  cmd->add_option("--sizes", state->sizes, "Image sizes WIDTHxHEIGHT, comma-separated")
      ->capture_default_str();
  cmd->add_option("--frames", state->frames, "Use the first N frames (0 = all)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--csv", state->csv, "Also write the measurements as CSV to FILE");
  cmd->add_flag("--sift-descriptor", state->sift_descriptor,
                "Instead: OpenCV's SIFT descriptor against aerograsp's on 500/1000/2000 FAST "
                "keypoints, thread CPU ms per image");
  state->capture.Register(&state->registry);
  state->features.Register(&state->registry);
  state->stereo.Register(&state->registry);
  state->cli = std::make_unique<CliOptions>(cmd, &state->registry);
  cmd->callback([run, state] {
    *run = [state](CommandContext& context) { return RunBenchFeatures(*state, context); };
  });
}

}  // namespace aerograsp
