// Multi-frame tracks from stereo-filtered frame features (paper §3.2, Algorithm 1).
//
// 1. Frames are matched pairwise on their stable features' left descriptors (ratio test, mutual
//    best) and each pair is verified geometrically: PnP RANSAC of frame i's stereo 3D points
//    against frame j's pixels, then the inliers must also reproject into frame j's right image.
//    Sequential pairs (i, i+1) come first; pairs up to `window` apart and loop-closure pairs
//    between the last and first `loop_frames` frames of an orbit are added.
// 2. Algorithm 1 ("correlate back matches") extends the sequential matches m_i(i+1) to every
//    m_ij, j > i: a match of i to j-1 that continues in m_(j-1)j is a match of i to j.
// 3. Tracks are the connected sets of features linked by any verified match; a track with two
//    features in one frame is inconsistent and dropped; tracks seen in fewer than
//    `min_track_frames` frames (k = 3, as the paper argues) are dropped.
#pragma once

#include <array>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "modeling/geometry.h"
#include "modeling/runtime/stereo_features.h"

namespace aerograsp {

class OptionRegistry;
class Progress;

struct TrackOptions {
  // Lowe ratio for frame-to-frame descriptor matching.
  double ratio = 0.8;
  // Also match frames up to this many apart (1 = sequential only, as the paper).
  int window = 2;
  // Loop closure: match the last N frames with the first N (0 = off).
  int loop_frames = 4;
  // PnP RANSAC reprojection threshold for pair verification, px.
  double ransac_reproj_px = 2.0;
  // Fewest verified inliers for a frame pair to count.
  int min_pair_inliers = 20;
  // Drop tracks seen in fewer frames than this (paper: k = 3).
  int min_track_frames = 3;
  // Not registered; the build sets them in moving-object captures: candidate matches that moved
  // less than this in the left image and in disparity are the still room, not the object, px
  // (0 = keep all).
  double min_motion_px = 0;
  double min_motion_disparity_px = 0;

  bool Check(std::string* error) const;
  void Register(OptionRegistry* registry);
};

// A frame's stable features plus what the pipeline needs from its images.
struct FrameFeatures {
  std::string name;
  StereoFeatures stereo;
  std::vector<std::array<uint8_t, 3>> colors;  // RGB at each stable feature.
  cv::Mat thumbnail;  // Rectified left grey image, 160 px wide (the scene analysis' image test).
};

// How far stable feature `ka` of `a` lies from `kb` of `b`: in the rectified left image and in
// disparity, px. A still point of the room has both near zero between frames.
struct StereoMotion {
  double left_px = 0;
  double disparity_px = 0;
};
StereoMotion MotionBetween(const StereoFeatures& a, int ka, const StereoFeatures& b, int kb);

// Verified matches between two frames: pairs (feature in i, feature in j).
struct PairMatches {
  int i = 0, j = 0;
  std::vector<std::pair<int, int>> matches;
  Rigid3 j_from_i = Rigid3::Identity();  // Relative pose of the rectified left cameras.
  bool loop = false;
};

// Matches and verifies frames i and j. Returns false (and leaves `out` empty) when fewer than
// min_pair_inliers survive.
bool MatchFramePair(const FrameFeatures& fi, const FrameFeatures& fj, int i, int j,
                    const RectifiedStereo& rectified, int norm_type, const TrackOptions& options,
                    PairMatches* out);

// Algorithm 1. `sequential[i]` holds m_i(i+1) as pairs (feature in i, feature in i+1). Returns
// m_ij for every j > i, keyed by (i, j), including the sequential ones.
std::map<std::pair<int, int>, std::vector<std::pair<int, int>>> CorrelateBackMatches(
    const std::vector<std::vector<std::pair<int, int>>>& sequential);

struct Track {
  std::vector<std::pair<int, int>> observations;  // (frame, stable feature index), frame-sorted.
};

struct TrackStats {
  int num_tracks_raw = 0;          // Connected sets before filtering.
  int num_inconsistent = 0;        // Dropped: two features in one frame.
  int num_short = 0;               // Dropped: fewer than k frames.
  int num_tracks = 0;              // Kept.
  int num_correlated_matches = 0;  // Sum over Algorithm 1's m_ij.
};

// Union of all verified matches into tracks, filtered as described above.
std::vector<Track> BuildTracks(const std::vector<FrameFeatures>& frames,
                               const std::vector<PairMatches>& pairs, int min_track_frames,
                               TrackStats* stats);

}  // namespace aerograsp
