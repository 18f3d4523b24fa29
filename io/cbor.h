// Internal to aerograsp_io (not installed): the byte-level pieces of the `.agm` format
// (io/model_io.h) that its reader and its exports share.
//
// - Little-endian packing of the payload's binary blobs (u32, u64, IEEE float32), whatever the
//   host's byte order.
// - ParseCbor: RFC 8949 CBOR into nlohmann::json, strict (no trailing bytes), refusing input
//   nested deeper than kMaxCborDepth levels (nlohmann's binary reader recurses once per level, so
//   a hostile file could otherwise exhaust the stack) and maps that hold a key twice (the DOM
//   would silently keep the last one).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace aerograsp {

using Binary = std::vector<uint8_t>;  // Packed blob; json::binary() wraps it.

constexpr int kMaxCborDepth = 32;

inline void PutU32(uint32_t v, uint8_t* out) {
  for (int i = 0; i < 4; ++i) out[i] = static_cast<uint8_t>(v >> (8 * i));
}
inline uint32_t GetU32(const uint8_t* in) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(in[i]) << (8 * i);
  return v;
}
inline void PutU64(uint64_t v, uint8_t* out) {
  for (int i = 0; i < 8; ++i) out[i] = static_cast<uint8_t>(v >> (8 * i));
}
inline uint64_t GetU64(const uint8_t* in) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<uint64_t>(in[i]) << (8 * i);
  return v;
}
inline void PutF32(float f, uint8_t* out) {
  uint32_t v;
  std::memcpy(&v, &f, 4);
  PutU32(v, out);
}
inline float GetF32(const uint8_t* in) {
  const uint32_t v = GetU32(in);
  float f;
  std::memcpy(&f, &v, 4);
  return f;
}

inline Binary PackU32(const std::vector<uint32_t>& values) {
  Binary out(values.size() * 4);
  for (size_t i = 0; i < values.size(); ++i) PutU32(values[i], out.data() + 4 * i);
  return out;
}

inline std::vector<uint32_t> UnpackU32(const Binary& blob) {
  std::vector<uint32_t> values(blob.size() / 4);
  for (size_t i = 0; i < values.size(); ++i) values[i] = GetU32(blob.data() + 4 * i);
  return values;
}

// Parses `size` bytes of CBOR at `data` into *root. Throws Error "SOURCE: malformed CBOR
// payload[: why]" or "SOURCE: malformed payload: ..." (too deep, duplicate key).
void ParseCbor(const uint8_t* data, size_t size, const std::string& source, nlohmann::json* root);

}  // namespace aerograsp
