#include "app/studio/build_panel.h"

#include <QHBoxLayout>
#include <QLabel>
#include <QPlainTextEdit>
#include <QProgressBar>
#include <QPushButton>
#include <QScrollArea>
#include <QScrollBar>
#include <QThread>
#include <QVBoxLayout>

#include "app/build_summary.h"
#include "app/studio/capture_panel.h"
#include "app/studio/options_form.h"
#include "app/studio/qt_progress.h"
#include "app/studio/studio_common.h"
#include "app/studio/studio_window.h"
#include "app/studio/verify_panel.h"
#include "io/error.h"

namespace aerograsp {

struct BuildPanel::Worker {
  QThread* thread = nullptr;
  std::unique_ptr<BuildResult> result;
  std::string error;
  bool cancelled = false;
};

BuildPanel::BuildPanel(StudioWindow* window, QWidget* parent) : QWidget(parent), window_(window) {
  options_.Register(&registry_);
  auto* layout = new QVBoxLayout(this);
  auto* buttons = new QHBoxLayout;
  build_button_ = new QPushButton("Build", this);
  build_button_->setToolTip("Build the model of the open capture with these options (Ctrl+B)");
  cancel_button_ = new QPushButton("Cancel", this);
  cancel_button_->setToolTip("Stop the running build; the open model stays");
  cancel_button_->setEnabled(false);
  auto* load = new QPushButton("Load options...", this);
  auto* save = new QPushButton("Save options...", this);
  buttons->addWidget(build_button_);
  buttons->addWidget(cancel_button_);
  buttons->addStretch(1);
  buttons->addWidget(load);
  buttons->addWidget(save);
  layout->addLayout(buttons);
  auto* scroll = new QScrollArea(this);
  form_ = new OptionsForm(&registry_, scroll);
  scroll->setWidget(form_);
  scroll->setWidgetResizable(true);
  layout->addWidget(scroll, 3);
  connect(build_button_, &QPushButton::clicked, this, [this] {
    window_->Guard("Cannot build", [&] {
      QString error;
      if (!Start(&error) && !error.isEmpty()) window_->Fail("Cannot build", error);
    });
  });
  connect(cancel_button_, &QPushButton::clicked, this, [this] { Cancel(); });
  connect(load, &QPushButton::clicked, this, [this] {
    window_->Guard("Cannot load the options", [&] {
      const QString path =
          window_->ChooseFile("open", "Load options", window_->ProposedDir(), "options (*.json)");
      std::string error;
      if (!path.isEmpty() && !form_->LoadFile(path.toStdString(), &error)) {
        window_->Fail("Cannot load the options", QString::fromStdString(error));
      }
    });
  });
  connect(save, &QPushButton::clicked, this, [this] {
    window_->Guard("Cannot save the options", [&] {
      const QString path = window_->ChooseSavePath("Save options", "json", "options (*.json)");
      std::string error;
      if (!path.isEmpty() && !form_->SaveFile(path.toStdString(), &error)) {
        window_->Fail("Cannot save the options", QString::fromStdString(error));
      }
    });
  });
  auto* stages_scroll = new QScrollArea(this);
  stages_scroll->setObjectName("stages");
  stages_scroll->setWidgetResizable(true);
  // Room for the seven stages of a build without scrolling; more scroll.
  const int stage_row = std::max(QProgressBar().sizeHint().height(), fontMetrics().height()) + 2;
  stages_scroll->setFixedHeight(7 * stage_row + 2);
  stages_scroll->setFrameShape(QFrame::NoFrame);
  auto* stages = new QWidget(stages_scroll);
  stage_layout_ = new QVBoxLayout(stages);
  stage_layout_->setContentsMargins(0, 0, 4, 0);
  stage_layout_->setSpacing(2);
  stage_layout_->addStretch(1);
  stages_scroll->setWidget(stages);
  // The newest stage stays in sight.
  QScrollBar* stages_bar = stages_scroll->verticalScrollBar();
  connect(stages_bar, &QScrollBar::rangeChanged, stages_bar,
          [stages_bar](int, int max) { stages_bar->setValue(max); });
  layout->addWidget(stages_scroll);
  view_plot_ = new FramePlot(this);
  view_plot_->setObjectName("view_plot");
  view_plot_->setFixedHeight(170);
  view_plot_->setToolTip("The open model's views: mean reprojection error and observations");
  layout->addWidget(view_plot_);
  log_ = new QPlainTextEdit(this);
  log_->setReadOnly(true);
  log_->setFont(QFont("monospace", 8));
  layout->addWidget(log_, 1);
}

BuildPanel::~BuildPanel() {
  if (worker_ && worker_->thread) {
    if (progress_) progress_->RequestCancel();
    worker_->thread->wait();
  }
}

void BuildPanel::AppendLog(const QString& text) { log_->appendPlainText(text); }

void BuildPanel::ShowViews(const Model& model) {
  FramePlot::Series error{"reprojection px", QColor(255, 150, 40), {}, false};
  FramePlot::Series observations{"observations", QColor(120, 170, 255), {}, true};
  for (const ModelingView& v : model.views) {
    error.values.push_back(v.mean_reprojection_error_px);
    observations.values.push_back(v.num_observations);
  }
  view_plot_->SetData({error, observations}, "error, px", "observations");
}

const BuildOptions& BuildPanel::ApplyForm() {
  std::string error;
  form_->Apply(&error);
  return options_;
}

QProgressBar* BuildPanel::stage_bar() const { return stage_bar_.data(); }

bool BuildPanel::building() const { return worker_ && worker_->thread; }

bool BuildPanel::Start(QString* error) {
  const Capture* capture = window_->capture_panel()->capture();
  if (!capture) {
    *error = "open a capture first";
    return false;
  }
  if (building()) {
    *error = "a build is running already";
    return false;
  }
  std::string message;
  if (!form_->Apply(&message) || !options_.Check(&message)) {
    *error = QString::fromStdString(message);
    return false;
  }
  if (!window_->MaybeSaveChanges()) {
    error->clear();
    return false;
  }
  edits_at_start_ = window_->edits();
  while (stage_layout_->count() > 1) {  // The stage rows of the last build; the stretch stays.
    QLayoutItem* item = stage_layout_->takeAt(0);
    delete item->widget();
    delete item;
  }
  progress_ = new QtProgress(this);
  stage_bar_ = nullptr;
  connect(progress_, &QtProgress::stageBegun, this, [this](const QString& stage, qulonglong total) {
    if (stage_bar_) {
      stage_bar_->setRange(0, 1);
      stage_bar_->setValue(1);
    }
    auto* row = new QWidget;
    auto* h = new QHBoxLayout(row);
    h->setContentsMargins(0, 0, 0, 0);
    auto* label = new QLabel(stage, row);
    label->setMinimumWidth(130);
    auto* bar = new QProgressBar(row);
    bar->setRange(0, static_cast<int>(total));
    h->addWidget(label);
    h->addWidget(bar, 1);
    stage_layout_->insertWidget(stage_layout_->count() - 1, row);
    stage_bar_ = bar;
    window_->Log("[" + stage + "]");
  });
  connect(progress_, &QtProgress::advanced, this, [this](qulonglong done) {
    if (stage_bar_) stage_bar_->setValue(static_cast<int>(done));
  });
  connect(progress_, &QtProgress::message, this, [this](const QString& m) { window_->Log(m); });

  worker_ = std::make_unique<Worker>();
  Worker* worker = worker_.get();
  const BuildOptions options = options_;
  QtProgress* progress = progress_;
  worker->thread = QThread::create([worker, capture, options, progress] {
    try {
      worker->result = std::make_unique<BuildResult>(BuildModel(*capture, options, progress));
    } catch (const CancelledError&) {
      worker->cancelled = true;
    } catch (const std::exception& e) {
      worker->error = ExceptionText(e).toStdString();
    }
  });
  connect(worker->thread, &QThread::finished, this,
          [this] { window_->Guard("Build", [&] { OnDone(); }); });
  build_button_->setEnabled(false);
  cancel_button_->setEnabled(true);
  window_->Log("building " + QString::fromStdString(capture->path()) + " ...");
  worker->thread->start();
  return true;
}

void BuildPanel::Cancel() {
  if (progress_ && building()) {
    progress_->RequestCancel();
    window_->Log("cancelling ...");
  }
}

void BuildPanel::OnDone() {
  std::unique_ptr<Worker> worker = std::move(worker_);
  worker->thread->wait();
  worker->thread->deleteLater();
  // The worker has ended and its progress signals were delivered before QThread::finished (same
  // queue): the build's progress object goes, and its connections with it.
  delete progress_;
  progress_ = nullptr;
  if (stage_bar_ && stage_bar_->maximum() == 0) {  // A stage without a count: mark it done.
    stage_bar_->setRange(0, 1);
    stage_bar_->setValue(1);
  }
  build_button_->setEnabled(true);
  cancel_button_->setEnabled(false);
  bool ok = false;
  if (worker->cancelled || !worker->error.empty()) {
    last_message_ = worker->cancelled ? QString("build cancelled")
                                      : "build failed: " + QString::fromStdString(worker->error);
    if (stage_bar_) {  // Not a bar left at its last percent.
      if (stage_bar_->value() < stage_bar_->minimum()) stage_bar_->setValue(stage_bar_->minimum());
      stage_bar_->setFormat(worker->cancelled ? "cancelled" : "failed");
    }
  } else if (!window_->TakeBuiltModel(worker->result->model, window_->edits() != edits_at_start_)) {
    // Edited while the build ran and the question was cancelled: those edits win.
    last_message_ = "built model not loaded: the model edited during the build stays open";
  } else {
    ok = true;
    const Model& model = window_->model();
    last_message_ =
        QString("built %1 points, %2 views").arg(model.num_points()).arg(model.views.size());
    window_->Log(
        QString::fromStdString(FormatBuildSummary(worker->result->summary.ToJson())).trimmed());
  }
  window_->Log(last_message_);
  if (!ok && !worker->cancelled) window_->Fail("Build", last_message_, /*log=*/false);
  window_->BuildEnded(ok, last_message_);
}

bool BuildPanel::Wait(int timeout_ms) {
  return window_->ProcessEventsWhile([this] { return building(); }, timeout_ms);
}

}  // namespace aerograsp
