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

  std::vector<int> candidates;
  for (size_t i = 0; i < capture.size(); i += static_cast<size_t>(options.frame_step)) {
    candidates.push_back(static_cast<int>(i));
  }
  if (candidates.size() < 3) {
    throw Error(capture.path() + ": " + std::to_string(candidates.size()) +
                " frames; a model needs at least 3");
  }
  const int n = static_cast<int>(candidates.size());
  FrameExtractor extractor(capture, candidates, options, threads, progress);
  const bool select = options.keyframes.mode == KeyframeMode::kAuto && n > 3;

  // The kind of capture comes before the keyframes (in a moving-object capture the still room
  // says "no motion"): decided on probe frames spread over the capture, or on all frames when
  // every frame is used.
  SceneMode kind = options.scene.mode;
  SceneReport probe_report;
  bool probed = false;
  if (!select) {
    extractor.PrepareAll();
  } else if (kind != SceneMode::kStaticObject) {
    const std::vector<int> positions = SpreadPositions(n, 2 * options.scene.probes);
    BeginStage(progress, "features", positions.size());
    extractor.Prepare(positions);
    std::vector<FrameFeatures> probe_frames;
    for (int p : positions) probe_frames.push_back(extractor.Frame(p));
    SceneOptions probe_options = options.scene;
    const double spacing = positions.size() > 1 ? double(n - 1) / (positions.size() - 1) : 1.0;
    probe_options.probe_gap = static_cast<int>(std::floor(options.scene.probe_gap / spacing));
    std::vector<int> probe_indices;
    for (int p : positions) probe_indices.push_back(candidates[static_cast<size_t>(p)]);
    probe_report = AnalyseScene(probe_frames, extractor.norm_type(), probe_options, threads,
                                nullptr, &capture, &probe_indices);
    kind = probe_report.scene;
    probed = options.scene.mode == SceneMode::kAuto;
    // The keyframes of a moving-object capture are chosen by the object's motion alone.
    if (kind == SceneMode::kMovingObject) {
      extractor.RemoveStatic(std::make_shared<StaticFeatureTest>(
          probe_frames, positions, extractor.norm_type(), options.scene));
    }
  }
  lap("features");

  // Keyframes: the frames that add viewpoint.
  std::vector<int> keys;
  if (select) {
    keys = SelectKeyframes(&extractor, extractor.rectified(), extractor.norm_type(),
                           MatchOptionsFor(kind, options), options.keyframes, progress,
                           &summary.keyframes);
  } else {
    for (int p = 0; p < n; ++p) keys.push_back(p);
    summary.keyframes.mode = ChoiceName(options.keyframes.mode);
    summary.keyframes.frames_in = summary.keyframes.frames_examined = summary.keyframes.keyframes =
        n;
  }
  FrameSet set = extractor.Take(keys, &summary.features);
  if (select) {
    Message(progress, "keyframes: " + std::to_string(keys.size()) + " of " + std::to_string(n) +
                          " frames (" + std::to_string(summary.features.frames_extracted) +
                          " examined)");
  }
  if (summary.features.stable_total < options.min_stable_features) {
    throw Error(capture.path() +
                ": too few stable features: " + std::to_string(summary.features.stable_total) +
                " in " + std::to_string(set.frames.size()) + " frames (need " +
                std::to_string(options.min_stable_features) + "); the object needs texture");
  }
  if (set.frames.size() < 3) {
    throw Error(capture.path() + ": only " + std::to_string(set.frames.size()) +
                " keyframes: the views hardly change over the capture (to use every frame: "
                "--keyframes.mode all)");
  }
  lap("keyframes");

  // The scene: in a moving-object capture the static room is removed.
  SceneOptions scene_options = options.scene;
  if (kind != SceneMode::kAuto) scene_options.mode = kind;
  // After a probe pass its edge and motion statistics stand, so the images are not read again.
  SceneReport scene = AnalyseScene(set.frames, set.norm_type, scene_options, threads, progress,
                                   probed ? nullptr : &capture, probed ? nullptr : &set.indices);
  if (probed) {
    scene.decided_automatically = true;
    scene.static_fraction = probe_report.static_fraction;
    scene.static_edge_fraction = probe_report.static_edge_fraction;
    scene.in_view_motion_fraction = probe_report.in_view_motion_fraction;
  }
  RemoveStaticFeatures(scene, options, &set);
  summary.scene = scene;
  summary.scene.is_static.clear();
  Message(progress,
          "scene: " + ChoiceName(scene.scene) + " (" + std::to_string(scene.features_static) +
              " of " + std::to_string(scene.features_total) + " features static, " +
              std::to_string(static_cast<int>(std::lround(100 * scene.static_edge_fraction))) +
              " % of the image edges still)");
  lap("scene");

  // What a refusal adds when the still room is most of what the rig sees.
  const double room_fraction =
      scene.features_total ? double(scene.features_static) / scene.features_total : 0.0;
  const std::string room_hint =
      scene.scene == SceneMode::kMovingObject && room_fraction > 0.5
          ? " (moving-object capture: " +
                std::to_string(static_cast<int>(std::lround(100 * room_fraction))) +
                " % of the features are the still room, so the object fills too little of the "
                "view; bring the "
                "rig closer or mask the room)"
          : std::string();
  const TrackOptions track_options = MatchOptionsFor(scene.scene, options);
  const std::vector<PairMatches> pairs =
      MatchFrames(set, track_options, threads, progress, &summary.matching);
  lap("matching");
  LinkedFrames linked;
  try {
    linked = LinkTracks(set, pairs, track_options, scene.scene, progress, &summary.tracks);
  } catch (const CancelledError&) {
    throw;
  } catch (const Error& e) {
    throw Error(e.what() + room_hint);
  }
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

  // Quality report: a model that cannot be right is refused with its cause.
  result.quality = AssessModel(result.model, summary.adjustment.report.rms_after_px,
                               adjusted.fit.frame_scales, seg.up_source, options.quality);
  if (!result.quality.problems.empty()) {
    if (!options.quality.allow_partial) {
      std::string why;
      for (const auto& p : result.quality.problems) why += (why.empty() ? "" : "; ") + p;
      throw Error(capture.path() + ": no model saved: " + why + room_hint +
                  " (--quality.allow_partial saves it flagged partial)");
    }
    result.quality.partial = true;
    Message(progress, "warning: partial model: " + result.quality.problems.front());
  }
  summary.quality = result.quality;
  summary.time_s.emplace_back("total", total_clock.ElapsedSeconds());
  result.model.statistics = summary.ToJson();
  return result;
}

}  // namespace aerograsp
