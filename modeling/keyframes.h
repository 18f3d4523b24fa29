// Keyframe selection for video-rate captures: a frame is kept when it adds viewpoint.
//
// Walking the capture in order, each candidate frame is matched against the last keyframe
// (MatchFramePair: descriptor matches verified by stereo PnP RANSAC) and kept when the relative
// pose of the two left cameras (in a moving-object capture: of the object) has turned by at least
// `min_angle_deg`, or moved by at least `min_baseline_ratio` of the scene depth. The walk does not
// look at every frame: the step to the next candidate is predicted from the motion per frame
// seen so far, grows while candidates add too little and shrinks when one adds too much or cannot
// be matched, so a 1-deg-per-frame video costs features for little more than its keyframes.
// Frames are asked for through FrameSource, which may extract them on demand (and a few ahead, in
// parallel). A capture whose frames each add viewpoint already (an orbit 7.5 deg apart) keeps
// every frame. A capture whose whole motion gives fewer than `min_keyframes` is walked again with
// the thresholds scaled down in proportion (the frames already examined are reused). The
// non-keyframes are not used further (they do not refine the keyframes' poses).
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "modeling/tracks.h"

namespace aerograsp {

class OptionRegistry;
class Progress;

// kAuto ("auto"): keep the frames that add viewpoint; kAll ("all"): every frame is a keyframe.
enum class KeyframeMode { kAuto, kAll };
inline const std::vector<std::string>& ChoiceNames(KeyframeMode) {
  static const std::vector<std::string> names{"auto", "all"};
  return names;
}

struct KeyframeOptions {
  KeyframeMode mode = KeyframeMode::kAuto;
  // A frame turned by this much from the last keyframe adds viewpoint, deg.
  double min_angle_deg = 5.0;
  // ... or moved by this fraction of the median depth of its matched points.
  double min_baseline_ratio = 0.08;
  // A capture that moves little in all (an object turned a few tens of degrees by hand) still
  // gets this many keyframes: the thresholds shrink until it does (or every frame is kept).
  int min_keyframes = 30;

  bool Check(std::string* error) const;
  void Register(OptionRegistry* registry);
};

// Frames by position 0..size()-1 in the capture's order (after build.frame_step).
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual int size() const = 0;
  // Makes the frames at these positions available (extracting those not yet extracted, in
  // parallel). Frame(p) for a p not prepared prepares it alone.
  virtual void Prepare(const std::vector<int>& positions) = 0;
  virtual const FrameFeatures& Frame(int position) = 0;
};

struct KeyframeSummary {
  std::string mode;
  int frames_in = 0;        // Candidate frames (after build.frame_step).
  int frames_examined = 0;  // Frames whose features the selection needed.
  int keyframes = 0;
  int unmatched = 0;            // Keyframes kept because their predecessor could not be matched.
  double median_angle_deg = 0;  // Between consecutive keyframes.
  double threshold_scale = 1;   // Below 1 when the thresholds shrank for min_keyframes.

  nlohmann::json ToJson() const;
};

// Positions of the keyframes, increasing, the first frame always among them. `match` holds the
// frame-pair options of the matching stage (in a moving-object capture with its still-match
// filter). Throws CancelledError on cancel.
std::vector<int> SelectKeyframes(FrameSource* frames, const RectifiedStereo& rectified,
                                 int norm_type, const TrackOptions& match,
                                 const KeyframeOptions& options, Progress* progress,
                                 KeyframeSummary* summary);

}  // namespace aerograsp
