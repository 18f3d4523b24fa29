// The COLMAP backend's workspace (see colmap_backend_internal.h) and the workspace export.
#include <cmath>
#include <map>
#include <memory>

#include <opencv2/imgcodecs.hpp>

#include "io/error.h"
#include "io/matrix.h"
#include "io/numeric.h"
#include "io/progress.h"
#include "modeling/colmap_backend_internal.h"
#include "modeling/colmap_database.h"
#include "modeling/parallel.h"

namespace aerograsp {
namespace colmap_internal {
namespace {

using ImagePairs =
    std::map<std::pair<uint32_t, uint32_t>, std::vector<std::pair<uint32_t, uint32_t>>>;

Rigid3 RightFromLeft(double baseline) {
  Rigid3 T = Rigid3::Identity();
  T.translation() = Eigen::Vector3d(-baseline, 0, 0);
  return T;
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

// Relative geometry of two images from their poses, as COLMAP stores it.
void AddVerifiedPair(ColmapDatabase* db, uint32_t id1, uint32_t id2,
                     const std::vector<std::pair<uint32_t, uint32_t>>& matches,
                     const Rigid3& cam1_from_world, const Rigid3& cam2_from_world,
                     const Eigen::Matrix3d& K) {
  const Rigid3 cam2_from_cam1 = cam2_from_world * cam1_from_world.inverse();
  const Eigen::Matrix3d R = cam2_from_cam1.linear();
  Eigen::Vector3d t = cam2_from_cam1.translation();
  if (t.norm() > 0) t.normalize();
  const Eigen::Matrix3d E = SkewMatrix(t) * R;
  const Eigen::Matrix3d Kinv = K.inverse();
  const Eigen::Matrix3d F = Kinv.transpose() * E * Kinv;
  const Eigen::Matrix3d H = K * R * Kinv;
  const Eigen::Quaterniond q(R);
  db->SetMatches(id1, id2, matches);
  db->SetTwoViewGeometry(id1, id2, matches, ColmapDatabase::kCalibrated, F, E, H,
                         Eigen::Vector4d(q.w(), q.x(), q.y(), q.z()), t);
}

void AddCameras(ColmapDatabase* db, const std::map<uint32_t, ColmapCamera>& cameras) {
  for (const auto& [id, c] : cameras) db->AddCamera(c.model_id, c.width, c.height, c.params, true);
}

// Every pair of a track's observations, in all four left/right combinations, and each
// observation's own stereo pair: COLMAP's tracks then equal ours.
ImagePairs TrackPairs(const std::vector<Track>& tracks, const ImageLayout& layout) {
  ImagePairs pairs;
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
  return pairs;
}

}  // namespace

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

bool WritesImages(const ColmapOptions& options, const Workspace& ws) {
  return options.write_images && !ws.temporary;
}

fs::path FreshDir(const fs::path& dir) {
  std::error_code ec;
  fs::remove_all(dir, ec);
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir)) throw Error(dir.string() + ": cannot create the folder");
  return dir;
}

std::map<uint32_t, ColmapCamera> RectifiedCameras(int width, int height, double f, double cx,
                                                  double cy) {
  std::map<uint32_t, ColmapCamera> cameras;
  for (uint32_t id : {1u, 2u}) {
    ColmapCamera& c = cameras[id];
    c.id = id;
    c.model_id = static_cast<int>(ColmapCameraModel::kPinhole);
    c.width = width;
    c.height = height;
    c.params = {f, f, cx + kColmapPixelShift, cy + kColmapPixelShift};
  }
  return cameras;
}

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
    const Rigid3& left = problem.left_rect_from_world[static_cast<size_t>(f)];
    return cam == 0 ? left : right_from_left * left;
  };
  ColmapDatabase db(ws.database().string());
  AddCameras(&db, RectifiedCameras(rect.width, rect.height, rect.f, rect.cx, rect.cy));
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
  const auto pairs = TrackPairs(tracks, layout);
  for (const auto& [ids, matches] : pairs) {
    AddVerifiedPair(&db, ids.first, ids.second, matches, pose(ids.first), pose(ids.second), K);
  }
  db.Finish();
}

void WriteInitialModel(const RectifiedStereo& rect, const ImageLayout& layout,
                       const BundleProblem& problem, const fs::path& dir) {
  ColmapReconstruction m;
  m.cameras = RectifiedCameras(rect.width, rect.height, rect.f, rect.cx, rect.cy);
  const Rigid3 right_from_left = RightFromLeft(rect.baseline_m);
  for (const auto& [id, fc] : layout.frame_camera) {
    ColmapImage im;
    im.id = id;
    im.camera_id = fc.second == 0 ? 1 : 2;
    im.name = fc.second == 0 ? layout.left_name[static_cast<size_t>(fc.first)]
                             : layout.right_name[static_cast<size_t>(fc.first)];
    const Rigid3& left = problem.left_rect_from_world[static_cast<size_t>(fc.first)];
    im.SetCamFromWorld(fc.second == 0 ? left : right_from_left * left);
    m.images[id] = im;
  }
  WriteColmapModelText(m, dir.string());
}

void WriteRigConfig(const fs::path& path, double baseline) {
  ColmapRig rig;
  rig.ref_camera_id = 1;
  ColmapRigCamera left, right;
  left.camera_id = 1;
  left.image_prefix = "left/";
  right.camera_id = 2;
  right.image_prefix = "right/";
  right.rel_t = Eigen::Vector3d(-baseline, 0.0, 0.0);
  rig.cameras = {left, right};
  WriteColmapRigConfig({rig}, path.string());
}

// ---------------------------------------------------------------------------------------------
// `aerograsp export --colmap-workspace`.

namespace {

// The model's capture, checked against the model: its rectification and, per view, its frame.
struct ModelCapture {
  std::string source;
  std::unique_ptr<Capture> capture;
  RectifiedStereo rect;
  std::vector<size_t> frame_of_view;
};

ModelCapture OpenModelCapture(const Model& model, const std::string& capture_path) {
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
  ModelCapture mc{source, std::move(capture), RectifiedStereo::Compute(model.calibration), {}};
  const RectifiedStereo& rect = mc.rect;
  const PinholeCamera& cam = model.camera;
  if (std::abs(rect.f - cam.f) > 1e-6 * cam.f || std::abs(rect.cx - cam.cx) > 1e-6 ||
      std::abs(rect.cy - cam.cy) > 1e-6 || rect.width != cam.width) {
    throw Error("model '" + model.name +
                "': its calibration does not rectify to its modeling camera (f " +
                Fixed(rect.f, 3) + " vs " + Fixed(cam.f, 3) + ")");
  }
  std::map<std::string, size_t> frame_of_name;
  for (size_t i = 0; i < mc.capture->size(); ++i) frame_of_name[mc.capture->frame_name(i)] = i;
  for (size_t v = 0; v < model.views.size(); ++v) {
    auto it = frame_of_name.find(model.views[v].name);
    if (it == frame_of_name.end()) {
      throw Error(source + ": has no frame " + model.views[v].name + " (view " + std::to_string(v) +
                  " of the model)");
    }
    mc.frame_of_view.push_back(it->second);
  }
  return mc;
}

std::string ViewImageName(const Model& model, size_t v, int camera) {
  return (camera == 0 ? "left/" : "right/") + WithPngExtension(model.views[v].name);
}

// The model as the workspace's text model: rectified cameras, poses in the object frame, each
// image's keypoints = its observations in model order (2D point index = keypoint index), and the
// pairs of images sharing points with their matches.
struct WorkspaceModel {
  ColmapReconstruction rec;
  std::vector<std::vector<Eigen::Vector2f>> keypoints;  // Per image id - 1.
  // Per image id - 1: the image's rectified camera (left_rect or right_rect) from the object,
  // COLMAP's cam_from_world with the object frame as its world.
  std::vector<Rigid3> cam_from_object;
  ImagePairs pairs;
};

// Each image's observations as keypoints, and per point its (image id, keypoint index) list.
void CollectKeypoints(const Model& model, WorkspaceModel* wm,
                      std::vector<std::vector<std::pair<uint32_t, uint32_t>>>* point_obs) {
  wm->keypoints.assign(2 * model.views.size(), {});
  point_obs->assign(model.num_points(), {});
  for (const Observation& o : model.observations) {
    const size_t image = 2 * o.view + o.camera;
    (*point_obs)[o.point].emplace_back(static_cast<uint32_t>(image + 1),
                                       static_cast<uint32_t>(wm->keypoints[image].size()));
    wm->keypoints[image].emplace_back(o.x + kColmapPixelShift, o.y + kColmapPixelShift);
  }
}

WorkspaceModel MakeWorkspaceModel(const Model& model) {
  const PinholeCamera& cam = model.camera;
  const size_t nv = model.views.size();
  WorkspaceModel wm;
  std::vector<std::vector<std::pair<uint32_t, uint32_t>>> point_obs;
  CollectKeypoints(model, &wm, &point_obs);
  wm.cam_from_object.resize(2 * nv);
  const Rigid3 right_from_left = RightFromLeft(cam.baseline_m);
  for (size_t v = 0; v < nv; ++v) {
    wm.cam_from_object[2 * v] = Rigid3(model.views[v].left_rect_from_object);
    wm.cam_from_object[2 * v + 1] = right_from_left * wm.cam_from_object[2 * v];
  }
  ColmapReconstruction& rec = wm.rec;
  rec.cameras = colmap_internal::RectifiedCameras(cam.width, cam.height, cam.f, cam.cx, cam.cy);
  for (size_t v = 0; v < nv; ++v) {
    for (int c = 0; c < 2; ++c) {
      ColmapImage im;
      im.id = static_cast<uint32_t>(2 * v + 1 + static_cast<size_t>(c));
      im.camera_id = static_cast<uint32_t>(c + 1);
      im.name = ViewImageName(model, v, c);
      im.SetCamFromWorld(wm.cam_from_object[im.id - 1]);
      for (const auto& p : wm.keypoints[im.id - 1]) im.points2D.push_back(p.cast<double>());
      im.point3D_ids.assign(im.points2D.size(), -1);
      rec.images[im.id] = im;
    }
  }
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
      const Eigen::Vector3d x = wm.cam_from_object[id - 1] * pt.xyz;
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
        wm.pairs[{ia, ib}].emplace_back(ka, kb);
      }
    rec.points[pt.id] = std::move(pt);
  }
  return wm;
}

void WriteWorkspaceDatabase(const WorkspaceModel& wm, const PinholeCamera& cam,
                            const fs::path& path) {
  const Eigen::Matrix3d K = (Eigen::Matrix3d() << cam.f, 0, cam.cx + kColmapPixelShift, 0, cam.f,
                             cam.cy + kColmapPixelShift, 0, 0, 1)
                                .finished();
  ColmapDatabase db(path.string());
  AddCameras(&db, wm.rec.cameras);
  for (const auto& [id, im] : wm.rec.images) {
    db.AddImage(im.name, im.camera_id, id);
    db.SetKeypoints(id, wm.keypoints[id - 1]);
  }
  for (const auto& [ids, matches] : wm.pairs) {
    AddVerifiedPair(&db, ids.first, ids.second, matches, wm.cam_from_object[ids.first - 1],
                    wm.cam_from_object[ids.second - 1], K);
  }
  db.Finish();
}

}  // namespace
}  // namespace colmap_internal

nlohmann::json ExportColmapWorkspace(const Model& model, const std::string& dir,
                                     const std::string& capture_path, Progress* progress) {
  using namespace colmap_internal;  // NOLINT(build/namespaces): this file's own helpers.
  const ModelCapture mc = OpenModelCapture(model, capture_path);
  std::error_code ec;
  const fs::path root(dir);
  fs::create_directories(root / "sparse" / "0", ec);
  if (!fs::is_directory(root / "sparse" / "0")) throw Error(dir + ": cannot create the workspace");

  const size_t nv = model.views.size();
  BeginStage(progress, "colmap workspace: rectified images", nv);
  ParallelFor(nv, ThreadCount(0), progress, [&](size_t v, int) {
    const StereoFrame frame = mc.capture->Read(mc.frame_of_view[v]);
    cv::Mat left, right;
    mc.rect.Rectify(frame.left, frame.right, &left, &right);
    WritePng(root / "images" / ViewImageName(model, v, 0), left);
    WritePng(root / "images" / ViewImageName(model, v, 1), right);
  });

  BeginStage(progress, "colmap workspace: database and model", 0);
  const WorkspaceModel wm = MakeWorkspaceModel(model);
  WriteWorkspaceDatabase(wm, model.camera, root / "database.db");
  WriteColmapModelText(wm.rec, (root / "sparse" / "0").string());
  return {{"path", dir},
          {"database", (root / "database.db").string()},
          {"images_path", (root / "images").string()},
          {"sparse_path", (root / "sparse" / "0").string()},
          {"images", wm.rec.images.size()},
          {"points", wm.rec.points.size()},
          {"observations", model.observations.size()},
          {"image_pairs", wm.pairs.size()}};
}
}  // namespace aerograsp
