// Reading and writing models: the `.agm` format. The exports (PLY, JSON, COLMAP) and the
// summary are in io/model_export.h.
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

// CRC-32 (IEEE 802.3 polynomial, reflected, as zlib's crc32()).
uint32_t Crc32(const void* data, size_t size);
// RFC 4648 base64 with padding. Decode throws Error on malformed input.
std::string Base64Encode(const void* data, size_t size);
std::string Base64Decode(const std::string& text);

}  // namespace aerograsp
