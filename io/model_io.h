// Reading and writing models and their exports.
//
// `.agm` files are CBOR (RFC 8949) maps, self-describing and versioned by an integer
// `format_version`; descriptors are stored as one binary blob. Readers accept every older
// version. Saving is atomic (temp file + rename). Loading checks magic, version, sizes and counts
// before allocating and rejects truncated or corrupt files with an Error naming the file.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "io/model.h"

namespace aerograsp {

void WriteModel(const Model& model, const std::string& path);
Model ReadModel(const std::string& path);

// Everything in the model as JSON (descriptors base64) — `aerograsp export --json`.
nlohmann::json ModelToJson(const Model& model);
void ExportModelJson(const Model& model, const std::string& path);
// Points with colours as binary PLY, for MeshLab/CloudCompare.
void ExportModelPly(const Model& model, const std::string& path);
// Short summary for `aerograsp info`.
nlohmann::json ModelSummary(const Model& model);

}  // namespace aerograsp
