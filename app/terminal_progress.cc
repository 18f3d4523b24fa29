#include "app/terminal_progress.h"

#include <unistd.h>
#include <csignal>
#include <cstdio>

namespace aerograsp {
namespace {

Progress* g_cancel_target = nullptr;
volatile std::sig_atomic_t g_interrupts = 0;

void OnSigint(int) {
  g_interrupts = g_interrupts + 1;
  if (g_interrupts > 1) _exit(130);
  if (g_cancel_target) g_cancel_target->RequestCancel();
}

std::string FormatSeconds(double s) {
  char buf[32];
  if (s < 60) {
    std::snprintf(buf, sizeof(buf), "%.0fs", s);
  } else {
    std::snprintf(buf, sizeof(buf), "%dm%02ds", static_cast<int>(s) / 60, static_cast<int>(s) % 60);
  }
  return buf;
}

}  // namespace

TerminalProgress::TerminalProgress(bool enabled)
    : enabled_(enabled), tty_(isatty(fileno(stderr)) != 0) {}

TerminalProgress::~TerminalProgress() { FinishLine(); }

void TerminalProgress::FinishLine() {
  if (line_open_) {
    std::fprintf(stderr, "\n");
    line_open_ = false;
  }
}

void TerminalProgress::BeginStage(const std::string& stage, size_t total) {
  if (!enabled_) return;
  FinishLine();
  stage_ = stage;
  total_ = total;
  last_reported_ = 0;
  stage_clock_.Restart();
  if (tty_) {
    Draw(0);
  } else {
    std::fprintf(stderr, "[%s] started%s\n", stage.c_str(),
                 total ? (" (" + std::to_string(total) + " steps)").c_str() : "");
  }
}

void TerminalProgress::Draw(size_t done) {
  const int width = 30;
  const double frac = total_ ? static_cast<double>(done) / static_cast<double>(total_) : 0.0;
  const int filled = static_cast<int>(frac * width + 0.5);
  std::string bar(static_cast<size_t>(filled), '#');
  bar.resize(width, '.');
  const double elapsed = stage_clock_.ElapsedSeconds();
  if (total_ == 0) {  // A stage without countable steps: no bar, no 0/0.
    std::fprintf(stderr, "\r%-22s working ... %s elapsed%30s", stage_.c_str(),
                 FormatSeconds(elapsed).c_str(), "");
    std::fflush(stderr);
    line_open_ = true;
    return;
  }
  std::string eta = "--";
  if (done > 0 && total_ > 0) eta = FormatSeconds(elapsed / frac - elapsed);
  std::fprintf(stderr, "\r%-22s [%s] %zu/%zu  %s elapsed, ETA %s   ", stage_.c_str(), bar.c_str(),
               done, total_, FormatSeconds(elapsed).c_str(), eta.c_str());
  std::fflush(stderr);
  line_open_ = true;
}

void TerminalProgress::Advance(size_t done) {
  if (!enabled_) return;
  if (tty_) {
    if (draw_clock_.ElapsedMs() > 100 || done == total_) {
      Draw(done);
      draw_clock_.Restart();
    }
    return;
  }
  if (total_ == 0) return;
  const size_t step = total_ >= 10 ? total_ / 10 : 1;
  if (done == total_ || done >= last_reported_ + step) {
    std::fprintf(stderr, "[%s] %zu/%zu (%.1fs)\n", stage_.c_str(), done, total_,
                 stage_clock_.ElapsedSeconds());
    last_reported_ = done;
  }
}

void TerminalProgress::Message(const std::string& text) {
  if (!enabled_) return;
  FinishLine();
  std::fprintf(stderr, "%s\n", text.c_str());
  if (tty_ && !stage_.empty() && total_ > 0) Draw(last_reported_);
}

void InstallCancelHandler(Progress* progress) {
  g_cancel_target = progress;
  std::signal(SIGINT, OnSigint);
}

}  // namespace aerograsp
