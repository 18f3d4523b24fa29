// Fuzzes the .agm model reader (DecodeModel, which ReadModel runs on the file's bytes).
//
// Each input is decoded as given, then once more with the header's payload size and CRC-32 made
// to match, so that mutations reach the CBOR payload instead of stopping at the checksum.
#include <cstdint>
#include <cstring>
#include <string>

#include "io/error.h"
#include "io/model_export.h"
#include "io/model_io.h"
#include "tests/fuzz/fuzz_files.h"

namespace {

void Decode(const std::string& bytes) {
  try {
    const aerograsp::Model model = aerograsp::DecodeModel(bytes, "fuzz.agm");
    // What the reader accepts must be summarised and written back without surprises.
    aerograsp::ModelSummary(model);
    aerograsp::EncodeModel(model);
  } catch (const aerograsp::Error& e) {
    aerograsp::fuzz::Refused(e);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string bytes(reinterpret_cast<const char*>(data), size);
  Decode(bytes);
  if (bytes.size() >= aerograsp::kModelHeaderSize &&
      std::memcmp(bytes.data(), aerograsp::kModelMagic, sizeof(aerograsp::kModelMagic)) == 0) {
    const uint64_t payload_size = bytes.size() - aerograsp::kModelHeaderSize;
    const uint32_t crc = aerograsp::Crc32(bytes.data() + aerograsp::kModelHeaderSize, payload_size);
    for (int i = 0; i < 4; ++i) bytes[12 + i] = static_cast<char>((crc >> (8 * i)) & 0xff);
    for (int i = 0; i < 8; ++i) bytes[16 + i] = static_cast<char>((payload_size >> (8 * i)) & 0xff);
    Decode(bytes);
  }
  return 0;
}
