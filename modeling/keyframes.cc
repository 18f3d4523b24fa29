#include "modeling/keyframes.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "io/numeric.h"
#include "io/options.h"
#include "io/progress.h"

namespace aerograsp {
namespace {

// How much viewpoint `cand` adds to `key`, in units of the thresholds (>= 1: enough), and the
// turn between them, deg. False when the pair cannot be matched.
bool Novelty(const FrameFeatures& key, const FrameFeatures& cand, int i, int j,
             const RectifiedStereo& rectified, int norm_type, const TrackOptions& match,
             const KeyframeOptions& options, double scale, double* novelty, double* angle_deg) {
  PairMatches pair;
  if (!MatchFramePair(key, cand, i, j, rectified, norm_type, match, &pair)) return false;
  *angle_deg = Eigen::AngleAxisd(pair.j_from_i.rotation()).angle() * 180.0 / M_PI;
  std::vector<double> depth;
  for (const auto& [a, b] : pair.matches)
    depth.push_back(key.stereo.point_in_cam[static_cast<size_t>(a)].z());
  const double shift = pair.j_from_i.translation().norm() / std::max(1e-6, Median(depth));
  *novelty =
      std::max(*angle_deg / options.min_angle_deg, shift / options.min_baseline_ratio) / scale;
  return true;
}

}  // namespace

bool KeyframeOptions::Check(std::string* error) const { return CheckRegistered(*this, error); }

void KeyframeOptions::Register(OptionRegistry* r) {
  r->AddChoice("keyframes.mode", &mode,
               "auto: keep the frames that add viewpoint (video-rate captures); all: every frame");
  r->Add("keyframes.min_angle_deg", &min_angle_deg,
         "A frame turned by this much from the last keyframe adds viewpoint, deg")
      .Range(0.1, 90);
  r->Add("keyframes.min_baseline_ratio", &min_baseline_ratio,
         "... or moved by this fraction of the scene depth")
      .Range(0.001, 10);
  r->Add("keyframes.min_keyframes", &min_keyframes,
         "Fewest keyframes: a capture that moves little gets smaller thresholds")
      .Range(3, 100000);
}

nlohmann::json KeyframeSummary::ToJson() const {
  return {
      {"mode", mode},           {"frames_in", frames_in}, {"frames_examined", frames_examined},
      {"keyframes", keyframes}, {"unmatched", unmatched}, {"median_angle_deg", median_angle_deg}};
}

std::vector<int> SelectKeyframes(FrameSource* frames, const RectifiedStereo& rectified,
                                 int norm_type, const TrackOptions& match,
                                 const KeyframeOptions& options, Progress* progress,
                                 KeyframeSummary* summary) {
  const int n = frames->size();
  KeyframeSummary s;
  s.mode = ChoiceName(options.mode);
  s.frames_in = n;
  std::vector<int> keys;
  if (options.mode == KeyframeMode::kAll || n <= 3) {
    for (int p = 0; p < n; ++p) keys.push_back(p);
    s.frames_examined = s.keyframes = n;
    if (summary) *summary = s;
    return keys;
  }
  BeginStage(progress, "keyframes", static_cast<size_t>(n));
  std::vector<char> examined(static_cast<size_t>(n), 0);
  examined[0] = 1;
  std::vector<double> angles;
  auto walk = [&](double scale) {
    keys.assign(1, 0);
    angles.clear();
    s.unmatched = 0;
    int key = 0, step = 1;
    while (key < n - 1) {
      // The gap to the next keyframe lies in (lo, hi): lo adds too little, hi too much or cannot
      // be matched. Guesses are predicted from the motion per frame and always narrow the bracket.
      const int last = n - 1 - key;
      int lo = 0, hi = last + 1, gap = step, chosen = -1;
      bool hi_matched = false;
      double chosen_angle = -1, lo_angle = -1, hi_angle = -1;
      while (chosen < 0) {
        CheckCancelled(progress);
        if (lo + 1 >= hi) {
          if (hi <= last && hi_matched) {
            chosen = hi;  // Adds more than wanted, but nothing between adds enough.
            chosen_angle = hi_angle;
          } else if (lo >= 1) {
            chosen = lo;  // The next one cannot be matched: keep the link.
            chosen_angle = lo_angle;
          } else if (hi == 1) {
            chosen = 1;  // Cannot be matched to its predecessor: kept, the later stages decide.
            ++s.unmatched;
          }
          break;
        }
        gap = std::clamp(gap, lo + 1, hi - 1);
        const int cand = key + gap;
        // The candidates that follow if this one is kept, extracted alongside it.
        std::vector<int> ahead = {cand};
        if (cand + gap < n) ahead.push_back(cand + gap);
        frames->Prepare(ahead);
        for (int p : ahead) examined[static_cast<size_t>(p)] = 1;
        double novelty = 0, angle = 0;
        if (!Novelty(frames->Frame(key), frames->Frame(cand), key, cand, rectified, norm_type,
                     match, options, scale, &novelty, &angle)) {
          hi = gap;
          hi_matched = false;
          gap = std::max(lo + 1, gap / 2);
        } else if (novelty < 1.0) {
          lo = gap;
          lo_angle = angle;
          gap = std::min(
              4 * gap,
              std::max(gap + 1, static_cast<int>(std::ceil(gap / std::max(novelty, 0.05)))));
        } else if (novelty > 2.0) {
          hi = gap;
          hi_matched = true;
          hi_angle = angle;
          gap = static_cast<int>(gap / novelty);
        } else {
          chosen = gap;
          chosen_angle = angle;
        }
      }
      if (chosen < 0) break;  // The rest of the capture adds nothing to the last keyframe.
      if (chosen_angle >= 0) angles.push_back(chosen_angle);
      step = chosen;
      key += chosen;
      keys.push_back(key);
      Advance(progress, static_cast<size_t>(key));
    }
  };
  double scale = 1.0;
  walk(scale);
  // Too little motion in all for min_keyframes: shrink the thresholds in proportion.
  for (int pass = 0; pass < 3 && static_cast<int>(keys.size()) < options.min_keyframes; ++pass) {
    if (options.min_keyframes >= n) {
      keys.clear();
      for (int p = 0; p < n; ++p) keys.push_back(p);
      break;
    }
    scale *= std::max(0.05, 0.9 * static_cast<double>(keys.size()) / options.min_keyframes);
    walk(scale);
  }
  s.threshold_scale = scale;
  s.frames_examined = static_cast<int>(std::count(examined.begin(), examined.end(), 1));
  s.keyframes = static_cast<int>(keys.size());
  s.median_angle_deg = Median(angles);
  if (summary) *summary = s;
  return keys;
}

}  // namespace aerograsp
