// Writing outputs so that a reader only ever sees the old file or the whole new one.
//
// Every output of aerograsp goes through these (models, calibrations, configs, exports, logs):
// - WriteFileAtomic: one file, written to `<path>.tmp.<pid>` in the same folder, then renamed.
// - AtomicFileWriter: the same for output produced piece by piece (detect's JSON lines): each
//   piece is flushed to the temporary file as it comes, so a run that ends early (an error, a
//   cancel) still commits what it had; nothing appears at `path` before Commit().
// - OutputTransaction: several files as one output (`export --ply A --json B`, the three files of
//   a COLMAP model). While a transaction is open on a thread, WriteFileAtomic on that thread only
//   stages the file; Commit() renames them all into place after every one was written, so a
//   full disk leaves all of the old outputs, not a mixture. Destroyed without Commit(), the
//   staged files are removed.
//
// Temporary files of processes that died before renaming (kill -9, power loss) are removed the
// next time the same output is written (RemoveStaleTempFiles): a `<name>.tmp.<pid>` whose process
// no longer runs is garbage.
#pragma once

#include <cstdio>
#include <string>
#include <utility>
#include <vector>

namespace aerograsp {

// Writes `contents` to `path` atomically (or stages it in the thread's OutputTransaction).
// Throws Error naming the file on failure; never leaves a half-written `path` behind.
void WriteFileAtomic(const std::string& path, const std::string& contents);

// The temporary file name used for `path` by this process.
std::string TempPathFor(const std::string& path);

// Removes `<path>.tmp.<pid>` files beside `path` whose process is gone; returns how many.
int RemoveStaleTempFiles(const std::string& path);

// A file written in pieces, visible at `path` only after Commit().
class AtomicFileWriter {
 public:
  explicit AtomicFileWriter(std::string path);  // Throws Error when the file cannot be created.
  ~AtomicFileWriter();                          // Without Commit(): the temporary file is removed.
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;

  // Appends and flushes. Throws Error naming the file on a failed write (disk full).
  void Write(const std::string& text);
  // Closes and renames into place. Throws Error on failure (the temporary file is removed).
  void Commit();
  const std::string& path() const { return path_; }

 private:
  std::string path_, tmp_;
  std::FILE* file_ = nullptr;
  bool committed_ = false;
};

// Several outputs as one (see the file comment). Transactions do not nest.
class OutputTransaction {
 public:
  OutputTransaction();
  ~OutputTransaction();
  OutputTransaction(const OutputTransaction&) = delete;
  OutputTransaction& operator=(const OutputTransaction&) = delete;

  // Renames every staged file into place (in the order written) and ends the transaction.
  void Commit();
  // Called by WriteFileAtomic while the transaction is open: `tmp` is fully written.
  void Stage(const std::string& tmp, const std::string& path);
  // The transaction open on this thread, or nullptr.
  static OutputTransaction* Current();

 private:
  std::vector<std::pair<std::string, std::string>> staged_;  // (tmp, path)
};

}  // namespace aerograsp
