#include "modeling/colmap_backend.h"

#include "modeling/parallel.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>
#include <tuple>

#include <opencv2/imgcodecs.hpp>

#include "io/error.h"
#include "io/options.h"
#include "io/progress.h"
#include "modeling/colmap_database.h"
#include "modeling/colmap_io.h"
#include "modeling/numeric.h"

extern char** environ;

namespace aerograsp {
namespace fs = std::filesystem;
namespace {

// COLMAP's pixel convention puts the top-left pixel centre at (0.5, 0.5), OpenCV's at (0, 0).
constexpr double kColmapPixelShift = 0.5;

Rigid3 RightFromLeft(double baseline) {
  Rigid3 T = Rigid3::Identity();
  T.translation() = Eigen::Vector3d(-baseline, 0, 0);
  return T;
}

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

std::string TailOfFile(const std::string& path, size_t max_lines) {
  std::ifstream in(path);
  std::deque<std::string> lines;
  for (std::string line; std::getline(in, line);) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    lines.push_back(line);
    if (lines.size() > max_lines) lines.pop_front();
  }
  std::string out;
  for (const auto& l : lines) out += "\n  | " + l;
  return out;
}

// The iteration count of the last adjustment report in a COLMAP log ("   Iterations : 21").
int LastIterations(const std::string& path) {
  std::ifstream in(path);
  int iterations = 0;
  for (std::string line; std::getline(in, line);) {
    const size_t at = line.find("Iterations :");
    if (at != std::string::npos) iterations = std::atoi(line.c_str() + at + 12);
  }
  return iterations;
}

// A workspace folder: the one asked for, or a fresh temporary one.
struct Workspace {
  fs::path root;
  bool temporary = false;
  fs::path database() const { return root / "database.db"; }
  fs::path images() const { return root / "images"; }
  fs::path sparse(const std::string& name) const { return root / "sparse" / name; }
  fs::path log(const std::string& step) const { return root / "logs" / (step + ".log"); }
};

Workspace MakeWorkspace(const std::string& requested) {
  Workspace w;
  if (requested.empty()) {
    std::string pattern = (fs::temp_directory_path() / "aerograsp-colmap-XXXXXX").string();
    if (!mkdtemp(pattern.data())) throw Error("cannot create a temporary COLMAP workspace");
    w.root = pattern;
    w.temporary = true;
  } else {
    w.root = requested;
  }
  std::error_code ec;
  for (const fs::path& p : {w.root / "logs", w.root / "sparse", w.root / "images"}) {
    fs::create_directories(p, ec);
    if (!fs::is_directory(p))
      throw Error(p.string() + ": cannot create the COLMAP workspace folder");
  }
  return w;
}

// Images are only worth their time in a workspace that is kept.
bool WritesImages(const ColmapOptions& options, const Workspace& ws) {
  return options.write_images && !ws.temporary;
}

// A fresh (emptied) output folder for one COLMAP step.
fs::path FreshDir(const fs::path& dir) {
  std::error_code ec;
  fs::remove_all(dir, ec);
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir)) throw Error(dir.string() + ": cannot create the folder");
  return dir;
}

std::string WithPngExtension(const std::string& name) {
  return fs::path(name).replace_extension(".png").string();
}

// Writes a PNG atomically (temporary name, then rename); fast compression.
void WritePng(const fs::path& path, const cv::Mat& image) {
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  const fs::path tmp = path.string() + ".tmp.png";
  if (!cv::imwrite(tmp.string(), image, {cv::IMWRITE_PNG_COMPRESSION, 1})) {
    throw Error(path.string() + ": cannot write the image");
  }
  fs::rename(tmp, path, ec);
  if (ec) throw Error(path.string() + ": cannot move the image into place");
}

// Pinhole of the rectified images in COLMAP's pixel convention.
std::vector<double> ColmapPinholeParams(double f, double cx, double cy) {
  return {f, f, cx + kColmapPixelShift, cy + kColmapPixelShift};
}

// Relative geometry of two images from their poses, as COLMAP stores it.
void AddVerifiedPair(ColmapDatabase* db, uint32_t id1, uint32_t id2,
                     const std::vector<std::pair<uint32_t, uint32_t>>& matches,
                     const Rigid3& cam1_from_world, const Rigid3& cam2_from_world,
                     const Eigen::Matrix3d& K) {
  const Rigid3 cam2_from_cam1 = cam2_from_world * cam1_from_world.inverse();
  const Eigen::Matrix3d R = cam2_from_cam1.linear();
  Eigen::Vector3d t = cam2_from_cam1.translation();
  if (t.norm() > 0) t.normalize();
  const Eigen::Matrix3d E = Skew(t) * R;
  const Eigen::Matrix3d Kinv = K.inverse();
  const Eigen::Matrix3d F = Kinv.transpose() * E * Kinv;
  const Eigen::Matrix3d H = K * R * Kinv;
  const Eigen::Quaterniond q(R);
  db->SetMatches(id1, id2, matches);
  db->SetTwoViewGeometry(id1, id2, matches, ColmapDatabase::kCalibrated, F, E, H,
                         Eigen::Vector4d(q.w(), q.x(), q.y(), q.z()), t);
}

// Where each frame's images are in the workspace: ids 2u+1 (left) and 2u+2 (right) for the u-th
// frame that has observations.
struct ImageLayout {
  std::vector<uint32_t> left_id, right_id;  // Per frame, 0 = not in the workspace.
  std::vector<std::string> left_name, right_name;
  std::map<uint32_t, std::pair<int, int>> frame_camera;  // Image id -> (frame, camera).
};

ImageLayout MakeLayout(const std::vector<FrameFeatures>& frames, const std::vector<char>& used) {
  ImageLayout l;
  const size_t n = frames.size();
  l.left_id.assign(n, 0);
  l.right_id.assign(n, 0);
  l.left_name.resize(n);
  l.right_name.resize(n);
  uint32_t u = 0;
  for (size_t f = 0; f < n; ++f) {
    if (!used[f]) continue;
    l.left_id[f] = 2 * u + 1;
    l.right_id[f] = 2 * u + 2;
    l.left_name[f] = "left/" + WithPngExtension(frames[f].name);
    l.right_name[f] = "right/" + WithPngExtension(frames[f].name);
    l.frame_camera[l.left_id[f]] = {static_cast<int>(f), 0};
    l.frame_camera[l.right_id[f]] = {static_cast<int>(f), 1};
    ++u;
  }
  return l;
}

// Observation index of (frame, track, camera) in the problem.
using ObservationIndex = std::map<std::tuple<int, int, int>, size_t>;

ObservationIndex IndexObservations(const BundleProblem& problem) {
  ObservationIndex index;
  for (size_t i = 0; i < problem.observations.size(); ++i) {
    const auto& o = problem.observations[i];
    index[{o.frame, o.point, o.camera}] = i;
  }
  return index;
}

void WriteWorkspaceInputs(const Capture& capture, const RectifiedStereo& rect,
                          const std::vector<FrameFeatures>& frames,
                          const std::vector<Track>& tracks, const std::vector<int>& frame_indices,
                          const ImageLayout& layout, const BundleProblem& problem,
                          const ColmapOptions& options, const Workspace& ws, Progress* progress) {
  const size_t n = frames.size();
  if (WritesImages(options, ws)) {
    std::vector<size_t> todo;
    for (size_t f = 0; f < n; ++f)
      if (layout.left_id[f]) todo.push_back(f);
    BeginStage(progress, "colmap workspace: rectified images", todo.size());
    ParallelFor(todo.size(), ThreadCount(0), progress, [&](size_t i, int) {
      const size_t f = todo[i];
      const StereoFrame frame = capture.Read(static_cast<size_t>(frame_indices[f]));
      cv::Mat left, right;
      rect.Rectify(frame.left, frame.right, &left, &right);
      WritePng(ws.images() / layout.left_name[f], left);
      WritePng(ws.images() / layout.right_name[f], right);
    });
  }
  BeginStage(progress, "colmap workspace: database", 0);
  const Eigen::Matrix3d K = (Eigen::Matrix3d() << rect.f, 0, rect.cx + kColmapPixelShift, 0, rect.f,
                             rect.cy + kColmapPixelShift, 0, 0, 1)
                                .finished();
  const Rigid3 right_from_left = RightFromLeft(rect.baseline_m);
  auto pose = [&](uint32_t id) {
    const auto [f, cam] = layout.frame_camera.at(id);
    const Rigid3& left = problem.cam_from_world[static_cast<size_t>(f)];
    return cam == 0 ? left : right_from_left * left;
  };
  ColmapDatabase db(ws.database().string());
  const int pinhole = static_cast<int>(ColmapCameraModel::kPinhole);
  const auto params = ColmapPinholeParams(rect.f, rect.cx, rect.cy);
  db.AddCamera(pinhole, rect.width, rect.height, params, true);
  db.AddCamera(pinhole, rect.width, rect.height, params, true);
  for (size_t f = 0; f < n; ++f) {
    if (!layout.left_id[f]) continue;
    db.AddImage(layout.left_name[f], 1, layout.left_id[f]);
    db.AddImage(layout.right_name[f], 2, layout.right_id[f]);
    const StereoFeatures& s = frames[f].stereo;
    std::vector<Eigen::Vector2f> left(s.size_pairs()), right(s.size_pairs());
    for (size_t k = 0; k < s.size_pairs(); ++k) {
      left[k] = Eigen::Vector2f(s.left_px[k].x, s.left_px[k].y).array() + kColmapPixelShift;
      right[k] = Eigen::Vector2f(s.right_px[k].x, s.right_px[k].y).array() + kColmapPixelShift;
    }
    db.SetKeypoints(layout.left_id[f], left);
    db.SetKeypoints(layout.right_id[f], right);
  }
  // Every pair of a track's observations, in all four left/right combinations, and each
  // observation's own stereo pair: COLMAP's tracks then equal ours.
  std::map<std::pair<uint32_t, uint32_t>, std::vector<std::pair<uint32_t, uint32_t>>> pairs;
  for (const Track& t : tracks) {
    const auto& obs = t.observations;
    for (size_t a = 0; a < obs.size(); ++a) {
      const size_t fa = static_cast<size_t>(obs[a].first);
      const uint32_t ka = static_cast<uint32_t>(obs[a].second);
      if (!layout.left_id[fa]) continue;
      pairs[{layout.left_id[fa], layout.right_id[fa]}].emplace_back(ka, ka);
      for (size_t b = a + 1; b < obs.size(); ++b) {
        const size_t fb = static_cast<size_t>(obs[b].first);
        const uint32_t kb = static_cast<uint32_t>(obs[b].second);
        if (!layout.left_id[fb]) continue;
        for (uint32_t ia : {layout.left_id[fa], layout.right_id[fa]}) {
          for (uint32_t ib : {layout.left_id[fb], layout.right_id[fb]}) {
            pairs[{ia, ib}].emplace_back(ka, kb);
          }
        }
      }
    }
  }
  for (const auto& [ids, matches] : pairs) {
    AddVerifiedPair(&db, ids.first, ids.second, matches, pose(ids.first), pose(ids.second), K);
  }
  db.Finish();
}

// A text model of the workspace's images with our initial poses and no points.
void WriteInitialModel(const RectifiedStereo& rect, const ImageLayout& layout,
                       const BundleProblem& problem, const fs::path& dir) {
  ColmapReconstruction m;
  for (uint32_t id : {1u, 2u}) {
    ColmapCamera c;
    c.id = id;
    c.width = rect.width;
    c.height = rect.height;
    c.params = ColmapPinholeParams(rect.f, rect.cx, rect.cy);
    m.cameras[id] = c;
  }
  const Rigid3 right_from_left = RightFromLeft(rect.baseline_m);
  for (const auto& [id, fc] : layout.frame_camera) {
    ColmapImage im;
    im.id = id;
    im.camera_id = fc.second == 0 ? 1 : 2;
    im.name = fc.second == 0 ? layout.left_name[static_cast<size_t>(fc.first)]
                             : layout.right_name[static_cast<size_t>(fc.first)];
    const Rigid3& left = problem.cam_from_world[static_cast<size_t>(fc.first)];
    im.SetCamFromWorld(fc.second == 0 ? left : right_from_left * left);
    m.images[id] = im;
  }
  WriteColmapModelText(m, dir.string());
}

// rig_bundle_adjuster's configuration: camera 2 (right) = camera 1 (left) moved by the baseline.
void WriteRigConfig(const fs::path& path, double baseline) {
  const nlohmann::json rig = nlohmann::json::array({{{"ref_camera_id", 1},
                                                     {"cameras",
                                                      {{{"camera_id", 1},
                                                        {"image_prefix", "left/"},
                                                        {"rel_tvec", {0.0, 0.0, 0.0}},
                                                        {"rel_qvec", {1.0, 0.0, 0.0, 0.0}}},
                                                       {{"camera_id", 2},
                                                        {"image_prefix", "right/"},
                                                        {"rel_tvec", {-baseline, 0.0, 0.0}},
                                                        {"rel_qvec", {1.0, 0.0, 0.0, 0.0}}}}}}});
  WriteFileAtomic(path.string(), rig.dump(2) + "\n");
}

// What a COLMAP reconstruction gives our problem, through point_ours = world_from_colmap *
// (scale * point_colmap).
struct Mapping {
  int frames_registered = 0;
  int tracks_with_point = 0;
  std::vector<int> unregistered;
};

Mapping ApplyReconstruction(const ColmapReconstruction& rec, const ImageLayout& layout,
                            const std::vector<Track>& tracks, const ObservationIndex& obs_index,
                            const std::vector<char>& used, double scale,
                            const Rigid3& world_from_colmap, BundleProblem* problem) {
  Mapping m;
  const size_t n = problem->cam_from_world.size();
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
    problem->cam_from_world[f] = cam_from_colmap * colmap_from_world;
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

// Stereo points of frame k for every track with an active left observation there.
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

// Deactivates observations farther than `max_px` from the adjusted result; returns how many.
int RemoveOutliers(BundleProblem* problem, double max_px) {
  int removed = 0;
  for (auto& o : problem->observations) {
    if (o.active && problem->Error(o) > max_px) {
      o.active = false;
      ++removed;
    }
  }
  return removed;
}

// Picks mapper's largest model (most registered images).
fs::path LargestModel(const fs::path& mapper_dir, size_t* num_images) {
  fs::path best;
  *num_images = 0;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(mapper_dir, ec)) {
    if (!entry.is_directory() || !fs::exists(entry.path() / "images.bin")) continue;
    const ColmapReconstruction r = ReadColmapModelBinary(entry.path().string());
    if (r.images.size() > *num_images) {
      *num_images = r.images.size();
      best = entry.path();
    }
  }
  return best;
}

// Intrinsics held fixed: "Mapper" spells the flags ba_refine_*, "BundleAdjustment" refine_*.
std::vector<std::string> FixedIntrinsicsFlags(const std::string& group) {
  const std::string p = "--" + group + (group == "Mapper" ? ".ba_refine_" : ".refine_");
  return {p + "focal_length", "0", p + "principal_point", "0", p + "extra_params", "0"};
}

std::vector<std::string> Concat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// Linear (DLT) triangulation from rectified left observations; false when ill-posed or behind a
// camera.
bool TriangulateLeft(const BundleProblem& p, const std::vector<size_t>& obs, Eigen::Vector3d* out) {
  if (obs.size() < 2) return false;
  Eigen::MatrixXd A(2 * obs.size(), 4);
  for (size_t i = 0; i < obs.size(); ++i) {
    const auto& o = p.observations[obs[i]];
    const Eigen::Matrix<double, 3, 4> P =
        p.cam_from_world[static_cast<size_t>(o.frame)].matrix().topRows<3>();
    const double x = (o.x - p.cx) / p.f, y = (o.y - p.cy) / p.f;
    A.row(static_cast<Eigen::Index>(2 * i)) = x * P.row(2) - P.row(0);
    A.row(static_cast<Eigen::Index>(2 * i + 1)) = y * P.row(2) - P.row(1);
  }
  const Eigen::Vector4d X =
      Eigen::JacobiSVD<Eigen::MatrixXd>(A, Eigen::ComputeFullV).matrixV().col(3);
  if (std::abs(X.w()) < 1e-12) return false;
  *out = X.head<3>() / X.w();
  for (size_t i : obs) {
    if ((p.cam_from_world[static_cast<size_t>(p.observations[i].frame)] * *out).z() <= 0)
      return false;
  }
  return true;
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
      if (used[f] && image_of_frame[f] >= 0) return problem->cam_from_world[f];
    return Rigid3::Identity();
  }();
  Rigid3 rect_from_left = Rigid3::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) rect_from_left.linear()(r, c) = rect.left_rect_from_left_R(r, c);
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
    problem->cam_from_world[f] =
        rect_from_left * rec.images.at(static_cast<uint32_t>(image_of_frame[f])).CamFromWorld();
    if (ref < 0) ref = static_cast<int>(f);
    registered[f] = 1;
    ++m.frames_registered;
  }
  if (ref >= 0) {
    const Rigid3 world_from_ref = problem->cam_from_world[static_cast<size_t>(ref)].inverse();
    for (size_t f = 0; f < n; ++f)
      if (registered[f]) problem->cam_from_world[f] = problem->cam_from_world[f] * world_from_ref;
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
  const Rigid3 ref_from_world = initial_ref_pose;
  for (size_t f = 0; f < n; ++f) {
    if (!registered[f]) continue;
    problem->cam_from_world[f].translation() *= fit.scale;
    problem->cam_from_world[f] = problem->cam_from_world[f] * ref_from_world;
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

}  // namespace

bool ColmapOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (program.empty()) return fail("colmap.program must not be empty");
  if (mode != "triangulate" && mode != "mapper") {
    return fail("colmap.mode must be triangulate or mapper");
  }
  if (!(min_registered_ratio > 0 && min_registered_ratio <= 1)) {
    return fail("colmap.min_registered_ratio must be in (0, 1]");
  }
  if (!(max_reproj_px > 0)) return fail("colmap.max_reproj_px must be positive");
  if (min_pose_inliers < 6) return fail("colmap.min_pose_inliers must be at least 6");
  return true;
}

void ColmapOptions::Register(OptionRegistry* r) {
  r->Add("colmap.program", &program, "The colmap program (name on PATH or path)");
  r->Add("colmap.workspace", &workspace, "COLMAP workspace to keep (empty = temporary)");
  r->AddChoice("colmap.mode", &mode, {"triangulate", "mapper"},
               "triangulate: our poses + point_triangulator; mapper: COLMAP's incremental mapper");
  r->Add("colmap.rig", &rig, "Final rig_bundle_adjuster with the calibrated stereo rig held fixed");
  r->Add("colmap.write_images", &write_images,
         "Write the rectified images into the workspace (point colours, GUI)");
  r->Add("colmap.min_registered_ratio", &min_registered_ratio,
         "Fewest frames COLMAP must register, fraction of the frames with tracks")
      .Range(0.01, 1);
  r->Add("colmap.max_reproj_px", &max_reproj_px,
         "Observations farther than this from COLMAP's result are dropped, px")
      .Range(0.1, 100);
  r->Add("colmap.min_pose_inliers", &min_pose_inliers,
         "mapper: fewest 2D-3D inliers to register an image (twice that for the initial pair)")
      .Range(6, 10000);
  r->Add("colmap.import_path", &import_path,
         "Existing COLMAP sparse model of the left images to take the poses from (no COLMAP run)");
}

std::string ResolveColmapProgram(const std::string& program) {
  auto executable = [](const fs::path& p) {
    std::error_code ec;
    return fs::is_regular_file(p, ec) && ::access(p.c_str(), X_OK) == 0;
  };
  if (program.find('/') != std::string::npos) {
    if (!executable(program)) {
      throw Error("COLMAP program '" + program +
                  "' does not exist or is not executable (colmap.program)");
    }
    return program;
  }
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "");
  for (std::string dir; std::getline(dirs, dir, ':');) {
    const fs::path candidate = fs::path(dir.empty() ? "." : dir) / program;
    if (executable(candidate)) return candidate.string();
  }
  throw Error("COLMAP program '" + program +
              "' not found on PATH; install COLMAP (scripts/setup.sh installs Debian's colmap) or "
              "give its path with --colmap.program");
}

double RunColmapCommand(const std::string& program, const std::string& command,
                        const std::vector<std::string>& args, const std::string& log_path,
                        Progress* progress) {
  BeginStage(progress, "colmap " + command, 0);
  Stopwatch clock;
  std::vector<std::string> argv_text = {program, command, "--log_to_stderr", "1"};
  argv_text.insert(argv_text.end(), args.begin(), args.end());
  {
    std::ofstream log(log_path, std::ios::trunc);
    if (!log) throw Error(log_path + ": cannot write the COLMAP log");
    log << "$";
    for (const auto& a : argv_text) log << ' ' << a;
    log << "\n";
  }
  std::vector<char*> argv;
  for (auto& a : argv_text) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log_path.c_str(), O_WRONLY | O_APPEND,
                                   0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, program.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    throw Error("cannot start COLMAP " + command + " (" + program + "): " + std::strerror(rc));
  }
  int status = 0;
  for (;;) {
    const pid_t done = waitpid(pid, &status, WNOHANG);
    if (done == pid) break;
    if (done < 0 && errno != EINTR) throw Error("lost track of COLMAP " + command);
    if (progress && progress->cancelled()) {
      kill(pid, SIGTERM);
      waitpid(pid, &status, 0);
      throw CancelledError();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const double seconds = clock.ElapsedSeconds();
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    const std::string how = WIFEXITED(status)
                                ? "exit status " + std::to_string(WEXITSTATUS(status))
                                : "killed by signal " + std::to_string(WTERMSIG(status));
    throw Error("COLMAP " + command + " failed (" + how + ") after " + Fixed(seconds, 1) +
                " s; its log is " + log_path + ", ending:" + TailOfFile(log_path, 12));
  }
  Message(progress, "colmap " + command + ": " + Fixed(seconds, 2) + " s");
  return seconds;
}

BundleReport AdjustWithColmap(const Capture& capture, const RectifiedStereo& rect,
                              const std::vector<FrameFeatures>& frames,
                              const std::vector<Track>& tracks,
                              const std::vector<int>& frame_indices, const ColmapOptions& options,
                              BundleProblem* problem, nlohmann::json* report, Progress* progress,
                              const BundleOptions& import_ba) {
  std::string error;
  if (!options.Check(&error)) throw Error(error);
  if (frame_indices.size() != frames.size() || problem->cam_from_world.size() != frames.size()) {
    throw Error("COLMAP backend: frames, frame indices and poses differ in number");
  }
  *report = nlohmann::json::object();
  BundleReport result;
  result.rms_before_px = problem->RmsError();
  if (!options.import_path.empty()) {
    return ImportColmapModel(frames, tracks, rect, options, import_ba, problem, report, progress);
  }
  const std::string program = ResolveColmapProgram(options.program);
  const Workspace ws = MakeWorkspace(options.workspace);
  try {
    Stopwatch clock;
    nlohmann::json steps = nlohmann::json::array();
    std::vector<char> used(frames.size(), 0);
    for (const auto& o : problem->observations) used[static_cast<size_t>(o.frame)] = 1;
    const int used_frames = static_cast<int>(std::count(used.begin(), used.end(), 1));
    const ImageLayout layout = MakeLayout(frames, used);
    const ObservationIndex obs_index = IndexObservations(*problem);
    WriteWorkspaceInputs(capture, rect, frames, tracks, frame_indices, layout, *problem, options,
                         ws, progress);
    steps.push_back({{"step", "workspace"}, {"seconds", clock.ElapsedSeconds()}});
    const std::string db = ws.database().string(), images = ws.images().string();
    // Runs one step; `output` (when given) must then hold a model.
    auto run = [&](const std::string& command, const std::vector<std::string>& args,
                   const std::string& log_name, const fs::path& output = fs::path()) {
      const std::string log = ws.log(log_name).string();
      const double s = RunColmapCommand(program, command, args, log, progress);
      steps.push_back({{"step", command}, {"seconds", s}, {"log", log}});
      if (!output.empty() && !fs::exists(output / "images.bin")) {
        throw Error("COLMAP " + command + " exited 0 but wrote no model into " + output.string() +
                    "; its log is " + log + ", ending:" + TailOfFile(log, 12));
      }
    };
    const std::vector<std::string> colors = {"--Mapper.extract_colors",
                                             WritesImages(options, ws) ? "1" : "0"};
    fs::path model_dir;
    double scale = 1.0;
    Rigid3 world_from_colmap = Rigid3::Identity();
    nlohmann::json scale_report;
    if (options.mode == "triangulate") {
      WriteInitialModel(rect, layout, *problem, ws.sparse("input"));
      const fs::path triangulated = FreshDir(ws.sparse("triangulated"));
      run("point_triangulator",
          Concat(Concat({"--database_path", db, "--image_path", images, "--input_path",
                         ws.sparse("input").string(), "--output_path", triangulated.string()},
                        FixedIntrinsicsFlags("Mapper")),
                 colors),
          "point_triangulator", triangulated);
      const fs::path adjusted = FreshDir(ws.sparse("adjusted"));
      if (options.rig) {
        WriteRigConfig(ws.root / "rig.json", rect.baseline_m);
        run("rig_bundle_adjuster",
            Concat({"--input_path", triangulated.string(), "--output_path", adjusted.string(),
                    "--rig_config_path", (ws.root / "rig.json").string(),
                    "--estimate_rig_relative_poses", "0",
                    "--RigBundleAdjustment.refine_relative_poses", "0"},
                   FixedIntrinsicsFlags("BundleAdjustment")),
            "rig_bundle_adjuster", adjusted);
      } else {
        run("bundle_adjuster",
            Concat({"--input_path", triangulated.string(), "--output_path", adjusted.string()},
                   FixedIntrinsicsFlags("BundleAdjustment")),
            "bundle_adjuster", adjusted);
      }
      model_dir = adjusted;
    } else {
      const fs::path mapper_dir = FreshDir(ws.sparse("mapper"));
      const std::string min_inliers = std::to_string(options.min_pose_inliers);
      run("mapper",
          Concat(Concat({"--database_path", db, "--image_path", images, "--output_path",
                         mapper_dir.string(), "--Mapper.abs_pose_min_num_inliers", min_inliers,
                         "--Mapper.init_min_num_inliers",
                         std::to_string(2 * options.min_pose_inliers)},
                        FixedIntrinsicsFlags("Mapper")),
                 colors),
          "mapper");
      size_t num_images = 0;
      model_dir = LargestModel(mapper_dir, &num_images);
      if (model_dir.empty()) {
        throw Error("COLMAP mapper wrote no model into " + mapper_dir.string() + "; its log is " +
                    ws.log("mapper").string() +
                    ", ending:" + TailOfFile(ws.log("mapper").string(), 12));
      }
      // Aligned to the first registered frame, then scaled by the SVD fit to the stereo points.
      const ColmapReconstruction rec = ReadColmapModelBinary(model_dir.string());
      int ref = -1;
      for (size_t f = 0; f < frames.size() && ref < 0; ++f)
        if (used[f] && rec.images.count(layout.left_id[f])) ref = static_cast<int>(f);
      if (ref < 0) throw Error("COLMAP mapper registered none of the frames' left images");
      BundleProblem unscaled = *problem;
      const Rigid3 colmap_from_ref =
          rec.images.at(layout.left_id[static_cast<size_t>(ref)]).CamFromWorld().inverse();
      const Mapping first = ApplyReconstruction(rec, layout, tracks, obs_index, used, 1.0,
                                                colmap_from_ref.inverse(), &unscaled);
      CheckRegistered(first, used_frames, options, "COLMAP mapper");
      const StereoScaleFit fit =
          FitScaleToStereo(unscaled, StereoPointsOfActive(unscaled, frames, tracks));
      if (fit.frame < 0)
        throw Error("COLMAP mapper: no frame has enough stereo points to fit the scale");
      scale = fit.scale;
      scale_report = {{"svd_scale", fit.scale},
                      {"svd_fit_frame", frames[static_cast<size_t>(fit.frame)].name},
                      {"svd_fit_score_mm", 1000 * fit.score_m}};
      if (options.rig) {
        WriteRigConfig(ws.root / "rig.json", rect.baseline_m / scale);
        const fs::path adjusted = FreshDir(ws.sparse("adjusted"));
        run("rig_bundle_adjuster",
            Concat({"--input_path", model_dir.string(), "--output_path", adjusted.string(),
                    "--rig_config_path", (ws.root / "rig.json").string(),
                    "--estimate_rig_relative_poses", "0",
                    "--RigBundleAdjustment.refine_relative_poses", "0"},
                   FixedIntrinsicsFlags("BundleAdjustment")),
            "rig_bundle_adjuster", adjusted);
        model_dir = adjusted;
      }
      // Our world: the reference frame's initial pose (metric), reached through its COLMAP pose.
      const ColmapReconstruction final_rec = ReadColmapModelBinary(model_dir.string());
      Rigid3 ref_from_colmap =
          final_rec.images.at(layout.left_id[static_cast<size_t>(ref)]).CamFromWorld();
      ref_from_colmap.translation() *= scale;
      world_from_colmap =
          problem->cam_from_world[static_cast<size_t>(ref)].inverse() * ref_from_colmap;
    }
    BeginStage(progress, "colmap: reading the result", 0);
    const ColmapReconstruction rec = ReadColmapModelBinary(model_dir.string());
    const Mapping m = ApplyReconstruction(rec, layout, tracks, obs_index, used, scale,
                                          world_from_colmap, problem);
    CheckRegistered(m, used_frames, options, "COLMAP " + options.mode);
    // The stereo check of the result's scale: the SVD fit should give 1.
    const StereoScaleFit check =
        FitScaleToStereo(*problem, StereoPointsOfActive(*problem, frames, tracks));
    result.removed_observations = RemoveOutliers(problem, options.max_reproj_px);
    for (const auto& o : problem->observations) result.num_observations += o.active ? 1 : 0;
    result.rms_after_px = problem->RmsError();
    result.iterations = LastIterations(steps.back().value("log", std::string()));
    result.termination = "COLMAP " + options.mode + (options.rig ? " + rig" : "") + ": " +
                         std::to_string(m.frames_registered) + " of " +
                         std::to_string(used_frames) + " frames, " +
                         std::to_string(rec.points.size()) + " points";
    (*report)["mode"] = options.mode;
    (*report)["rig"] = options.rig;
    (*report)["program"] = program;
    (*report)["workspace"] = ws.temporary ? "" : ws.root.string();
    (*report)["steps"] = steps;
    (*report)["images"] = 2 * used_frames;
    (*report)["frames_registered"] = m.frames_registered;
    (*report)["unregistered_frames"] = m.unregistered;
    (*report)["colmap_points"] = rec.points.size();
    (*report)["tracks_with_point"] = m.tracks_with_point;
    (*report)["scale_to_metric"] = scale;
    if (!scale_report.is_null()) (*report)["mapper_scale"] = scale_report;
    (*report)["stereo_check_scale"] = check.scale;
    (*report)["seconds"] = clock.ElapsedSeconds();
  } catch (const CancelledError&) {
    if (ws.temporary) {  // A cancel leaves nothing behind.
      std::error_code ec;
      fs::remove_all(ws.root, ec);
    }
    throw;
  } catch (const Error& e) {
    if (ws.temporary) {
      throw Error(std::string(e.what()) +
                  "\n(COLMAP workspace kept for inspection: " + ws.root.string() + ")");
    }
    throw;
  }
  if (ws.temporary) {
    std::error_code ec;
    fs::remove_all(ws.root, ec);
  }
  return result;
}

nlohmann::json ExportColmapWorkspace(const Model& model, const std::string& dir,
                                     const std::string& capture_path, Progress* progress) {
  if (model.views.empty()) throw Error("model '" + model.name + "' has no views to export");
  if (model.observations.empty()) {
    throw Error("model '" + model.name +
                "' keeps no observations (built with --build.keep_observations false)");
  }
  if (model.calibration.left.width <= 0) {
    throw Error("model '" + model.name + "' has no calibration; cannot rectify its images");
  }
  const std::string source = capture_path.empty() ? model.capture_path : capture_path;
  if (source.empty()) throw Error("model '" + model.name + "' does not name its capture");
  std::unique_ptr<Capture> capture;
  try {
    capture = Capture::Open(source);
  } catch (const Error& e) {
    throw Error("the model's capture cannot be opened for the workspace images: " +
                std::string(e.what()));
  }
  const RectifiedStereo rect = RectifiedStereo::Compute(model.calibration);
  const PinholeCamera& cam = model.camera;
  if (std::abs(rect.f - cam.f) > 1e-6 * cam.f || std::abs(rect.cx - cam.cx) > 1e-6 ||
      std::abs(rect.cy - cam.cy) > 1e-6 || rect.width != cam.width) {
    throw Error("model '" + model.name +
                "': its calibration does not rectify to its modeling camera (f " +
                Fixed(rect.f, 3) + " vs " + Fixed(cam.f, 3) + ")");
  }
  std::map<std::string, size_t> frame_of_name;
  for (size_t i = 0; i < capture->size(); ++i) frame_of_name[capture->frame_name(i)] = i;
  const size_t nv = model.views.size();
  std::vector<size_t> frame_of_view(nv);
  for (size_t v = 0; v < nv; ++v) {
    auto it = frame_of_name.find(model.views[v].name);
    if (it == frame_of_name.end()) {
      throw Error(source + ": has no frame " + model.views[v].name + " (view " + std::to_string(v) +
                  " of the model)");
    }
    frame_of_view[v] = it->second;
  }
  std::error_code ec;
  const fs::path root(dir);
  fs::create_directories(root / "sparse" / "0", ec);
  if (!fs::is_directory(root / "sparse" / "0")) throw Error(dir + ": cannot create the workspace");
  auto left_name = [&](size_t v) { return "left/" + WithPngExtension(model.views[v].name); };
  auto right_name = [&](size_t v) { return "right/" + WithPngExtension(model.views[v].name); };
  auto image_id = [](size_t v, int camera) { return static_cast<uint32_t>(2 * v + 1 + camera); };

  BeginStage(progress, "colmap workspace: rectified images", nv);
  ParallelFor(nv, ThreadCount(0), progress, [&](size_t v, int) {
    const StereoFrame frame = capture->Read(frame_of_view[v]);
    cv::Mat left, right;
    rect.Rectify(frame.left, frame.right, &left, &right);
    WritePng(root / "images" / left_name(v), left);
    WritePng(root / "images" / right_name(v), right);
  });

  // Keypoints: each image's observations in model order; the sparse model uses the same indices.
  BeginStage(progress, "colmap workspace: database and model", 0);
  std::vector<std::vector<Eigen::Vector2f>> keypoints(2 * nv);
  std::vector<std::vector<std::pair<uint32_t, uint32_t>>> point_obs(model.num_points());
  for (const Observation& o : model.observations) {
    const size_t image = 2 * o.view + o.camera;
    point_obs[o.point].emplace_back(static_cast<uint32_t>(image + 1),
                                    static_cast<uint32_t>(keypoints[image].size()));
    keypoints[image].emplace_back(o.x + kColmapPixelShift, o.y + kColmapPixelShift);
  }
  std::vector<Rigid3> cam_from_object(2 * nv);
  const Rigid3 right_from_left = RightFromLeft(cam.baseline_m);
  for (size_t v = 0; v < nv; ++v) {
    cam_from_object[2 * v] = Rigid3(model.views[v].cam_from_object);
    cam_from_object[2 * v + 1] = right_from_left * cam_from_object[2 * v];
  }
  ColmapReconstruction rec;
  for (uint32_t id : {1u, 2u}) {
    ColmapCamera c;
    c.id = id;
    c.width = cam.width;
    c.height = cam.height;
    c.params = ColmapPinholeParams(cam.f, cam.cx, cam.cy);
    rec.cameras[id] = c;
  }
  for (size_t v = 0; v < nv; ++v) {
    for (int c = 0; c < 2; ++c) {
      ColmapImage im;
      im.id = image_id(v, c);
      im.camera_id = static_cast<uint32_t>(c + 1);
      im.name = c == 0 ? left_name(v) : right_name(v);
      im.SetCamFromWorld(cam_from_object[2 * v + static_cast<size_t>(c)]);
      for (const auto& p : keypoints[2 * v + static_cast<size_t>(c)])
        im.points2D.push_back(p.cast<double>());
      im.point3D_ids.assign(im.points2D.size(), -1);
      rec.images[im.id] = im;
    }
  }
  std::map<std::pair<uint32_t, uint32_t>, std::vector<std::pair<uint32_t, uint32_t>>> pairs;
  for (size_t p = 0; p < model.num_points(); ++p) {
    if (point_obs[p].empty()) continue;
    ColmapPoint3D pt;
    pt.id = p + 1;
    pt.xyz = model.points_in_object[p].cast<double>();
    if (p < model.colors.size()) pt.rgb = model.colors[p];
    double err = 0;
    for (const auto& [id, idx] : point_obs[p]) {
      ColmapImage& im = rec.images.at(id);
      im.point3D_ids[idx] = static_cast<int64_t>(pt.id);
      const Eigen::Vector3d x = cam_from_object[id - 1] * pt.xyz;
      const Eigen::Vector2d proj(cam.f * x.x() / x.z() + cam.cx + kColmapPixelShift,
                                 cam.f * x.y() / x.z() + cam.cy + kColmapPixelShift);
      err += (proj - im.points2D[idx]).norm();
      pt.track.emplace_back(id, idx);
    }
    pt.error = err / static_cast<double>(point_obs[p].size());
    for (size_t a = 0; a < point_obs[p].size(); ++a)
      for (size_t b = a + 1; b < point_obs[p].size(); ++b) {
        auto [ia, ka] = point_obs[p][a];
        auto [ib, kb] = point_obs[p][b];
        if (ia == ib) continue;
        if (ia > ib) {
          std::swap(ia, ib);
          std::swap(ka, kb);
        }
        pairs[{ia, ib}].emplace_back(ka, kb);
      }
    rec.points[pt.id] = std::move(pt);
  }
  const Eigen::Matrix3d K = (Eigen::Matrix3d() << cam.f, 0, cam.cx + kColmapPixelShift, 0, cam.f,
                             cam.cy + kColmapPixelShift, 0, 0, 1)
                                .finished();
  {
    ColmapDatabase db((root / "database.db").string());
    const int pinhole = static_cast<int>(ColmapCameraModel::kPinhole);
    db.AddCamera(pinhole, cam.width, cam.height, rec.cameras[1].params, true);
    db.AddCamera(pinhole, cam.width, cam.height, rec.cameras[2].params, true);
    for (const auto& [id, im] : rec.images) {
      db.AddImage(im.name, im.camera_id, id);
      db.SetKeypoints(id, keypoints[id - 1]);
    }
    for (const auto& [ids, matches] : pairs) {
      AddVerifiedPair(&db, ids.first, ids.second, matches, cam_from_object[ids.first - 1],
                      cam_from_object[ids.second - 1], K);
    }
    db.Finish();
  }
  WriteColmapModelText(rec, (root / "sparse" / "0").string());
  return {{"path", dir},
          {"database", (root / "database.db").string()},
          {"images_path", (root / "images").string()},
          {"sparse_path", (root / "sparse" / "0").string()},
          {"images", rec.images.size()},
          {"points", rec.points.size()},
          {"observations", model.observations.size()},
          {"image_pairs", pairs.size()}};
}

}  // namespace aerograsp
