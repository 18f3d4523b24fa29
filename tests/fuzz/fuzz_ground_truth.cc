// Fuzzes the gt.json ground-truth reader of `aerograsp detect --ground-truth`
// (app/ground_truth.h).
#include <cstdint>
#include <sstream>
#include <string>

#include "app/ground_truth.h"
#include "io/error.h"
#include "tests/fuzz/fuzz_files.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    aerograsp::ParseGroundTruth(in, "gt.json");
  } catch (const aerograsp::Error& e) {
    aerograsp::fuzz::Refused(e);
  }
  return 0;
}
