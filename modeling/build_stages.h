// The stages of `aerograsp build` (modeling/build.h), one function each, in pipeline order:
//
//   features    FrameExtractor: rectify a frame (maps computed once), detect + describe both
//               images, keep the stereo-consistent pairs (modeling/runtime/stereo_features.h),
//               drop those a mask excludes; on demand and in parallel
//   keyframes   SelectKeyframes (modeling/keyframes.h): the frames that add viewpoint
//   scene       AnalyseScene (modeling/scene_motion.h): static- or moving-object capture; the
//               still room removed from the latter (RemoveStaticFeatures)
//   matching    MatchFrames: verified frame pairs, sequential, a small window, loop closure
//   tracks      LinkTracks: initial poses chained from the sequential pairs, Algorithm 1 and the
//               union of matches into tracks; tracks seen in fewer than k frames dropped
//   adjustment  AdjustAndScale: Ceres (stereo rig, metric; or left-only + SVD scale) or the
//               colmap program; points no longer seen in k frames dropped
//   segment     SegmentPoints: support plane, central cluster, crop box; the object frame
//   model       AssembleModel: representative descriptors per point, colours, views,
//               observations; then the quality report (modeling/quality.h)
// Each stage fills its part of the typed BuildSummary; each throws Error naming the capture and
// the cause when what it got cannot give a model, CancelledError on cancel. The frames of every
// stage after `keyframes` are positions in FrameSet::frames; world = the first keyframe's
// rectified left camera.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "io/capture.h"
#include "io/rectify.h"
#include "modeling/bundle_adjustment.h"
#include "modeling/keyframes.h"
#include "modeling/quality.h"
#include "modeling/scene_motion.h"
#include "modeling/segmentation.h"
#include "modeling/tracks.h"

namespace aerograsp {

struct BuildOptions;
struct BuildResult;
class FeatureExtractor;

// --- Typed summaries, one per stage; BuildSummary::ToJson() is what models store. -------------

struct FeatureStageSummary {
  int frames_total = 0;      // In the capture.
  int frames_candidate = 0;  // After build.frame_step.
  int frames_extracted = 0;  // Whose features were computed (keyframe selection skips some).
  int frames_used = 0;       // Keyframes.
  int frames_masked = 0;     // Keyframes with a mask.
  int features_masked = 0;   // Stable features a mask removed (keyframes).
  double left_per_frame = 0, right_per_frame = 0;
  int stable_total = 0;
  double stable_per_frame = 0;
};

struct MatchingSummary {
  int tried = 0, verified = 0, sequential = 0, loop = 0;
};

struct TrackStageSummary {
  int frames_registered = 0;
  std::vector<std::string> unlinked_frames;  // Names of frames no verified pair reaches.
  int k = 3;
  TrackStats stats;
};

struct AdjustmentSummary {
  std::string backend;  // "ceres" or "colmap"
  std::string mode;     // BundleOptions::mode
  BundleReport report;
  nlohmann::json backend_report = nlohmann::json::object();  // The colmap backend's own report.
  int points_dropped_for_error = 0;
};

struct ScaleSummary {
  bool stereo_rig = true;  // Metric by construction; false for left-only.
  double svd_fit = 1.0;    // Scale the per-frame stereo points give.
  std::string svd_fit_frame;
  double svd_fit_score_mm = 0;
};

struct SegmentationSummary {
  std::string mode, up_from;
  int support_plane_points = 0, points_before = 0, points_kept = 0;
};

struct ModelStageSummary {
  int points = 0, descriptors = 0;
  Eigen::Vector3d bbox_mm = Eigen::Vector3d::Zero();
};

struct BuildSummary {
  FeatureStageSummary features;
  KeyframeSummary keyframes;
  SceneReport scene;  // Without the per-feature flags.
  MatchingSummary matching;
  TrackStageSummary tracks;
  AdjustmentSummary adjustment;
  ScaleSummary scale;
  SegmentationSummary segmentation;
  ModelStageSummary model;
  BuildQuality quality;
  std::vector<std::pair<std::string, double>> time_s;  // Per stage, in order, then "total".

  // Seconds spent in `stage` ("features", ..., "total"); 0 when it did not run.
  double Seconds(const std::string& stage) const;
  // The keys models have always stored (frames_used, pairs, tracks, bundle_adjustment, ...).
  nlohmann::json ToJson() const;
};

// --- Data passed between stages. ----------------------------------------------------------------

// The keyframes' features and where they came from.
struct FrameSet {
  std::string capture_path;
  RectifiedStereo rect;
  int norm_type = 0;
  std::vector<int> indices;  // Capture frame index of each frame.
  std::vector<FrameFeatures> frames;
};

// Stable stereo features of the candidate frames, extracted on demand (each at most once,
// several at a time in parallel) and kept until taken.
class FrameExtractor : public FrameSource {
 public:
  // `candidates`: capture frame indices, in order.
  FrameExtractor(const Capture& capture, std::vector<int> candidates, const BuildOptions& options,
                 int threads, Progress* progress);
  ~FrameExtractor() override;

  int size() const override { return static_cast<int>(candidates_.size()); }
  void Prepare(const std::vector<int>& positions) override;
  const FrameFeatures& Frame(int position) override;
  // Every candidate, with progress as the "features" stage.
  void PrepareAll();
  // From now on, and for the frames already extracted, Frame() leaves out the features `test`
  // finds static (a moving-object capture's still room, for keyframe selection); Take() returns
  // every feature (the scene stage decides on the keyframes).
  void RemoveStatic(std::shared_ptr<const StaticFeatureTest> test);

  const RectifiedStereo& rectified() const { return rect_; }
  int norm_type() const { return norm_type_; }
  int extracted() const { return static_cast<int>(frames_.size()); }
  // The frames at these positions (extracted if needed), moved out, with the stage's summary.
  FrameSet Take(const std::vector<int>& positions, FeatureStageSummary* summary);

 private:
  struct Extracted {
    FrameFeatures features;
    bool masked = false;
    int removed_by_mask = 0;
    std::unique_ptr<FrameFeatures> moving;  // Without the static features, when a test is set.
  };
  void ApplyStaticTest(int position, Extracted* e) const;
  Extracted ExtractOne(int position, FeatureExtractor* extractor) const;
  // Extracts the frames at `todo` (none extracted yet) in parallel, advancing `bar` if given.
  void Extract(const std::vector<int>& todo, Progress* bar);

  const Capture& capture_;
  std::vector<int> candidates_;
  const BuildOptions& options_;
  int threads_;
  Progress* progress_;
  RectifiedStereo rect_;
  int norm_type_ = 0;
  std::map<int, Extracted> frames_;
  std::vector<std::unique_ptr<FeatureExtractor>> extractors_;
  std::shared_ptr<const StaticFeatureTest> static_test_;
};

// Frame-pair options for this kind of capture: in a moving-object capture, matches that did not
// move are the still room and are dropped.
TrackOptions MatchOptionsFor(SceneMode scene, const BuildOptions& options);

// Removes the features the scene analysis found static (moving-object captures); throws when
// too few remain.
void RemoveStaticFeatures(const SceneReport& scene, const BuildOptions& options, FrameSet* set);

std::vector<PairMatches> MatchFrames(const FrameSet& set, const TrackOptions& options, int threads,
                                     Progress* progress, MatchingSummary* summary);

struct LinkedFrames {
  std::vector<Rigid3> left_rect_from_world;  // Initial poses, chained from the sequential pairs.
  std::vector<char> registered;  // Linked to the first frame (the adjustment may unset).
  std::vector<Track> tracks;
};
LinkedFrames LinkTracks(const FrameSet& set, const std::vector<PairMatches>& pairs,
                        const TrackOptions& options, SceneMode scene, Progress* progress,
                        TrackStageSummary* summary);

struct AdjustedPoints {
  BundleProblem problem;  // Adjusted poses and points (metric), with the active observations.
  StereoScaleFit fit;
  std::vector<std::vector<int>> point_frames;  // Frames that still observe each track.
  std::vector<double> point_error_px;          // Mean reprojection error of each track.
  std::vector<double> point_sigma_m;           // Each track's largest position standard deviation.
  std::vector<int> good_points;                // Tracks still seen in k frames.
};
AdjustedPoints AdjustAndScale(const Capture& capture, const FrameSet& set, LinkedFrames* linked,
                              const BuildOptions& options, Progress* progress,
                              AdjustmentSummary* adjustment, ScaleSummary* scale);

SegmentationResult SegmentPoints(const FrameSet& set, const LinkedFrames& linked,
                                 const AdjustedPoints& adjusted, const BuildOptions& options,
                                 SceneMode scene, Progress* progress, SegmentationSummary* summary);

// Fills result->model (all but the quality report), result->left_rect_from_world, frame_indices and
// object_from_world.
void AssembleModel(const Capture& capture, const FrameSet& set, const LinkedFrames& linked,
                   const AdjustedPoints& adjusted, const SegmentationResult& segmentation,
                   const BuildOptions& options, BuildResult* result, ModelStageSummary* summary,
                   AdjustmentSummary* adjustment);

}  // namespace aerograsp
