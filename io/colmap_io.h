// COLMAP sparse models (cameras, images, points3D) in COLMAP 3.8's text and binary formats, and
// rig_bundle_adjuster's rig configuration: the one reader and writer of COLMAP's files in
// aerograsp (the model export, io/model_export.h, and the COLMAP backend's workspace,
// modeling/colmap_backend.h, both write through it).
//
// The structs mirror COLMAP's files one to one, with COLMAP's conventions kept as they are:
// `cam_from_world` poses (COLMAP's QW QX QY QZ TX TY TZ), pixel coordinates whose top-left pixel
// centre is (0.5, 0.5) (OpenCV's is (0, 0): x_colmap = x_opencv + 0.5), point ids from 1, and
// `point3D_id = -1` for a 2D point without a 3D point. Nothing here converts to aerograsp's
// frames; the model export and the COLMAP backend do that.
//
// Readers accept either format in a folder (cameras.txt/images.txt/points3D.txt, or the same
// names with .bin) and throw Error naming the file and line (text) or the record (binary) on
// malformed input. The writer writes text, each file atomically, ids sorted, with COLMAP's `#`
// header lines. Every floating-point number (parameters, poses, pixels, points, errors and the
// header lines' means) is written with 17 significant digits (max_digits10 of double), so that
// reading the text back gives the very same doubles.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace aerograsp {

// COLMAP camera model ids and names (COLMAP's camera_models.h order).
enum class ColmapCameraModel : int {
  kSimplePinhole = 0,
  kPinhole = 1,
  kSimpleRadial = 2,
  kRadial = 3,
  kOpenCv = 4,
  kOpenCvFisheye = 5,
  kFullOpenCv = 6,
  kFov = 7,
  kSimpleRadialFisheye = 8,
  kRadialFisheye = 9,
  kThinPrismFisheye = 10,
};
// "PINHOLE" <-> 1 and the number of parameters each model has. Throw Error for unknown ones.
std::string ColmapCameraModelName(int model_id);
int ColmapCameraModelId(const std::string& name);
int ColmapCameraModelNumParams(int model_id);

struct ColmapCamera {
  uint32_t id = 0;
  int model_id = static_cast<int>(ColmapCameraModel::kPinhole);
  int width = 0, height = 0;
  std::vector<double> params;  // As COLMAP orders them (PINHOLE: fx fy cx cy).
};

struct ColmapImage {
  uint32_t id = 0;
  uint32_t camera_id = 0;
  std::string name;  // Relative to the image folder ("left/000012.png").
  // Pose of the camera: point_in_cam = cam_from_world * point_in_world.
  Eigen::Quaterniond cam_from_world_q = Eigen::Quaterniond::Identity();
  Eigen::Vector3d cam_from_world_t = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector2d> points2D;  // COLMAP pixel convention.
  std::vector<int64_t> point3D_ids;       // Per 2D point; -1 = none.

  // The pose as a rigid transform (the quaternion normalized), and from one (w >= 0 kept).
  Eigen::Isometry3d CamFromWorld() const;
  void SetCamFromWorld(const Eigen::Isometry3d& cam_from_world);
};

struct ColmapPoint3D {
  uint64_t id = 0;
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();
  std::array<uint8_t, 3> rgb = {0, 0, 0};
  double error = 0;                                  // Mean reprojection error, px.
  std::vector<std::pair<uint32_t, uint32_t>> track;  // (image id, 2D point index).
};

struct ColmapReconstruction {
  std::map<uint32_t, ColmapCamera> cameras;
  std::map<uint32_t, ColmapImage> images;
  std::map<uint64_t, ColmapPoint3D> points;
};

// Reads `dir` (text when cameras.txt exists, else binary). Throws Error naming the file when
// neither exists or a file is malformed, and when images reference missing cameras.
ColmapReconstruction ReadColmapModel(const std::string& dir);
ColmapReconstruction ReadColmapModelText(const std::string& dir);
ColmapReconstruction ReadColmapModelBinary(const std::string& dir);

// Writes cameras.txt, images.txt and points3D.txt into `dir` (created if missing).
void WriteColmapModelText(const ColmapReconstruction& model, const std::string& dir);

// A camera rig for `colmap rig_bundle_adjuster --rig_config_path`: every image whose name starts
// with a camera's `image_prefix` belongs to that camera, and `rel_q`/`rel_t` are its pose
// relative to the reference camera (cam_from_ref, COLMAP's rel_qvec QW QX QY QZ and rel_tvec).
struct ColmapRigCamera {
  uint32_t camera_id = 0;
  std::string image_prefix;
  Eigen::Quaterniond rel_q = Eigen::Quaterniond::Identity();
  Eigen::Vector3d rel_t = Eigen::Vector3d::Zero();
};
struct ColmapRig {
  uint32_t ref_camera_id = 0;
  std::vector<ColmapRigCamera> cameras;
};

// Writes `rigs` as COLMAP's rig configuration (a JSON array of rigs, indented by 2) atomically
// to `path`.
void WriteColmapRigConfig(const std::vector<ColmapRig>& rigs, const std::string& path);

}  // namespace aerograsp
