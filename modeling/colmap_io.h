// COLMAP sparse models (cameras, images, points3D) in COLMAP 3.8's text and binary formats.
//
// The structs mirror COLMAP's files one to one, with COLMAP's conventions kept as they are:
// `cam_from_world` poses (COLMAP's QW QX QY QZ TX TY TZ), pixel coordinates whose top-left pixel
// centre is (0.5, 0.5) (OpenCV's is (0, 0): x_colmap = x_opencv + 0.5), point ids from 1, and
// `point3D_id = -1` for a 2D point without a 3D point. Nothing here converts to aerograsp's
// frames; the COLMAP backend (modeling/colmap_backend.h) does that.
//
// Readers accept either format in a folder (cameras.txt/images.txt/points3D.txt, or the same
// names with .bin) and throw Error naming the file and line (text) or the record (binary) on
// malformed input. The writer writes text, each file atomically, ids sorted, with COLMAP's `#`
// header lines.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "modeling/geometry.h"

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

  Rigid3 CamFromWorld() const;
  void SetCamFromWorld(const Rigid3& cam_from_world);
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

}  // namespace aerograsp
