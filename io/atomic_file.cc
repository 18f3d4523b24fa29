#include "io/atomic_file.h"

#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <system_error>

#include <unistd.h>

#include "io/error.h"

namespace aerograsp {
namespace fs = std::filesystem;
namespace {

thread_local OutputTransaction* current_transaction = nullptr;

bool ProcessRuns(long pid) {
  if (pid <= 0) return true;  // Not a name we made: leave it.
  return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM;
}

// Writes the temporary file completely or throws (removing it).
void WriteTemp(const std::string& path, const std::string& tmp, const std::string& contents) {
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw Error(path + ": cannot write (cannot create " + tmp + ")");
  const bool ok = std::fwrite(contents.data(), 1, contents.size(), f) == contents.size();
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) {
    std::remove(tmp.c_str());
    throw Error(path + ": write failed (disk full?)");
  }
}

void RenameIntoPlace(const std::string& tmp, const std::string& path) {
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw Error(path + ": cannot rename temporary file into place");
  }
}

}  // namespace

std::string TempPathFor(const std::string& path) {
  return path + ".tmp." + std::to_string(::getpid());
}

int RemoveStaleTempFiles(const std::string& path) {
  const fs::path p(path);
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  const std::string prefix = p.filename().string() + ".tmp.";
  std::error_code ec;
  fs::directory_iterator it(dir, ec), end;
  int removed = 0;
  for (; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string digits = name.substr(prefix.size());
    if (digits.size() > 10 || digits.find_first_not_of("0123456789") != std::string::npos) continue;
    const long pid = std::strtol(digits.c_str(), nullptr, 10);
    if (pid == ::getpid() || ProcessRuns(pid)) continue;
    std::error_code rm;
    if (fs::remove(it->path(), rm)) ++removed;
  }
  return removed;
}

void WriteFileAtomic(const std::string& path, const std::string& contents) {
  RemoveStaleTempFiles(path);
  const std::string tmp = TempPathFor(path);
  WriteTemp(path, tmp, contents);
  if (OutputTransaction* t = OutputTransaction::Current()) {
    t->Stage(tmp, path);
    return;
  }
  RenameIntoPlace(tmp, path);
}

AtomicFileWriter::AtomicFileWriter(std::string path) : path_(std::move(path)) {
  RemoveStaleTempFiles(path_);
  tmp_ = TempPathFor(path_);
  file_ = std::fopen(tmp_.c_str(), "wb");
  if (!file_) throw Error(path_ + ": cannot write (cannot create " + tmp_ + ")");
}

AtomicFileWriter::~AtomicFileWriter() {
  if (file_) std::fclose(file_);
  if (!committed_) std::remove(tmp_.c_str());
}

void AtomicFileWriter::Write(const std::string& text) {
  if (!file_) throw Error(path_ + ": write after the file was closed");
  if (std::fwrite(text.data(), 1, text.size(), file_) != text.size() || std::fflush(file_) != 0) {
    throw Error(path_ + ": write failed (disk full?)");
  }
}

void AtomicFileWriter::Commit() {
  if (committed_) return;
  const bool closed = file_ && std::fclose(file_) == 0;
  file_ = nullptr;
  if (!closed) {
    std::remove(tmp_.c_str());
    throw Error(path_ + ": write failed (disk full?)");
  }
  RenameIntoPlace(tmp_, path_);
  committed_ = true;
}

OutputTransaction::OutputTransaction() {
  if (current_transaction) throw Error("internal: output transactions do not nest");
  current_transaction = this;
}

OutputTransaction::~OutputTransaction() {
  if (current_transaction == this) current_transaction = nullptr;
  for (const auto& [tmp, path] : staged_) std::remove(tmp.c_str());
}

void OutputTransaction::Stage(const std::string& tmp, const std::string& path) {
  staged_.emplace_back(tmp, path);
}

void OutputTransaction::Commit() {
  if (current_transaction == this) current_transaction = nullptr;
  for (size_t i = 0; i < staged_.size(); ++i) {
    try {
      RenameIntoPlace(staged_[i].first, staged_[i].second);
    } catch (...) {
      staged_.erase(staged_.begin(), staged_.begin() + static_cast<long>(i) + 1);
      throw;
    }
  }
  staged_.clear();
}

OutputTransaction* OutputTransaction::Current() { return current_transaction; }

}  // namespace aerograsp
