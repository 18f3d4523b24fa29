// A model's exports for other tools, and its summary. Each file is written atomically.
//
// - JSON (`aerograsp export --json`): everything in the model, descriptors as base64; the same
//   fields as the `.agm` payload (docs/model-format.md) with the blobs unpacked.
// - PLY (`--ply`): the points with their colours, binary little-endian, object frame, metres.
// - COLMAP (`--colmap`): a text sparse model of the modeling frames in the original cameras.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "io/colmap_io.h"
#include "io/model.h"

namespace aerograsp {

// Everything in the model as JSON (descriptors base64) — `aerograsp export --json`.
nlohmann::json ModelToJson(const Model& model);
void ExportModelJson(const Model& model, const std::string& path);
// Points with colours as binary PLY, for MeshLab/CloudCompare.
void ExportModelPly(const Model& model, const std::string& path);
// Short summary for `aerograsp info`.
nlohmann::json ModelSummary(const Model& model);

// COLMAP text model (cameras.txt, images.txt, points3D.txt) of the modeling frames in `dir`
// (created if missing), in the ORIGINAL (unrectified, distorted) capture cameras:
// - cameras 1 (left) and 2 (right), model OPENCV (fx fy cx cy k1 k2 p1 p2), or FULL_OPENCV when
//   the calibration has non-zero k3..k6; principal points shifted by +0.5 to COLMAP's pixel
//   convention (the centre of the top-left pixel is (0.5, 0.5));
// - for view i, image 2i+1 = view.left_image (left camera, left_from_object =
//   left_from_left_rect * view.left_rect_from_object) and image 2i+2 = view.right_image
//   (right_from_object = right_from_left * left_from_object); POINTS2D are the view's
//   observations mapped from rectified to original distorted pixels, sorted by point;
// - POINT3D_ID = point index + 1, ERROR = mean distance (px) between the track's 2D points and
//   the point projected with the written cameras and poses.
// Throws Error when the model has no calibration or modeling camera, or the distortion cannot be
// expressed. Written by WriteColmapModelText (io/colmap_io.h), so every number has 17
// significant digits and reads back as the same double.
void ExportModelColmap(const Model& model, const std::string& dir);
// The same model as a COLMAP reconstruction in memory (what ExportModelColmap writes).
ColmapReconstruction ModelToColmapReconstruction(const Model& model);

}  // namespace aerograsp
