// Progress reporting and cancellation for long work.
//
// Long-running library functions take a `Progress*` (may be null). They announce stages with
// `BeginStage(name, total)`, report `Advance(done)` and call `CheckCancelled()` between units of
// work, which throws `CancelledError` once `RequestCancel()` was called from any thread.
// The command line renders a bar with stage and ETA on a terminal and plain lines otherwise
// (app/terminal_progress.h); the studio forwards the same calls to its progress widgets.
#pragma once

#include <atomic>
#include <chrono>
#include <string>

namespace aerograsp {

class Progress {
 public:
  virtual ~Progress() = default;

  // A new stage with `total` units of work (0 when unknown).
  virtual void BeginStage(const std::string& stage, size_t total) {}
  // `done` units of the current stage are finished.
  virtual void Advance(size_t done) {}
  // A line for the log (warnings, notable facts).
  virtual void Message(const std::string& text) {}

  void RequestCancel() { cancelled_.store(true); }
  bool cancelled() const { return cancelled_.load(); }
  // Throws CancelledError when a cancel was requested.
  void CheckCancelled() const;

 private:
  std::atomic<bool> cancelled_{false};
};

// Helpers that accept a null sink.
inline void BeginStage(Progress* p, const std::string& stage, size_t total) {
  if (p) p->BeginStage(stage, total);
}
inline void Advance(Progress* p, size_t done) {
  if (p) p->Advance(done);
}
inline void Message(Progress* p, const std::string& text) {
  if (p) p->Message(text);
}
void CheckCancelled(const Progress* p);

// Wall-clock stopwatch for the per-stage timings every summary reports.
class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  double ElapsedSeconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  double ElapsedMs() const { return 1000.0 * ElapsedSeconds(); }
  void Restart() { start_ = std::chrono::steady_clock::now(); }

 private:
  std::chrono::steady_clock::time_point start_;
};

}  // namespace aerograsp
