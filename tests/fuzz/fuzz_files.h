// Scratch files for the fuzz targets whose readers take paths: one folder per process in /dev/shm
// (a tmpfs, so a run costs no disk I/O), removed at exit.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "io/error.h"

namespace aerograsp::fuzz {

// The process's scratch folder, created on first use.
const std::string& ScratchDir();
// Writes `contents` to `path` (parents created).
void WriteFile(const std::string& path, const std::string& contents);
// Removes `path` and everything below it, ignoring errors.
void RemoveAll(const std::string& path);
// Splits `data` into at most `max_parts` files at each kFileSeparator line.
constexpr char kFileSeparator[] = "\n#=#\n";
std::vector<std::string> SplitFiles(const uint8_t* data, size_t size, size_t max_parts);
// Called with each Error an input is refused with; prints it when AEROGRASP_FUZZ_VERBOSE is set
// (to see what the seeds reach).
void Refused(const Error& error);
// Writes `data` to ScratchDir()/`name`, opens it as a capture (Capture::Open) and reads its first
// three frames; an Error goes to Refused. The file is removed afterwards.
void OpenCaptureFile(const std::string& name, const uint8_t* data, size_t size);

}  // namespace aerograsp::fuzz
