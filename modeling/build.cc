#include "modeling/build.h"

#include <cmath>

#include "io/error.h"
#include "io/options.h"
#include "io/progress.h"
#include "modeling/parallel.h"

namespace aerograsp {

bool BuildOptions::Check(std::string* error) const {
  // The ranges of every stage's options, then each stage's relations between its options.
  return CheckRegistered(*this, error) && features.Check(error) && stereo.Check(error) &&
         scene.Check(error) && keyframes.Check(error) && tracks.Check(error) && ba.Check(error) &&
         segment.Check(error) && colmap.Check(error) && quality.Check(error);
}

void BuildOptions::Register(OptionRegistry* r) {
  r->Add("build.frame_step", &frame_step, "Use every n-th frame of the capture").Range(1, 1000);
  r->Add("build.min_stable_features", &min_stable_features,
         "Fewest stable stereo features (all frames) to model an object")
      .Min(0);
  r->Add("build.max_point_error_px", &max_point_error_px,
         "Drop points whose mean reprojection error exceeds this after adjustment, px")
      .Range(0.05, 100);
  r->Add("build.max_descriptors_per_point", &max_descriptors_per_point,
         "Most descriptors kept per model point")
      .Range(1, 16);
  r->Add("build.num_threads", &num_threads, "Threads for per-frame work (0 = all cores)")
      .Range(0, 256);
  r->Add("build.keep_observations", &keep_observations, "Keep 2D observations in the model");
  r->Add("build.name", &name, "Object name (default: the capture folder's name)");
  r->AddChoice("build.backend", &backend,
               "Triangulation and bundle adjustment: in-process Ceres or the colmap program");
  features.Register(r);
  stereo.Register(r);
  scene.Register(r);
  keyframes.Register(r);
  tracks.Register(r);
  ba.Register(r);
  segment.Register(r);
  colmap.Register(r);
  quality.Register(r);
}

namespace {

// The capture frames a build may use: every frame_step-th; throws when there are fewer than 3.
std::vector<int> CandidateFrames(const Capture& capture, const BuildOptions& options) {
  std::vector<int> candidates;
  for (size_t i = 0; i < capture.size(); i += static_cast<size_t>(options.frame_step)) {
    candidates.push_back(static_cast<int>(i));
  }
  if (candidates.size() < 3) {
    throw Error(capture.path() + ": " + std::to_string(candidates.size()) +
                " frames; a model needs at least 3");
  }
  return candidates;
}

// The kind of capture as decided before the keyframes, and the probe's report when it decided it
// automatically (its edge and motion statistics then stand for the scene stage).
struct SceneProbe {
  SceneMode kind = SceneMode::kAuto;
  SceneReport report;
  bool probed = false;
};

// The features stage. The kind of capture comes before the keyframes (in a moving-object capture
// the still room says "no motion"): decided on probe frames spread over the capture, or on all
// frames when every frame is used (`select` false: all of them are extracted now).
SceneProbe ProbeScene(const Capture& capture, const std::vector<int>& candidates, bool select,
                      const BuildOptions& options, int threads, Progress* progress,
                      FrameExtractor* extractor) {
  const int n = static_cast<int>(candidates.size());
  SceneProbe probe;
  probe.kind = options.scene.mode;
  if (!select) {
    extractor->PrepareAll();
  } else if (probe.kind != SceneMode::kStaticObject) {
    const std::vector<int> positions = SpreadPositions(n, 2 * options.scene.probes);
    BeginStage(progress, "features", positions.size());
    extractor->Prepare(positions);
    std::vector<FrameFeatures> probe_frames;
    for (int p : positions) probe_frames.push_back(extractor->Frame(p));
    SceneOptions probe_options = options.scene;
    const double spacing = positions.size() > 1 ? double(n - 1) / (positions.size() - 1) : 1.0;
    probe_options.probe_gap = static_cast<int>(std::floor(options.scene.probe_gap / spacing));
    std::vector<int> probe_indices;
    for (int p : positions) probe_indices.push_back(candidates[static_cast<size_t>(p)]);
    probe.report = AnalyseScene(probe_frames, extractor->norm_type(), probe_options, threads,
                                nullptr, &capture, &probe_indices);
    probe.kind = probe.report.scene;
    probe.probed = options.scene.mode == SceneMode::kAuto;
    // The keyframes of a moving-object capture are chosen by the object's motion alone.
    if (probe.kind == SceneMode::kMovingObject) {
      extractor->RemoveStatic(std::make_shared<StaticFeatureTest>(
          probe_frames, positions, extractor->norm_type(), options.scene));
    }
  }
  return probe;
}

// The keyframes stage: the frames that add viewpoint (every candidate unless `select`), taken
// out of the extractor; throws when they have too few stable features or are fewer than 3.
FrameSet TakeKeyframes(const Capture& capture, bool select, SceneMode kind,
                       const BuildOptions& options, Progress* progress, FrameExtractor* extractor,
                       BuildSummary* summary) {
  const int n = extractor->size();
  std::vector<int> keys;
  if (select) {
    keys = SelectKeyframes(extractor, extractor->rectified(), extractor->norm_type(),
                           MatchOptionsFor(kind, options), options.keyframes, progress,
                           &summary->keyframes);
  } else {
    for (int p = 0; p < n; ++p) keys.push_back(p);
    summary->keyframes.mode = ChoiceName(options.keyframes.mode);
    summary->keyframes.frames_in = summary->keyframes.frames_examined =
        summary->keyframes.keyframes = n;
  }
  FrameSet set = extractor->Take(keys, &summary->features);
  if (select) {
    Message(progress, "keyframes: " + std::to_string(keys.size()) + " of " + std::to_string(n) +
                          " frames (" + std::to_string(summary->features.frames_extracted) +
                          " examined)");
  }
  if (summary->features.stable_total < options.min_stable_features) {
    throw Error(capture.path() +
                ": too few stable features: " + std::to_string(summary->features.stable_total) +
                " in " + std::to_string(set.frames.size()) + " frames (need " +
                std::to_string(options.min_stable_features) + "); the object needs texture");
  }
  if (set.frames.size() < 3) {
    throw Error(capture.path() + ": only " + std::to_string(set.frames.size()) +
                " keyframes: the views hardly change over the capture (to use every frame: "
                "--keyframes.mode all)");
  }
  return set;
}

// The scene stage: the kind of capture on the keyframes; in a moving-object capture the static
// room is removed from `set`.
SceneReport AnalyseKeyframes(const Capture& capture, const SceneProbe& probe,
                             const BuildOptions& options, int threads, Progress* progress,
                             FrameSet* set, BuildSummary* summary) {
  SceneOptions scene_options = options.scene;
  if (probe.kind != SceneMode::kAuto) scene_options.mode = probe.kind;
  // After a probe pass its edge and motion statistics stand, so the images are not read again.
  SceneReport scene =
      AnalyseScene(set->frames, set->norm_type, scene_options, threads, progress,
                   probe.probed ? nullptr : &capture, probe.probed ? nullptr : &set->indices);
  if (probe.probed) {
    scene.decided_automatically = true;
    scene.static_fraction = probe.report.static_fraction;
    scene.static_edge_fraction = probe.report.static_edge_fraction;
    scene.in_view_motion_fraction = probe.report.in_view_motion_fraction;
  }
  RemoveStaticFeatures(scene, options, set);
  summary->scene = scene;
  summary->scene.is_static.clear();
  Message(progress,
          "scene: " + ChoiceName(scene.scene) + " (" + std::to_string(scene.features_static) +
              " of " + std::to_string(scene.features_total) + " features static, " +
              std::to_string(static_cast<int>(std::lround(100 * scene.static_edge_fraction))) +
              " % of the image edges still)");
  return scene;
}

// What a refusal adds when the still room is most of what the rig sees ("" otherwise).
std::string RoomHint(const SceneReport& scene) {
  const double room_fraction =
      scene.features_total ? double(scene.features_static) / scene.features_total : 0.0;
  return scene.scene == SceneMode::kMovingObject && room_fraction > 0.5
             ? " (moving-object capture: " +
                   std::to_string(static_cast<int>(std::lround(100 * room_fraction))) +
                   " % of the features are the still room, so the object fills too little of the "
                   "view; bring the "
                   "rig closer or mask the room)"
             : std::string();
}

// The tracks stage; its refusal carries `room_hint`.
LinkedFrames LinkTracksWithHint(const FrameSet& set, const std::vector<PairMatches>& pairs,
                                const TrackOptions& track_options, SceneMode scene,
                                const std::string& room_hint, Progress* progress,
                                TrackStageSummary* summary) {
  try {
    return LinkTracks(set, pairs, track_options, scene, progress, summary);
  } catch (const CancelledError&) {
    throw;
  } catch (const Error& e) {
    throw Error(e.what() + room_hint);
  }
}

// Quality report: a model that cannot be right is refused with its cause (with
// quality.allow_partial it is kept, flagged partial, with a warning).
void AssessQuality(const Capture& capture, const BuildOptions& options,
                   const AdjustedPoints& adjusted, const SegmentationResult& seg,
                   const std::string& room_hint, Progress* progress, BuildResult* result) {
  result->quality = AssessModel(result->model, result->summary.adjustment.report.rms_after_px,
                                adjusted.fit.frame_scales, seg.up_source, options.quality);
  if (!result->quality.problems.empty()) {
    if (!options.quality.allow_partial) {
      std::string why;
      for (const auto& p : result->quality.problems) why += (why.empty() ? "" : "; ") + p;
      throw Error(capture.path() + ": no model saved: " + why + room_hint +
                  " (--quality.allow_partial saves it flagged partial)");
    }
    result->quality.partial = true;
    Message(progress, "warning: partial model: " + result->quality.problems.front());
  }
}

}  // namespace

BuildResult BuildModel(const Capture& capture, const BuildOptions& options, Progress* progress) {
  std::string error;
  if (!options.Check(&error)) throw Error(error);
  // A missing colmap program is reported before any work is done.
  if (options.backend == BuildBackend::kColmap && options.colmap.import_path.empty()) {
    ResolveColmapProgram(options.colmap.program);
  }
  BuildResult result;
  BuildSummary& summary = result.summary;
  Stopwatch total_clock, clock;
  auto lap = [&](const char* stage) {
    summary.time_s.emplace_back(stage, clock.ElapsedSeconds());
    clock.Restart();
  };
  const int threads = ThreadCount(options.num_threads);

  const std::vector<int> candidates = CandidateFrames(capture, options);
  FrameExtractor extractor(capture, candidates, options, threads, progress);
  const bool select = options.keyframes.mode == KeyframeMode::kAuto && candidates.size() > 3;
  const SceneProbe probe =
      ProbeScene(capture, candidates, select, options, threads, progress, &extractor);
  lap("features");
  FrameSet set =
      TakeKeyframes(capture, select, probe.kind, options, progress, &extractor, &summary);
  lap("keyframes");
  const SceneReport scene =
      AnalyseKeyframes(capture, probe, options, threads, progress, &set, &summary);
  lap("scene");

  const std::string room_hint = RoomHint(scene);
  const TrackOptions track_options = MatchOptionsFor(scene.scene, options);
  const std::vector<PairMatches> pairs =
      MatchFrames(set, track_options, threads, progress, &summary.matching);
  lap("matching");
  LinkedFrames linked = LinkTracksWithHint(set, pairs, track_options, scene.scene, room_hint,
                                           progress, &summary.tracks);
  lap("tracks");
  const AdjustedPoints adjusted =
      AdjustAndScale(capture, set, &linked, options, progress, &summary.adjustment, &summary.scale);
  lap("bundle_adjustment");
  const SegmentationResult seg =
      SegmentPoints(set, linked, adjusted, options, scene.scene, progress, &summary.segmentation);
  lap("segmentation");
  BeginStage(progress, "model", 0);
  AssembleModel(capture, set, linked, adjusted, seg, options, &result, &summary.model,
                &summary.adjustment);
  lap("model");

  AssessQuality(capture, options, adjusted, seg, room_hint, progress, &result);
  summary.quality = result.quality;
  summary.time_s.emplace_back("total", total_clock.ElapsedSeconds());
  result.model.statistics = summary.ToJson();
  return result;
}

}  // namespace aerograsp
