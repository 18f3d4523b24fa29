// COLMAP's result, or an imported COLMAP model, mapped back into our BundleProblem.
#include <algorithm>
#include <cmath>
#include <map>

#include "io/error.h"
#include "io/numeric.h"
#include "io/progress.h"
#include "modeling/colmap_backend_internal.h"

namespace aerograsp {
namespace colmap_internal {
namespace {

// Linear (DLT) triangulation from rectified left observations; false when ill-posed or behind a
// camera.
bool TriangulateLeft(const BundleProblem& p, const std::vector<size_t>& obs, Eigen::Vector3d* out) {
  if (obs.size() < 2) return false;
  Eigen::MatrixXd A(2 * obs.size(), 4);
  for (size_t i = 0; i < obs.size(); ++i) {
    const auto& o = p.observations[obs[i]];
    const Eigen::Matrix<double, 3, 4> P =
        p.left_rect_from_world[static_cast<size_t>(o.frame)].matrix().topRows<3>();
    const double x = (o.x - p.cx) / p.f, y = (o.y - p.cy) / p.f;
    A.row(static_cast<Eigen::Index>(2 * i)) = x * P.row(2) - P.row(0);
    A.row(static_cast<Eigen::Index>(2 * i + 1)) = y * P.row(2) - P.row(1);
  }
  const Eigen::Vector4d X =
      Eigen::JacobiSVD<Eigen::MatrixXd>(A, Eigen::ComputeFullV).matrixV().col(3);
  if (std::abs(X.w()) < 1e-12) return false;
  *out = X.head<3>() / X.w();
  for (size_t i : obs) {
    if ((p.left_rect_from_world[static_cast<size_t>(p.observations[i].frame)] * *out).z() <= 0)
      return false;
  }
  return true;
}

}  // namespace

ObservationIndex IndexObservations(const BundleProblem& problem) {
  ObservationIndex index;
  for (size_t i = 0; i < problem.observations.size(); ++i) {
    const auto& o = problem.observations[i];
    index[{o.frame, o.point, o.camera}] = i;
  }
  return index;
}

Mapping ApplyReconstruction(const ColmapReconstruction& rec, const ImageLayout& layout,
                            const std::vector<Track>& tracks, const ObservationIndex& obs_index,
                            const std::vector<char>& used, double scale,
                            const Rigid3& world_from_colmap, BundleProblem* problem) {
  Mapping m;
  const size_t n = problem->left_rect_from_world.size();
  std::vector<char> registered(n, 0);
  const Rigid3 colmap_from_world = world_from_colmap.inverse();
  for (size_t f = 0; f < n; ++f) {
    if (!used[f]) continue;
    auto it = rec.images.find(layout.left_id[f]);
    if (it == rec.images.end()) {
      m.unregistered.push_back(static_cast<int>(f));
      continue;
    }
    Rigid3 cam_from_colmap = it->second.CamFromWorld();
    cam_from_colmap.translation() *= scale;
    problem->left_rect_from_world[f] = cam_from_colmap * colmap_from_world;
    registered[f] = 1;
    ++m.frames_registered;
  }
  for (auto& o : problem->observations) o.active = false;
  auto point_id_of = [&](uint32_t image_id, int k) -> int64_t {
    auto it = rec.images.find(image_id);
    if (it == rec.images.end() || k < 0 ||
        static_cast<size_t>(k) >= it->second.point3D_ids.size()) {
      return -1;
    }
    return it->second.point3D_ids[static_cast<size_t>(k)];
  };
  for (size_t t = 0; t < tracks.size(); ++t) {
    std::map<int64_t, int> votes;
    for (const auto& [f, k] : tracks[t].observations) {
      if (!registered[static_cast<size_t>(f)]) continue;
      for (uint32_t id :
           {layout.left_id[static_cast<size_t>(f)], layout.right_id[static_cast<size_t>(f)]}) {
        const int64_t p = point_id_of(id, k);
        if (p >= 0 && rec.points.count(static_cast<uint64_t>(p))) ++votes[p];
      }
    }
    if (votes.empty()) continue;
    const int64_t best =
        std::max_element(votes.begin(), votes.end(), [](const auto& a, const auto& b) {
          return a.second < b.second;
        })->first;
    problem->point_in_world[t] =
        world_from_colmap * (scale * rec.points.at(static_cast<uint64_t>(best)).xyz);
    ++m.tracks_with_point;
    for (const auto& [f, k] : tracks[t].observations) {
      if (!registered[static_cast<size_t>(f)]) continue;
      for (int cam = 0; cam < 2; ++cam) {
        const uint32_t id = cam == 0 ? layout.left_id[static_cast<size_t>(f)]
                                     : layout.right_id[static_cast<size_t>(f)];
        auto it = obs_index.find({f, static_cast<int>(t), cam});
        if (it != obs_index.end() && point_id_of(id, k) == best) {
          problem->observations[it->second].active = true;
        }
      }
    }
  }
  return m;
}

std::vector<std::vector<std::pair<int, Eigen::Vector3d>>> StereoPointsOfActive(
    const BundleProblem& problem, const std::vector<FrameFeatures>& frames,
    const std::vector<Track>& tracks) {
  std::map<std::pair<int, int>, int> feature_of;  // (frame, track) -> stable feature.
  for (size_t t = 0; t < tracks.size(); ++t)
    for (const auto& [f, k] : tracks[t].observations) feature_of[{f, static_cast<int>(t)}] = k;
  std::vector<std::vector<std::pair<int, Eigen::Vector3d>>> out(frames.size());
  for (const auto& o : problem.observations) {
    if (!o.active || o.camera != 0) continue;
    const int k = feature_of.at({o.frame, o.point});
    out[static_cast<size_t>(o.frame)].emplace_back(
        o.point, frames[static_cast<size_t>(o.frame)].stereo.point_in_cam[static_cast<size_t>(k)]);
  }
  return out;
}

int RemoveOutliers(BundleProblem* problem, double max_px) {
  int removed = 0;
  for (auto& o : problem->observations) {
    if (o.active && problem->ReprojectionError(o) > max_px) {
      o.active = false;
      ++removed;
    }
  }
  return removed;
}

void CheckRegistered(const Mapping& m, int used_frames, const ColmapOptions& options,
                     const std::string& what) {
  const int need = static_cast<int>(std::ceil(options.min_registered_ratio * used_frames));
  if (m.frames_registered < need || m.frames_registered < 2) {
    throw Error(what + " registered only " + std::to_string(m.frames_registered) + " of " +
                std::to_string(used_frames) + " frames (need " + std::to_string(need) +
                ", colmap.min_registered_ratio " + Fixed(options.min_registered_ratio, 2) + ")");
  }
  if (m.tracks_with_point < 20) {
    throw Error(what + " gave 3D points for only " + std::to_string(m.tracks_with_point) +
                " tracks; a model needs at least 20");
  }
}

BundleReport ImportColmapModel(const std::vector<FrameFeatures>& frames,
                               const std::vector<Track>& tracks, const RectifiedStereo& rect,
                               const ColmapOptions& options, const BundleOptions& ba_options,
                               BundleProblem* problem, nlohmann::json* report, Progress* progress) {
  BeginStage(progress, "colmap import", 0);
  Stopwatch clock;
  const ColmapReconstruction rec = ReadColmapModel(options.import_path);
  const size_t n = frames.size();
  std::map<std::string, size_t> frame_of_stem;
  for (size_t f = 0; f < n; ++f) frame_of_stem[fs::path(frames[f].name).stem().string()] = f;
  std::vector<int> image_of_frame(n, -1);
  for (const auto& [id, im] : rec.images) {
    const fs::path name(im.name);
    // A right image of the same frame (right/NAME) must not stand in for the left one.
    if (name.parent_path().filename().string().find("right") != std::string::npos) continue;
    auto it = frame_of_stem.find(name.stem().string());
    if (it != frame_of_stem.end() && image_of_frame[it->second] < 0) {
      image_of_frame[it->second] = static_cast<int>(id);
    }
  }
  std::vector<char> used(n, 0);
  for (const auto& o : problem->observations) used[static_cast<size_t>(o.frame)] = 1;
  const Rigid3 initial_ref_pose = [&] {
    for (size_t f = 0; f < n; ++f)
      if (used[f] && image_of_frame[f] >= 0) return problem->left_rect_from_world[f];
    return Rigid3::Identity();
  }();
  Rigid3 left_rect_from_left = Rigid3::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      left_rect_from_left.linear()(r, c) = rect.left_rect_from_left_R(r, c);
  Mapping m;
  int used_frames = 0, ref = -1;
  std::vector<char> registered(n, 0);
  for (size_t f = 0; f < n; ++f) {
    if (!used[f]) continue;
    ++used_frames;
    if (image_of_frame[f] < 0) {
      m.unregistered.push_back(static_cast<int>(f));
      continue;
    }
    problem->left_rect_from_world[f] =
        left_rect_from_left *
        rec.images.at(static_cast<uint32_t>(image_of_frame[f])).CamFromWorld();
    if (ref < 0) ref = static_cast<int>(f);
    registered[f] = 1;
    ++m.frames_registered;
  }
  if (ref >= 0) {
    const Rigid3 world_from_ref = problem->left_rect_from_world[static_cast<size_t>(ref)].inverse();
    for (size_t f = 0; f < n; ++f)
      if (registered[f])
        problem->left_rect_from_world[f] = problem->left_rect_from_world[f] * world_from_ref;
  }
  // Our tracks, triangulated from the imported poses (COLMAP's scale).
  std::vector<std::vector<size_t>> left_obs(tracks.size());
  for (size_t i = 0; i < problem->observations.size(); ++i) {
    auto& o = problem->observations[i];
    o.active = registered[static_cast<size_t>(o.frame)] != 0;
    if (o.active && o.camera == 0) left_obs[static_cast<size_t>(o.point)].push_back(i);
  }
  for (size_t t = 0; t < tracks.size(); ++t) {
    Eigen::Vector3d X;
    if (TriangulateLeft(*problem, left_obs[t], &X)) {
      problem->point_in_world[t] = X;
      ++m.tracks_with_point;
    } else {
      for (auto& o : problem->observations)
        if (o.point == static_cast<int>(t)) o.active = false;
    }
  }
  CheckRegistered(m, used_frames, options, options.import_path + ": the COLMAP model");
  // Metric from the stereo pairs (the paper's SVD fit), in our initial world.
  const StereoScaleFit fit =
      FitScaleToStereo(*problem, StereoPointsOfActive(*problem, frames, tracks));
  if (fit.frame < 0)
    throw Error(options.import_path + ": no frame has enough stereo points to fit the scale");
  const Rigid3& ref_from_world = initial_ref_pose;
  for (size_t f = 0; f < n; ++f) {
    if (!registered[f]) continue;
    problem->left_rect_from_world[f].translation() *= fit.scale;
    problem->left_rect_from_world[f] = problem->left_rect_from_world[f] * ref_from_world;
  }
  for (auto& p : problem->point_in_world) p = ref_from_world.inverse() * (fit.scale * p);
  // Removes gross outliers of the linear triangulation before our stereo adjustment.
  const int removed_before = RemoveOutliers(problem, 4 * options.max_reproj_px);
  const double import_s = clock.ElapsedSeconds();
  BundleReport ba = AdjustBundle(problem, ba_options, progress);
  ba.removed_observations += removed_before;
  ba.termination = "imported COLMAP poses (" + std::to_string(m.frames_registered) + " of " +
                   std::to_string(used_frames) + " frames), our stereo BA: " + ba.termination;
  (*report)["import_path"] = options.import_path;
  (*report)["import"] = {{"model_images", rec.images.size()},
                         {"model_points", rec.points.size()},
                         {"frames_matched", m.frames_registered},
                         {"tracks_triangulated", m.tracks_with_point},
                         {"svd_scale", fit.scale},
                         {"svd_fit_frame", frames[static_cast<size_t>(fit.frame)].name},
                         {"svd_fit_score_mm", 1000 * fit.score_m},
                         {"seconds", import_s}};
  (*report)["unregistered_frames"] = m.unregistered;
  return ba;
}

}  // namespace colmap_internal
}  // namespace aerograsp
