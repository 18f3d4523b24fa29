// The Build tab: the form of every `aerograsp build` option (BuildOptions::Register through
// options_form.h) under the Build / Cancel / Load options / Save options buttons, a progress bar
// per stage in an area of fixed height (room for seven stages, then it scrolls: nothing moves
// while a build runs; a cancelled or failed stage says so), a plot of the open model's views
// (mean reprojection error in px and observations, per frame: ShowViews) and the studio's log,
// where a build ends with its summary in words (app/build_summary.h).
//
// A build runs BuildModel in a worker thread on the open capture; Cancel calls
// Progress::RequestCancel. Its progress object lives for one build only, so no signal of an old
// build reaches the bars of the next. A finished build's model goes to StudioWindow::TakeBuiltModel
// (which may ask about unsaved edits first) and StudioWindow::buildFinished reports the end.
#pragma once

#include <memory>

#include <QPointer>
#include <QString>
#include <QWidget>

#include "io/model.h"
#include "io/options.h"
#include "modeling/build.h"

class QPlainTextEdit;
class QProgressBar;
class QPushButton;
class QVBoxLayout;

namespace aerograsp {

class FramePlot;
class OptionsForm;
class QtProgress;
class StudioWindow;

class BuildPanel : public QWidget {
 public:
  BuildPanel(StudioWindow* window, QWidget* parent);
  ~BuildPanel() override;  // Cancels a running build and waits for its thread.

  // Starts building the open capture with the form's options. False with a message when there is
  // no capture, a build runs already or the form has a bad value; with an empty message when the
  // question about unsaved edits was cancelled.
  bool Start(QString* error);
  void Cancel();
  bool building() const;
  // Waits (processing events) until the build ended; false on timeout.
  bool Wait(int timeout_ms);
  const QString& last_message() const { return last_message_; }

  // The form applied to the options (a bad value is left as it was) and the options.
  const BuildOptions& ApplyForm();
  OptionsForm* form() const { return form_; }
  QProgressBar* stage_bar() const;  // The running or last stage's bar.
  QPlainTextEdit* log() const { return log_; }
  void AppendLog(const QString& text);
  // Plots `model`'s views in their order: mean reprojection error (px, left axis) and
  // observations (right axis). An empty model clears the plot.
  void ShowViews(const Model& model);
  FramePlot* view_plot() const { return view_plot_; }

 private:
  struct Worker;
  void OnDone();

  StudioWindow* window_;
  BuildOptions options_;
  OptionRegistry registry_;
  OptionsForm* form_ = nullptr;
  QPushButton* build_button_ = nullptr;
  QPushButton* cancel_button_ = nullptr;
  QVBoxLayout* stage_layout_ = nullptr;
  FramePlot* view_plot_ = nullptr;
  QPlainTextEdit* log_ = nullptr;
  std::unique_ptr<Worker> worker_;
  QtProgress* progress_ = nullptr;  // The running build's; deleted when it ends.
  QPointer<QProgressBar> stage_bar_;
  QString last_message_;
  quint64 edits_at_start_ = 0;  // StudioWindow::edits() when the build started.
};

}  // namespace aerograsp
