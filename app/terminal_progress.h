// Progress on a terminal: a bar with stage name, count and ETA redrawn in place when stderr is a
// TTY; plain "stage: 10/48" lines at 10 % steps otherwise (logs, CI). SIGINT requests a cancel.
#pragma once

#include <string>

#include "io/progress.h"

namespace aerograsp {

class TerminalProgress : public Progress {
 public:
  explicit TerminalProgress(bool enabled);
  ~TerminalProgress() override;

  void BeginStage(const std::string& stage, size_t total) override;
  void Advance(size_t done) override;
  void Message(const std::string& text) override;
  // Ends a bar drawn in place, so that text printed next starts on its own line.
  void FinishLine();

 private:
  void Draw(size_t done);

  bool enabled_;
  bool tty_;
  std::string stage_;
  size_t total_ = 0;
  size_t last_reported_ = 0;
  bool line_open_ = false;
  Stopwatch stage_clock_;
  Stopwatch draw_clock_;
};

// Installs a SIGINT handler that calls RequestCancel() on `progress` (once; a second Ctrl-C exits).
void InstallCancelHandler(Progress* progress);

}  // namespace aerograsp
