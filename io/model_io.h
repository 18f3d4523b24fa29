// Reading and writing models and their exports.
//
// `.agm` files are a 24-byte header (magic, `format_version`, CRC-32, payload size) followed by
// one CBOR (RFC 8949) map, self-describing; points, indices and descriptors are packed
// little-endian binary blobs. Readers accept every older version. Saving is atomic (temp file +
// rename). Loading checks magic, version, sizes and counts before allocating and rejects truncated
// or corrupt files with an Error naming the file.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "io/model.h"

namespace aerograsp {

// File layout (all integers little-endian), see docs/model-format.md for every key:
//   offset 0   8 bytes  magic "AGMODEL\0"
//   offset 8   u32      format_version (1 = current)
//   offset 12  u32      CRC-32 (IEEE, as zlib) of the payload
//   offset 16  u64      payload size in bytes (= file size - 24)
//   offset 24  payload  one CBOR map (RFC 8949) holding the model
constexpr char kModelMagic[8] = {'A', 'G', 'M', 'O', 'D', 'E', 'L', '\0'};
constexpr size_t kModelHeaderSize = 24;

// Validates `model` (Model::Validate) and writes it atomically. Throws Error naming `path`.
void WriteModel(const Model& model, const std::string& path);
// Reads and validates a model of any supported version. Throws Error naming `path` and what is
// wrong (missing file, not a model, newer version, truncated, checksum, malformed or inconsistent
// payload).
Model ReadModel(const std::string& path);

// The same in memory: the whole file as bytes. `source` names the data in messages.
std::string EncodeModel(const Model& model);
Model DecodeModel(const std::string& bytes, const std::string& source);

// COLMAP text model (cameras.txt, images.txt, points3D.txt) of the modeling frames in `dir`
// (created if missing), in the ORIGINAL (unrectified, distorted) capture cameras:
// - cameras 1 (left) and 2 (right), model OPENCV (fx fy cx cy k1 k2 p1 p2), or FULL_OPENCV when
//   the calibration has non-zero k3..k6; principal points shifted by +0.5 to COLMAP's pixel
//   convention (the centre of the top-left pixel is (0.5, 0.5));
// - for view i, image 2i+1 = view.left_image (left camera, left_from_object =
//   left_from_left_rect * cam_from_object) and image 2i+2 = view.right_image
//   (right_from_object = right_from_left * left_from_object); POINTS2D are the view's
//   observations mapped from rectified to original distorted pixels, sorted by point;
// - POINT3D_ID = point index + 1, ERROR = mean distance (px) between the track's 2D points and
//   the point projected with the written cameras and poses.
// Throws Error when the model has no calibration or views, or the distortion cannot be expressed.
void ExportModelColmap(const Model& model, const std::string& dir);

// CRC-32 (IEEE 802.3 polynomial, reflected, as zlib's crc32()).
uint32_t Crc32(const void* data, size_t size);
// RFC 4648 base64 with padding. Decode throws Error on malformed input.
std::string Base64Encode(const void* data, size_t size);
std::string Base64Decode(const std::string& text);

// Everything in the model as JSON (descriptors base64) — `aerograsp export --json`.
nlohmann::json ModelToJson(const Model& model);
void ExportModelJson(const Model& model, const std::string& path);
// Points with colours as binary PLY, for MeshLab/CloudCompare.
void ExportModelPly(const Model& model, const std::string& path);
// Short summary for `aerograsp info`.
nlohmann::json ModelSummary(const Model& model);

}  // namespace aerograsp
