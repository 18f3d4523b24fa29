// Scratch files for the fuzz targets (see fuzz_files.h).
#include "tests/fuzz/fuzz_files.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <stdexcept>

#include "io/capture.h"

namespace aerograsp::fuzz {
namespace fs = std::filesystem;

const std::string& ScratchDir() {
  static const std::string dir = [] {
    const char* base = fs::is_directory("/dev/shm") ? "/dev/shm" : "/tmp";
    std::string templ = std::string(base) + "/aerograsp-fuzz-XXXXXX";
    if (!mkdtemp(&templ[0])) throw std::runtime_error("cannot create " + templ);
    static std::string to_remove;
    to_remove = templ;
    std::atexit([] { RemoveAll(to_remove); });
    return templ;
  }();
  return dir;
}

void WriteFile(const std::string& path, const std::string& contents) {
  std::error_code ec;
  fs::create_directories(fs::path(path).parent_path(), ec);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
  if (!out) throw std::runtime_error("cannot write " + path);
}

void RemoveAll(const std::string& path) {
  std::error_code ec;
  fs::remove_all(path, ec);
}

std::vector<std::string> SplitFiles(const uint8_t* data, size_t size, size_t max_parts) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string sep = kFileSeparator;
  std::vector<std::string> parts;
  size_t begin = 0;
  while (parts.size() + 1 < max_parts) {
    const size_t at = text.find(sep, begin);
    if (at == std::string::npos) break;
    parts.push_back(text.substr(begin, at - begin));
    begin = at + sep.size();
  }
  parts.push_back(text.substr(begin));
  return parts;
}

void Refused(const Error& error) {
  static const bool verbose = std::getenv("AEROGRASP_FUZZ_VERBOSE") != nullptr;
  if (verbose) std::fprintf(stderr, "refused: %s\n", error.what());
}

void OpenCaptureFile(const std::string& name, const uint8_t* data, size_t size) {
  const std::string path = ScratchDir() + "/" + name;
  WriteFile(path, std::string(reinterpret_cast<const char*>(data), size));
  try {
    const std::unique_ptr<Capture> capture = Capture::Open(path);
    for (size_t i = 0; i < capture->size() && i < 3; ++i) capture->Read(i);
  } catch (const Error& e) {
    Refused(e);
  }
  RemoveAll(path);
}

}  // namespace aerograsp::fuzz
