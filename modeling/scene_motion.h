// Which kind of capture a build has, and what in it is static relative to the rig.
//
// Two kinds of capture give an object model:
//   static-object  the rig moves around a still object (an orbit by hand or by drone): hardly any
//                  feature stays at one pixel over the capture.
//   moving-object  the rig and the room stay still while the object moves (a turntable, turned by
//                  hand): the room's features stay at the same pixel with the same disparity in
//                  frames far apart in time, the object's do not.
//
// A stable stereo feature of frame i is *static* when a feature with a matching descriptor lies
// within `static_px` of its left pixel and `static_disparity_px` of its disparity in at least
// `min_static_probes` (and at least `min_static_fraction` of) the probe frames: `probes` frames
// spread evenly over the capture, leaving out those within `probe_gap` frames of i (the object
// may pause for a moment; it does not pause in the far frames too). In a moving-object capture
// the static features are removed before matching; what then moves independently of the object
// (hands) is left to the frame-pair verification and the adjustment's outlier removal, and what no
// automation can decide to per-frame masks (build.h).
//
// Two more measures come from pairs of frames half the capture apart (the first half against the
// second):
//   still edges      the fraction of the strong-gradient pixels of one image that the other keeps:
//                    the same (exposure-normalised) grey level, the same gradient and the same
//                    5x5 neighbourhood. Measured on the cameras' whole left images when the build
//                    passes the capture (a verged rig's rectified view can crop the room away),
//                    else on the rectified thumbnails. A still room keeps its edges even where it
//                    has few stable features (a tiled floor); an orbit keeps few: the silhouette
//                    of the object centred in every view (1-3 % in rendered orbits), the rim of a
//                    round plain table centred under the orbit (23 % in one).
//   in-view motion   the share of a frame's features that reappear, moved (median shift at least
//                    3 `static_px`), under one rigid motion turning at most `in_view_max_turn_deg`
//                    (modeling/object_motion.h): the object moved before the rig but kept facing
//                    it. An orbit or a turntable turns it away; an approach changes its scale.
// In "auto" mode the capture is moving-object when
//   - at least `moving_fraction` of the features are static (a turntable's room), or
//   - at least `moving_edge_fraction` of the edges are still (a still room with few features), or
//   - at least `in_view_edge_fraction` of the edges are still and the in-view motion holds at
//     least `in_view_motion_fraction` of the features (an object turned a little by hand before a
//     still rig whose view shows little of the room: the real tea box).
// A still camera over a still room (the EuRoC frames) is moving-object by the first rule; such a
// scene is modelled with static-object set.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "modeling/tracks.h"

namespace aerograsp {

class Capture;
class OptionRegistry;
class Progress;

// Who moves: decided from the capture ("auto"), the rig around a still object ("static-object"),
// or the object before a still rig ("moving-object").
enum class SceneMode { kAuto, kStaticObject, kMovingObject };
inline const std::vector<std::string>& ChoiceNames(SceneMode) {
  static const std::vector<std::string> names{"auto", "static-object", "moving-object"};
  return names;
}

struct SceneOptions {
  SceneMode mode = SceneMode::kAuto;
  // Probe frames spread over the capture for the static test.
  int probes = 10;
  // Probe frames closer than this to the tested frame are not used.
  int probe_gap = 4;
  // Largest left-pixel and disparity change of a static feature between frames, px.
  double static_px = 1.5;
  double static_disparity_px = 1.0;
  // A feature is static when it recurs in this many probe frames and this fraction of them.
  int min_static_probes = 2;
  double min_static_fraction = 0.3;
  // auto: moving-object when at least this fraction of all features is static...
  double moving_fraction = 0.15;
  // ... or at least this fraction of the image edges stays still...
  double moving_edge_fraction = 0.4;
  // ... or at least this fraction of the edges stays still and the object moves in view: its
  // features reappear moved under one rigid motion turning at most in_view_max_turn_deg, at least
  // in_view_motion_fraction of them.
  double in_view_edge_fraction = 0.03;
  double in_view_motion_fraction = 0.2;
  double in_view_max_turn_deg = 30;

  bool Check(std::string* error) const;
  void Register(OptionRegistry* registry);
};

struct SceneReport {
  SceneMode scene = SceneMode::kStaticObject;  // kStaticObject or kMovingObject, never kAuto.
  bool decided_automatically = true;
  int features_total = 0;
  int features_static = 0;
  double static_fraction = 0;
  double static_edge_fraction = 0;
  bool edges_from_full_view = false;  // Still edges measured on the whole left images.
  double in_view_motion_fraction = 0;
  // Per frame, per stable feature: 1 when static.
  std::vector<std::vector<char>> is_static;
};

// The static test of one frame against a set of probe frames (kept as copies). `positions` are
// the probes' positions in the capture's order; a probe within SceneOptions::probe_gap of the
// tested frame's position is not used. Thread-compatible: Flags() may run in parallel.
class StaticFeatureTest {
 public:
  StaticFeatureTest(const std::vector<FrameFeatures>& probes, std::vector<int> positions,
                    int norm_type, const SceneOptions& options);
  ~StaticFeatureTest();
  // Per stable feature of `frame` (at `position`): 1 when static.
  std::vector<char> Flags(const FrameFeatures& frame, int position) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// `count` positions (at most) spread evenly over 0..n-1, the first and last among them.
std::vector<int> SpreadPositions(int n, int count);

// Finds the static features of `frames` and decides the kind of capture. Parallel over frames.
// With `capture` and the capture frame index of each of `frames`, the still edges are measured on
// the capture's left images (read again, in order, for the frames the test compares).
SceneReport AnalyseScene(const std::vector<FrameFeatures>& frames, int norm_type,
                         const SceneOptions& options, int threads, Progress* progress,
                         const Capture* capture = nullptr,
                         const std::vector<int>* frame_indices = nullptr);

// Keeps the stable features of `frame` whose `keep` entry is non-zero (all per-pair arrays).
void KeepFeatures(FrameFeatures* frame, const std::vector<char>& keep);

}  // namespace aerograsp
