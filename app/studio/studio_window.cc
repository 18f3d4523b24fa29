#include "app/studio/studio_window.h"

#include <cmath>
#include <iomanip>
#include <sstream>

#include <QVTKOpenGLNativeWidget.h>
#include <vtkBoxRepresentation.h>
#include <vtkBoxWidget2.h>
#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkInteractorStyleTrackballCamera.h>
#include <vtkRenderWindowInteractor.h>
#include <vtkRenderer.h>
#include <QAction>
#include <QApplication>
#include <QCheckBox>
#include <QCloseEvent>
#include <QComboBox>
#include <QDir>
#include <QDoubleSpinBox>
#include <QDragEnterEvent>
#include <QDropEvent>
#include <QElapsedTimer>
#include <QFile>
#include <QFileDialog>
#include <QFileInfo>
#include <QFormLayout>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QListWidget>
#include <QMenuBar>
#include <QMessageBox>
#include <QMimeData>
#include <QMouseEvent>
#include <QPainter>
#include <QPlainTextEdit>
#include <QProgressBar>
#include <QPushButton>
#include <QRegularExpression>
#include <QScrollArea>
#include <QScrollBar>
#include <QSettings>
#include <QSplitter>
#include <QStandardPaths>
#include <QStatusBar>
#include <QTabWidget>
#include <QTableWidget>
#include <QThread>
#include <QToolBar>
#include <QUndoCommand>
#include <QUndoStack>
#include <QUrl>
#include <opencv2/imgproc.hpp>

#include "app/build_summary.h"
#include "app/studio/options_form.h"
#include "app/studio/qt_progress.h"
#include "io/error.h"
#include "io/model_io.h"
#include "io/options.h"
#include "io/rectify.h"
#include "modeling/features/features.h"
#include "modeling/quality.h"
#include "modeling/runtime/annotate.h"
#include "modeling/runtime/stereo_features.h"
#include "viewer/grasp_handle.h"
#include "viewer/scene.h"

namespace aerograsp {

// x/y/z of the detected object position over the frames (gaps where it was not found).
class PosePlot : public QWidget {
 public:
  explicit PosePlot(QWidget* parent = nullptr) : QWidget(parent) { setMinimumHeight(140); }
  void SetData(std::vector<bool> found, std::vector<Eigen::Vector3d> xyz) {
    found_ = std::move(found);
    xyz_ = std::move(xyz);
    update();
  }

 protected:
  void paintEvent(QPaintEvent*) override {
    QPainter p(this);
    p.fillRect(rect(), QColor(30, 30, 36));
    p.setPen(QColor(200, 200, 200));
    p.drawText(6, 14, "object position in the camera, m (x red, y green, z blue)");
    if (xyz_.empty()) return;
    double lo = 1e9, hi = -1e9;
    for (size_t i = 0; i < xyz_.size(); ++i) {
      if (!found_[i]) continue;
      lo = std::min(lo, xyz_[i].minCoeff());
      hi = std::max(hi, xyz_[i].maxCoeff());
    }
    if (lo > hi) return;
    if (hi - lo < 1e-3) hi = lo + 1e-3;
    const QRectF area(40, 22, width() - 50, height() - 36);
    p.setPen(QColor(90, 90, 90));
    p.drawRect(area);
    p.drawText(2, static_cast<int>(area.top()) + 10, QString::number(hi, 'f', 2));
    p.drawText(2, static_cast<int>(area.bottom()), QString::number(lo, 'f', 2));
    const QColor colors[3] = {QColor(240, 80, 80), QColor(80, 220, 80), QColor(90, 140, 255)};
    const double n = std::max<double>(1, xyz_.size() - 1);
    for (int axis = 0; axis < 3; ++axis) {
      p.setPen(QPen(colors[axis], 2));
      QPointF last;
      bool have_last = false;
      for (size_t i = 0; i < xyz_.size(); ++i) {
        if (!found_[i]) {
          have_last = false;
          continue;
        }
        const QPointF q(area.left() + area.width() * i / n,
                        area.bottom() - area.height() * (xyz_[i][axis] - lo) / (hi - lo));
        if (have_last) p.drawLine(last, q);
        p.drawEllipse(q, 1.5, 1.5);
        last = q;
        have_last = true;
      }
    }
  }

 private:
  std::vector<bool> found_;
  std::vector<Eigen::Vector3d> xyz_;
};

struct StudioWindow::Worker {
  QThread* thread = nullptr;
  std::unique_ptr<BuildResult> result;
  std::vector<VerifyFrame> frames;
  DetectorOptions detector_options;
  std::string error;
  bool cancelled = false;
};

namespace {

QImage ToQImage(const cv::Mat& image) {
  cv::Mat bgr;
  if (image.channels() == 1) {
    cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR);
  } else {
    bgr = image;
  }
  return QImage(bgr.data, bgr.cols, bgr.rows, static_cast<int>(bgr.step), QImage::Format_BGR888)
      .copy();
}

cv::Mat Gray(const cv::Mat& image) {
  if (image.channels() == 1) return image;
  cv::Mat gray;
  cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  return gray;
}

QString Vec3Text(const Eigen::Vector3d& v, double scale, int precision) {
  return QString("%1, %2, %3")
      .arg(scale * v.x(), 0, 'f', precision)
      .arg(scale * v.y(), 0, 'f', precision)
      .arg(scale * v.z(), 0, 'f', precision);
}

bool ParseVec3(const QString& text, double scale, Eigen::Vector3d* out) {
  const QStringList parts = text.split(',', Qt::SkipEmptyParts);
  if (parts.size() != 3) return false;
  for (int i = 0; i < 3; ++i) {
    bool ok = false;
    (*out)[i] = parts[i].trimmed().toDouble(&ok) / scale;
    if (!ok || !std::isfinite((*out)[i])) return false;
  }
  return true;
}

// Undo steps: the whole grasp list, or the whole model, before and after.
class GraspListCommand : public QUndoCommand {
 public:
  GraspListCommand(StudioWindow* window, std::vector<Grasp> before, std::vector<Grasp> after,
                   const QString& text)
      : QUndoCommand(text), window_(window), before_(std::move(before)), after_(std::move(after)) {}
  void undo() override { window_->SetGraspsInternal(before_); }
  void redo() override { window_->SetGraspsInternal(after_); }

 private:
  StudioWindow* window_;
  std::vector<Grasp> before_, after_;
};

class ModelCommand : public QUndoCommand {
 public:
  ModelCommand(StudioWindow* window, Model before, Model after, const QString& text)
      : QUndoCommand(text), window_(window), before_(std::move(before)), after_(std::move(after)) {}
  void undo() override { window_->SetModelInternal(before_, false); }
  void redo() override { window_->SetModelInternal(after_, false); }

 private:
  StudioWindow* window_;
  Model before_, after_;
};

enum GraspColumn { kName, kPosition, kApproach, kClosing, kOpening, kQuality, kNumColumns };

}  // namespace

StudioWindow::StudioWindow(const StudioSettings& settings, QWidget* parent)
    : QMainWindow(parent), settings_(settings), scene_(std::make_unique<ModelScene>()) {
  setWindowTitle("aerograsp studio");
  setAcceptDrops(true);
  resize(1500, 900);
  undo_ = new QUndoStack(this);
  build_registry_ = std::make_unique<OptionRegistry>();
  build_options_.Register(build_registry_.get());
  verify_registry_ = std::make_unique<OptionRegistry>();
  verify_capture_options_.Register(verify_registry_.get());
  verify_detector_.Register(verify_registry_.get());
  verify_stereo_.Register(verify_registry_.get());
  verify_arm_.Register(verify_registry_.get());

  view_ = new QVTKOpenGLNativeWidget(this);
  auto window = vtkSmartPointer<vtkGenericOpenGLRenderWindow>::New();
  view_->setRenderWindow(window);
  render_window_ = window;
  render_window_->AddRenderer(scene_->renderer());
  auto style = vtkSmartPointer<vtkInteractorStyleTrackballCamera>::New();
  view_->interactor()->SetInteractorStyle(style);
  view_->installEventFilter(this);
  view_->setMinimumSize(400, 300);
  grasp_handle_ = std::make_unique<GraspHandle>(scene_->renderer(), view_->interactor());
  grasp_handle_->on_drag = [this](const Grasp& live) {
    if (selected_grasp_ < 0 || selected_grasp_ >= static_cast<int>(model_.grasps.size())) return;
    std::vector<Grasp> grasps = model_.grasps;
    grasps[selected_grasp_] = live;
    scene_->SetGrasps(grasps, selected_grasp_, suggest_options_.gripper);
    statusBar()->showMessage(QString("%1: approach %2, closing %3")
                                 .arg(QString::fromStdString(live.name))
                                 .arg(Vec3Text(live.approach_in_object, 1, 3))
                                 .arg(Vec3Text(live.closing_in_object, 1, 3)));
  };
  grasp_handle_->on_release = [this](const Grasp& before, const Grasp& after) {
    if (selected_grasp_ < 0 || selected_grasp_ >= static_cast<int>(model_.grasps.size())) return;
    if (after.approach_in_object == before.approach_in_object &&
        after.closing_in_object == before.closing_in_object) {
      return;
    }
    QString error;
    Grasp turned = after;
    turned.quality = -1;  // The score was for the axes before the drag.
    if (!ReplaceGraspEdit(selected_grasp_, turned, &error)) {
      Log("orient: " + error);
      SetGraspsInternal(model_.grasps);
    }
  };

  tabs_ = new QTabWidget(this);
  tabs_->addTab(BuildCaptureTab(), "Capture");
  tabs_->addTab(BuildBuildTab(), "Build");
  tabs_->addTab(BuildGraspTab(), "Grasps");
  tabs_->addTab(BuildVerifyTab(), "Verify");

  // The 3D view with the quality panel under it.
  auto* view_pane = new QWidget(this);
  auto* view_layout = new QVBoxLayout(view_pane);
  view_layout->setContentsMargins(0, 0, 0, 0);
  view_layout->setSpacing(0);
  view_layout->addWidget(view_, 1);
  quality_panel_ = new QLabel(view_pane);
  quality_panel_->setTextFormat(Qt::RichText);
  quality_panel_->setWordWrap(true);
  quality_panel_->setTextInteractionFlags(Qt::TextSelectableByMouse);
  quality_panel_->setStyleSheet("QLabel { background: #1b1c21; color: #dcdcdc; padding: 5px; }");
  quality_panel_->hide();
  view_layout->addWidget(quality_panel_);

  auto* splitter = new QSplitter(this);
  splitter->addWidget(view_pane);
  splitter->addWidget(tabs_);
  splitter->setStretchFactor(0, 3);
  splitter->setStretchFactor(1, 2);
  splitter->setSizes({880, 620});
  setCentralWidget(splitter);
  BuildMenus();
  statusBar()->showMessage("Open a capture folder (File > Open capture, or drop it here)");
  connect(undo_, &QUndoStack::cleanChanged, this, [this](bool) { UpdateTitle(); });
  connect(undo_, &QUndoStack::indexChanged, this, [this](int) { ++edits_; });
  if (settings_.ask_restore_autosave) {
    QMetaObject::invokeMethod(
        this, [this] { OfferAutosave(); }, Qt::QueuedConnection);
  }
}

StudioWindow::~StudioWindow() {
  // The undo stack is a child QObject, destroyed by ~QWidget after this window's members: its
  // cleanChanged on destruction must not reach UpdateTitle then.
  disconnect(undo_, nullptr, this, nullptr);
  if (build_worker_ && build_worker_->thread) {
    if (build_progress_) build_progress_->RequestCancel();
    build_worker_->thread->wait();
  }
  if (verify_worker_ && verify_worker_->thread) verify_worker_->thread->wait();
  if (box_widget_) box_widget_->Delete();
}

void StudioWindow::BuildMenus() {
  QMenu* file = menuBar()->addMenu("&File");
  QAction* open_capture = file->addAction(
      "Open &capture...", this,
      [this] {
        const QString dir = ChooseFile("folder", "Open capture folder", ProposedDir(), QString());
        QString error;
        if (!dir.isEmpty() && !OpenCapture(dir, &error)) Fail("Cannot open the capture", error);
      },
      QKeySequence("Ctrl+Shift+O"));
  open_capture->setObjectName("open_capture");
  QAction* open_model = file->addAction(
      "Open &model...", this,
      [this] {
        const QString path =
            ChooseFile("open", "Open model", ProposedDir(), "aerograsp models (*.agm)");
        QString error;
        if (!path.isEmpty() && !OpenModel(path, &error) && !error.isEmpty())
          Fail("Cannot open the model", error);
      },
      QKeySequence::Open);
  open_model->setObjectName("open_model");
  recent_menu_ = file->addMenu("Open &recent");
  RefreshRecentMenu();
  file->addSeparator();
  QAction* save = file->addAction(
      "&Save", this,
      [this] {
        if (!has_model_) return SayNoModel("save");
        QString error;
        if (!SaveCurrent(&error) && !error.isEmpty()) Fail("Cannot save the model", error);
      },
      QKeySequence::Save);
  save->setObjectName("save");
  QAction* save_as = file->addAction(
      "Save &as...", this,
      [this] {
        if (!has_model_) return SayNoModel("save");
        const QString path = ChooseSavePath("Save model as", "agm", "aerograsp models (*.agm)");
        QString error;
        if (!path.isEmpty() && !SaveModel(path, &error)) Fail("Cannot save the model", error);
      },
      QKeySequence::SaveAs);
  save_as->setObjectName("save_as");
  QMenu* exports = file->addMenu("&Export");
  for (const char* kind : {"ply", "json", "colmap"}) {
    QAction* action = exports->addAction(QString(kind).toUpper(), this, [this, kind] {
      const QString k(kind);
      if (!has_model_) return SayNoModel("export");
      const QString path =
          k == "colmap"
              ? ChooseFile("folder", "COLMAP folder", ProposedDir(), QString())
              : ChooseSavePath("Export " + k.toUpper(), k, k.toUpper() + " (*." + k + ")");
      QString error;
      if (!path.isEmpty() && !ExportModel(k, path, &error)) Fail("Export failed", error);
    });
    action->setObjectName(QString("export_") + kind);
  }
  file->addSeparator();
  file->addAction("&Quit", this, &QWidget::close, QKeySequence::Quit)->setObjectName("quit");

  QMenu* edit = menuBar()->addMenu("&Edit");
  QAction* undo = undo_->createUndoAction(this, "&Undo");
  undo->setShortcut(QKeySequence::Undo);
  QAction* redo = undo_->createRedoAction(this, "&Redo");
  redo->setShortcut(QKeySequence::Redo);
  edit->addAction(undo);
  edit->addAction(redo);

  QMenu* build = menuBar()->addMenu("&Build");
  QAction* build_action = build->addAction(
      "&Build the model", this,
      [this] {
        QString error;
        if (!StartBuild(&error) && !error.isEmpty()) Fail("Cannot build", error);
      },
      QKeySequence("Ctrl+B"));
  build_action->setObjectName("build");
  build->addAction("&Cancel the build", this, [this] { CancelBuild(); })
      ->setObjectName("cancel_build");

  QMenu* help = menuBar()->addMenu("&Help");
  help->addAction(
          "&Workflow", this,
          [this] {
            ShowHelp(
                "Workflow",
                "<ol>"
                "<li><b>Open a capture</b> (File &gt; Open capture, or drop its folder): the "
                "Capture tab shows the frames, the rectified pair and the calibration.</li>"
                "<li><b>Build</b> the model (Build tab, Ctrl+B): one bar per stage, Cancel "
                "stops it; the quality report appears under the 3D view.</li>"
                "<li><b>Check the model</b> in the 3D view: colouring, cameras, support plane, "
                "coverage sphere; crop stray points with Crop box and Apply crop.</li>"
                "<li><b>Add grasps</b> (Grasps tab): Place grasp and click a point, or Suggest "
                "grasps and Accept; orient the selected one with its handle.</li>"
                "<li><b>Verify</b> on a test capture (Verify tab): detection rate, pose plot, "
                "timing.</li>"
                "<li><b>Save</b> the model (Ctrl+S) and export it for the drone.</li>"
                "</ol>");
          })
      ->setObjectName("help_workflow");
  help->addAction(
          "&Keyboard shortcuts", this,
          [this] {
            ShowHelp(
                "Keyboard shortcuts",
                "<table>"
                "<tr><td>Ctrl+O</td><td>open a model</td></tr>"
                "<tr><td>Ctrl+Shift+O</td><td>open a capture</td></tr>"
                "<tr><td>Ctrl+S</td><td>save the model</td></tr>"
                "<tr><td>Ctrl+Shift+S</td><td>save the model as</td></tr>"
                "<tr><td>Ctrl+B</td><td>build the model</td></tr>"
                "<tr><td>Ctrl+Z / Ctrl+Shift+Z</td><td>undo / redo a grasp or crop edit</td></tr>"
                "<tr><td>Ctrl+Q</td><td>quit</td></tr>"
                "<tr><td>mouse</td><td>left drag orbits, right drag or wheel zooms, middle drag "
                "pans</td></tr>"
                "</table>");
          })
      ->setObjectName("help_shortcuts");
  help->addSeparator();
  help->addAction(
          "&About aerograsp studio", this,
          [this] {
            QMessageBox::about(
                this, "About aerograsp studio",
                QString(
                    "<b>aerograsp studio %1</b><p>Builds metric 3D feature models of objects from "
                    "stereo captures, places grasps on them and checks them with the online "
                    "detector. The models (.agm) go to the drone.</p>")
                    .arg(AEROGRASP_VERSION));
          })
      ->setObjectName("help_about");

  QToolBar* bar = addToolBar("View");
  bar->addAction("Reset view", this,
                 [this] {
                   scene_->ResetView();
                   RenderView();
                 })
      ->setToolTip("Look at the whole model again from the front, above");
  auto* coloring = new QComboBox(bar);
  coloring->addItems({"image colour", "observation count"});
  coloring->setToolTip("Colour the model points by their image colour or by observation count");
  connect(coloring, QOverload<int>::of(&QComboBox::currentIndexChanged), this, [this](int i) {
    scene_->SetColoring(i == 0 ? PointColoring::kImage : PointColoring::kObservations);
    RenderView();
  });
  bar->addWidget(coloring);
  auto* size = new QDoubleSpinBox(bar);
  size->setRange(1, 20);
  size->setValue(scene_->point_size());
  size->setPrefix("point ");
  size->setSuffix(" px");
  size->setToolTip("Size of the drawn model points, pixels");
  connect(size, QOverload<double>::of(&QDoubleSpinBox::valueChanged), this, [this](double v) {
    scene_->SetPointSize(v);
    RenderView();
  });
  bar->addWidget(size);
  cameras_action_ = bar->addAction("Cameras");
  cameras_action_->setCheckable(true);
  cameras_action_->setChecked(true);
  cameras_action_->setToolTip("Draw the frustums of the cameras the model was built from");
  connect(cameras_action_, &QAction::toggled, this, [this](bool on) {
    scene_->SetShowCameras(on);
    RenderView();
  });
  plane_action_ = bar->addAction("Support plane");
  plane_action_->setCheckable(true);
  plane_action_->setChecked(true);
  plane_action_->setToolTip("Draw the support plane the object stands on (z = 0)");
  connect(plane_action_, &QAction::toggled, this, [this](bool on) {
    scene_->SetShowPlane(on);
    RenderView();
  });
  coverage_action_ = bar->addAction("Coverage sphere");
  coverage_action_->setCheckable(true);
  coverage_action_->setChecked(scene_->coverage_switched_on());
  coverage_action_->setToolTip(
      "The quality report's sphere of viewing directions around the model: 12 x 6 cells of 30 "
      "deg, coloured by the model points seen from each; grey cells hold no view, white dots are "
      "the views");
  connect(coverage_action_, &QAction::toggled, this, [this](bool on) {
    scene_->SetShowCoverage(on);
    if (on && has_model_ && !scene_->has_coverage())
      statusBar()->showMessage("this model has no quality report: no coverage sphere", 6000);
    UpdateQualityPanel();
    RenderView();
  });
  bar->addSeparator();
  place_action_ = bar->addAction("Place grasp");
  place_action_->setCheckable(true);
  place_action_->setToolTip("Click a model point to place a grasp there (from above)");
  connect(place_action_, &QAction::toggled, this, [this](bool on) { SetPlaceGraspMode(on); });
  crop_action_ = bar->addAction("Crop box");
  crop_action_->setCheckable(true);
  crop_action_->setToolTip("Show a box to drag; Apply crop keeps the points inside");
  connect(crop_action_, &QAction::toggled, this, [this](bool on) { ToggleCropBox(on); });
  apply_crop_action_ = bar->addAction("Apply crop", this, [this] { ApplyCropBox(); });
  apply_crop_action_->setToolTip("Keep only the model points inside the crop box (one undo step)");
  apply_crop_action_->setEnabled(false);  // Until the crop box is shown.
  orient_action_ = bar->addAction("Orient handle");
  orient_action_->setCheckable(true);
  orient_action_->setChecked(true);
  orient_action_->setToolTip(
      "Handles on the selected grasp: drag the blue sphere to aim the approach axis, the red one "
      "to turn the closing axis");
  connect(orient_action_, &QAction::toggled, this, [this](bool) {
    UpdateGraspHandle();
    RenderView();
  });
}

QWidget* StudioWindow::BuildCaptureTab() {
  auto* page = new QWidget(this);
  auto* layout = new QVBoxLayout(page);
  thumbnails_ = new QListWidget(page);
  thumbnails_->setViewMode(QListView::IconMode);
  thumbnails_->setFlow(QListView::LeftToRight);
  thumbnails_->setWrapping(false);
  thumbnails_->setIconSize(QSize(120, 68));
  thumbnails_->setFixedHeight(110);
  connect(thumbnails_, &QListWidget::currentRowChanged, this,
          [this](int row) { ShowFramePair(row); });
  layout->addWidget(thumbnails_);
  pair_view_ = new QLabel(page);
  pair_view_->setMinimumHeight(200);
  pair_view_->setAlignment(Qt::AlignCenter);
  pair_view_->setStyleSheet("background: #202024; color: #ddd");
  pair_view_->setText("No capture");
  pair_view_->setWordWrap(true);
  layout->addWidget(pair_view_, 2);
  pair_caption_ = new QLabel(page);
  pair_caption_->setWordWrap(true);
  layout->addWidget(pair_caption_);
  calibration_text_ = new QPlainTextEdit(page);
  calibration_text_->setReadOnly(true);
  calibration_text_->setFont(QFont("monospace", 8));
  layout->addWidget(calibration_text_, 1);
  return page;
}

QWidget* StudioWindow::BuildBuildTab() {
  auto* page = new QWidget(this);
  auto* layout = new QVBoxLayout(page);
  // The buttons on top and the stage bars in a fixed-height scroll area: nothing moves while a
  // build adds its stages.
  auto* buttons = new QHBoxLayout;
  build_button_ = new QPushButton("Build", page);
  build_button_->setToolTip("Build the model of the open capture with these options (Ctrl+B)");
  cancel_button_ = new QPushButton("Cancel", page);
  cancel_button_->setToolTip("Stop the running build; the open model stays");
  cancel_button_->setEnabled(false);
  auto* load = new QPushButton("Load options...", page);
  auto* save = new QPushButton("Save options...", page);
  buttons->addWidget(build_button_);
  buttons->addWidget(cancel_button_);
  buttons->addStretch(1);
  buttons->addWidget(load);
  buttons->addWidget(save);
  layout->addLayout(buttons);
  auto* scroll = new QScrollArea(page);
  build_form_ = new OptionsForm(build_registry_.get(), scroll);
  scroll->setWidget(build_form_);
  scroll->setWidgetResizable(true);
  layout->addWidget(scroll, 3);
  connect(build_button_, &QPushButton::clicked, this, [this] {
    QString error;
    if (!StartBuild(&error) && !error.isEmpty()) Fail("Cannot build", error);
  });
  connect(cancel_button_, &QPushButton::clicked, this, [this] { CancelBuild(); });
  connect(load, &QPushButton::clicked, this, [this] {
    const QString path = ChooseFile("open", "Load options", ProposedDir(), "options (*.json)");
    std::string error;
    if (!path.isEmpty() && !build_form_->LoadFile(path.toStdString(), &error)) {
      Fail("Cannot load the options", QString::fromStdString(error));
    }
  });
  connect(save, &QPushButton::clicked, this, [this] {
    const QString path = ChooseSavePath("Save options", "json", "options (*.json)");
    std::string error;
    if (!path.isEmpty() && !build_form_->SaveFile(path.toStdString(), &error)) {
      Fail("Cannot save the options", QString::fromStdString(error));
    }
  });
  auto* stages_scroll = new QScrollArea(page);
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
  log_ = new QPlainTextEdit(page);
  log_->setReadOnly(true);
  log_->setFont(QFont("monospace", 8));
  layout->addWidget(log_, 1);
  return page;
}

QWidget* StudioWindow::BuildGraspTab() {
  auto* page = new QWidget(this);
  auto* layout = new QVBoxLayout(page);
  layout->addWidget(new QLabel("Grasps (double-click a cell to edit; mm for positions)", page));
  grasp_table_ = new QTableWidget(0, kNumColumns, page);
  grasp_table_->setHorizontalHeaderLabels(
      {"name", "position mm", "approach", "closing", "opening mm", "quality"});
  grasp_table_->horizontalHeader()->setSectionResizeMode(QHeaderView::Stretch);
  grasp_table_->setSelectionBehavior(QAbstractItemView::SelectRows);
  connect(grasp_table_, &QTableWidget::cellChanged, this,
          [this](int r, int c) { OnGraspCellChanged(r, c); });
  connect(grasp_table_, &QTableWidget::currentCellChanged, this, [this](int row, int, int, int) {
    if (filling_table_ || row == selected_grasp_) return;
    selected_grasp_ = row;
    scene_->SetGrasps(model_.grasps, selected_grasp_, suggest_options_.gripper);
    UpdateGraspHandle();
    RenderView();
  });
  layout->addWidget(grasp_table_, 2);
  auto* edit_row = new QHBoxLayout;
  auto* remove = new QPushButton("Delete", page);
  connect(remove, &QPushButton::clicked, this, [this] { RemoveGraspEdit(selected_grasp_); });
  auto* from_above = new QPushButton("Approach from above", page);
  auto* rotate = new QPushButton("Turn closing axis 15 deg", page);
  auto* tilt = new QPushButton("Tilt approach 15 deg", page);
  auto orient = [this](int mode) {
    if (selected_grasp_ < 0 || selected_grasp_ >= static_cast<int>(model_.grasps.size())) return;
    Grasp g = model_.grasps[selected_grasp_];
    Eigen::Vector3d a = g.approach_in_object, c = g.closing_in_object;
    const double step = 15.0 * M_PI / 180.0;
    if (mode == 0) {
      a = Eigen::Vector3d(0, 0, -1);
      c = c - c.dot(a) * a;
      if (c.norm() < 1e-6) c = Eigen::Vector3d::UnitX();
    } else if (mode == 1) {
      c = Eigen::AngleAxisd(step, a) * c;
    } else {
      a = Eigen::AngleAxisd(step, c) * a;
    }
    QString error;
    try {
      Grasp n = MakeGrasp(g.name, g.position_in_object, a, c.normalized(), g.opening_width_m,
                          g.approach_distance_m);
      n.quality = -1;  // A suggestion's score held for its own axes only: not scored now.
      if (!ReplaceGraspEdit(selected_grasp_, n, &error)) Fail("Grasp edit", error);
    } catch (const std::exception& e) {
      Fail("Grasp edit", e.what());
    }
  };
  connect(from_above, &QPushButton::clicked, this, [orient] { orient(0); });
  connect(rotate, &QPushButton::clicked, this, [orient] { orient(1); });
  connect(tilt, &QPushButton::clicked, this, [orient] { orient(2); });
  edit_row->addWidget(remove);
  edit_row->addWidget(from_above);
  edit_row->addWidget(rotate);
  edit_row->addWidget(tilt);
  layout->addLayout(edit_row);
  auto* form = new QFormLayout;
  new_grasp_width_ = new QDoubleSpinBox(page);
  new_grasp_width_->setRange(5, 500);
  new_grasp_width_->setValue(80);
  new_grasp_width_->setSuffix(" mm");
  new_grasp_width_->setToolTip("Gripper opening of grasps placed by clicking");
  form->addRow("opening of placed grasps", new_grasp_width_);
  gripper_width_ = new QDoubleSpinBox(page);
  gripper_width_->setRange(5, 1000);
  gripper_width_->setValue(1000 * suggest_options_.gripper.max_opening_m);
  gripper_width_->setSuffix(" mm");
  gripper_width_->setToolTip("gripper.max_opening_m: largest opening of the gripper");
  form->addRow("gripper max opening", gripper_width_);
  new_grasp_width_->setMaximum(gripper_width_->value());
  connect(gripper_width_, QOverload<double>::of(&QDoubleSpinBox::valueChanged), this,
          [this](double mm) { new_grasp_width_->setMaximum(mm); });
  friction_ = new QDoubleSpinBox(page);
  friction_->setRange(0.01, 5);
  friction_->setSingleStep(0.05);
  friction_->setValue(suggest_options_.friction);
  friction_->setToolTip("grasp.friction: friction coefficient mu between fingers and object");
  form->addRow("friction", friction_);
  layout->addLayout(form);
  auto* suggest = new QPushButton("Suggest grasps", page);
  connect(suggest, &QPushButton::clicked, this, [this] {
    QString error;
    if (!SuggestGraspsNow(&error)) Fail("No suggestions", error);
  });
  layout->addWidget(suggest);
  suggestion_table_ = new QTableWidget(0, 5, page);
  suggestion_table_->setHorizontalHeaderLabels(
      {"score", "width mm", "cone deg", "position mm", ""});
  suggestion_table_->horizontalHeader()->setSectionResizeMode(QHeaderView::Stretch);
  suggestion_table_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  connect(suggestion_table_, &QTableWidget::currentCellChanged, this,
          [this](int row, int, int, int) {
            std::vector<Grasp> grasps;
            for (const auto& s : suggestions_) grasps.push_back(s.grasp);
            scene_->SetSuggestions(grasps, row, suggest_options_.gripper);
            RenderView();
          });
  layout->addWidget(suggestion_table_, 1);
  return page;
}

QWidget* StudioWindow::BuildVerifyTab() {
  auto* page = new QWidget(this);
  auto* layout = new QVBoxLayout(page);
  auto* open = new QPushButton("Run the detector on a test capture...", page);
  connect(open, &QPushButton::clicked, this, [this] {
    if (!has_model_) return SayNoModel("verify");
    const QString dir = ChooseFile("folder", "Test capture", ProposedDir(), QString());
    QString error;
    if (!dir.isEmpty() && !StartVerify(dir, &error)) Fail("Cannot verify", error);
  });
  layout->addWidget(open);
  auto* scroll = new QScrollArea(page);
  verify_form_ = new OptionsForm(verify_registry_.get(), scroll);
  scroll->setWidget(verify_form_);
  scroll->setWidgetResizable(true);
  scroll->setToolTip("The options of `aerograsp detect`, used by the next run");
  layout->addWidget(scroll, 2);
  verify_stats_ = new QLabel("No test capture", page);
  layout->addWidget(verify_stats_);
  auto* row = new QHBoxLayout;
  verify_list_ = new QListWidget(page);
  verify_list_->setMaximumWidth(260);
  verify_list_->setFont(QFont("monospace", 8));
  connect(verify_list_, &QListWidget::currentRowChanged, this,
          [this](int r) { ShowVerifyFrame(r); });
  row->addWidget(verify_list_);
  verify_view_ = new QLabel(page);
  verify_view_->setAlignment(Qt::AlignCenter);
  verify_view_->setMinimumSize(320, 180);
  verify_view_->setStyleSheet("background: #202024");
  row->addWidget(verify_view_, 1);
  layout->addLayout(row, 2);
  pose_plot_ = new PosePlot(page);
  layout->addWidget(pose_plot_, 1);
  return page;
}

void StudioWindow::Log(const QString& text) {
  if (log_) log_->appendPlainText(text);
  statusBar()->showMessage(text.section('\n', 0, 0), 8000);
}

void StudioWindow::Fail(const QString& title, const QString& message) {
  Log(title + ": " + message);
  if (settings_.show_dialogs) QMessageBox::warning(this, title, message);
}

void StudioWindow::RenderView() {
  if (render_window_) render_window_->Render();
  view_->update();
}

bool StudioWindow::OpenPath(const QString& path, QString* error) {
  if (path.endsWith(".agm", Qt::CaseInsensitive)) return OpenModel(path, error);
  return OpenCapture(path, error);
}

bool StudioWindow::OpenCapture(const QString& path, QString* error) {
  if (building()) {
    *error = "a build is running";
    return false;
  }
  std::unique_ptr<Capture> capture;
  try {
    capture = Capture::Open(path.toStdString());
  } catch (const std::exception& e) {
    *error = e.what();
    pair_view_->setText("Cannot open " + path + ":\n" + *error);
    calibration_text_->setPlainText(*error);
    thumbnails_->clear();
    Log("capture: " + *error);
    return false;
  }
  capture_ = std::move(capture);
  frame_names_.clear();
  for (size_t i = 0; i < capture_->size(); ++i) frame_names_.push_back(capture_->frame_name(i));

  const StereoCalibration& c = capture_->calibration();
  const RectifiedStereo rect = RectifiedStereo::Compute(c);
  std::ostringstream s;
  s << std::fixed << std::setprecision(3);
  s << "capture      " << capture_->path() << "\nformat       " << capture_->format()
    << "\ncalibration  " << c.source << "\nframes       " << capture_->size() << "\nimage size   "
    << c.left.width << " x " << c.left.height << "\nleft         fx " << c.left.fx << "  fy "
    << c.left.fy << "  cx " << c.left.cx << "  cy " << c.left.cy << "\nright        fx "
    << c.right.fx << "  fy " << c.right.fy << "  cx " << c.right.cx << "  cy " << c.right.cy
    << "\nbaseline     " << std::setprecision(2) << 1000 * c.BaselineM() << " mm\nrectified    f "
    << std::setprecision(3) << rect.f << "  cx " << rect.cx << "  cy " << rect.cy << "\n";
  for (const std::string& w : capture_->warnings()) s << "warning: " << w << "\n";
  calibration_text_->setPlainText(QString::fromStdString(s.str()));

  thumbnails_->blockSignals(true);
  thumbnails_->clear();
  const size_t step = std::max<size_t>(1, capture_->size() / 48);
  for (size_t i = 0; i < capture_->size(); i += step) {
    QImage thumb;
    try {
      const StereoFrame frame = capture_->Read(i);
      cv::Mat small;
      cv::resize(frame.left, small,
                 cv::Size(120, std::max(1, 120 * frame.left.rows / frame.left.cols)));
      thumb = ToQImage(small);
    } catch (const std::exception& e) {
      Log(QString("frame %1: %2").arg(i).arg(e.what()));
    }
    auto* item = new QListWidgetItem(QIcon(QPixmap::fromImage(thumb)),
                                     QString::fromStdString(capture_->frame_name(i)));
    item->setData(Qt::UserRole, static_cast<int>(i));
    thumbnails_->addItem(item);
  }
  thumbnails_->blockSignals(false);
  if (thumbnails_->count() > 0) thumbnails_->setCurrentRow(0);
  AddRecent(path);
  Log(QString("opened capture %1 (%2 frames, %3)")
          .arg(path)
          .arg(capture_->size())
          .arg(QString::fromStdString(capture_->format())));
  UpdateTitle();
  return true;
}

void StudioWindow::ShowFramePair(int row) {
  if (!capture_ || row < 0 || row >= thumbnails_->count()) return;
  const int index = thumbnails_->item(row)->data(Qt::UserRole).toInt();
  try {
    const StereoFrame frame = capture_->Read(static_cast<size_t>(index));
    const RectifiedStereo rect = RectifiedStereo::Compute(capture_->calibration());
    cv::Mat left_rect, right_rect;
    rect.Rectify(frame.left, frame.right, &left_rect, &right_rect);
    std::string error;
    build_form_->Apply(&error);  // The pair shows the features the build would use.
    const FeatureExtractor extractor(build_options_.features);
    const StereoFeatures features = ComputeStereoFeatures(Gray(left_rect), Gray(right_rect), rect,
                                                          extractor, build_options_.stereo);
    cv::Mat l = left_rect, r = right_rect, pair;
    if (l.channels() == 1) cv::cvtColor(left_rect, l, cv::COLOR_GRAY2BGR);
    if (r.channels() == 1) cv::cvtColor(right_rect, r, cv::COLOR_GRAY2BGR);
    cv::hconcat(l, r, pair);
    for (int y = 40; y < pair.rows; y += 80) {
      cv::line(pair, {0, y}, {pair.cols, y}, cv::Scalar(90, 90, 90), 1);
    }
    for (const cv::KeyPoint& k : features.left_keypoints) {
      cv::circle(pair, k.pt, 2, cv::Scalar(200, 200, 200), 1, cv::LINE_AA);
    }
    for (size_t i = 0; i < features.size_pairs(); ++i) {
      const cv::Point2f r =
          features.right_px[i] + cv::Point2f(static_cast<float>(left_rect.cols), 0);
      cv::circle(pair, features.left_px[i], 4, cv::Scalar(60, 220, 60), 2, cv::LINE_AA);
      cv::circle(pair, r, 4, cv::Scalar(60, 220, 60), 2, cv::LINE_AA);
    }
    const QImage image = ToQImage(pair);
    pair_view_->setPixmap(
        QPixmap::fromImage(image).scaled(pair_view_->width(), std::max(200, pair_view_->height()),
                                         Qt::KeepAspectRatio, Qt::SmoothTransformation));
    pair_caption_->setText(QString("%1: rectified pair, %2 stable stereo features (green) of %3 "
                                   "left keypoints (%4)")
                               .arg(QString::fromStdString(frame.name))
                               .arg(features.size_pairs())
                               .arg(features.num_left)
                               .arg(QString::fromStdString(build_options_.features.type)));
  } catch (const std::exception& e) {
    pair_view_->setText(QString("frame %1: %2").arg(index).arg(e.what()));
  }
}

bool StudioWindow::OpenModel(const QString& path, QString* error) {
  try {
    Model model = ReadModel(path.toStdString());
    if (!MaybeSaveChanges()) {
      error->clear();
      return false;
    }
    undo_->clear();
    suggestions_.clear();
    RefreshSuggestionTable();
    SetModelInternal(model, true);
    model_path_ = path;
    dirty_ = false;
    AddRecent(path);
    if (!capture_ && !building()) tabs_->setCurrentIndex(2);  // Nothing to show in Capture.
    Log(QString("opened model %1 (%2 points, %3 grasps)")
            .arg(path)
            .arg(model_.num_points())
            .arg(model_.grasps.size()));
    UpdateTitle();
    return true;
  } catch (const std::exception& e) {
    *error = e.what();
    Log("model: " + *error);
    return false;
  }
}

void StudioWindow::SetModelInternal(const Model& model, bool reset_view) {
  model_ = model;
  has_model_ = true;
  scene_->SetModel(model_);
  // The toolbar switches say what is drawn: a new model follows them.
  scene_->SetShowCameras(cameras_action_->isChecked());
  scene_->SetShowPlane(plane_action_->isChecked());
  if (selected_grasp_ >= static_cast<int>(model_.grasps.size())) selected_grasp_ = -1;
  scene_->SetGrasps(model_.grasps, selected_grasp_, suggest_options_.gripper);
  if (reset_view) scene_->ResetView();
  RefreshGraspTable();
  UpdateGraspHandle();
  UpdateQualityPanel();
  RenderView();
}

void StudioWindow::SetShowCoverage(bool on) {
  if (coverage_action_->isChecked() != on) {
    coverage_action_->setChecked(on);  // Its toggled handler updates the scene.
  } else {
    scene_->SetShowCoverage(on);
  }
}

void StudioWindow::UpdateQualityPanel() {
  if (!has_model_) {
    quality_panel_->hide();
    return;
  }
  quality_panel_->show();
  if (!model_.statistics.is_object() || !model_.statistics.contains("quality")) {
    quality_panel_->setText(
        "<i>No quality report in this model (it was written before builds stored one): no "
        "coverage sphere to show. Rebuild it to get one.</i>");
    return;
  }
  const BuildQuality q = BuildQuality::FromJson(model_.statistics["quality"]);
  QString html = "<b>Quality report</b>";
  if (q.partial) {
    html +=
        " &nbsp;<span style='color:#ffab40'><b>PARTIAL</b> model: saved although a check "
        "failed (quality.allow_partial)</span>";
  }
  if (scene_->coverage_visible()) {
    html +=
        " &nbsp;<span style='color:#9aa0aa'>sphere: 30 deg cells of viewing directions "
        "coloured by the points seen from them; grey: no view; dots: the views</span>";
  }
  html += "<br><span style='font-family:monospace; white-space:pre-wrap'>";
  const QStringList lines = QString::fromStdString(q.Summary("", 10)).split('\n');
  for (int i = 0; i < lines.size(); ++i) {
    const QString line = lines[i].toHtmlEscaped();
    if (i + 1 < lines.size()) {
      html += line + "<br>";
    } else {  // The verdict: ok, PARTIAL or refused with the problems.
      const char* color = q.problems.empty() ? "#7ed67e" : q.partial ? "#ffab40" : "#ff6b6b";
      html += QString("<span style='color:%1'>%2</span>").arg(color, line);
    }
  }
  html += "</span>";
  quality_panel_->setText(html);
}

void StudioWindow::SetGraspsInternal(const std::vector<Grasp>& grasps) {
  model_.grasps = grasps;
  dirty_ = true;
  if (selected_grasp_ >= static_cast<int>(grasps.size())) {
    selected_grasp_ = static_cast<int>(grasps.size()) - 1;
  }
  scene_->SetGrasps(model_.grasps, selected_grasp_, suggest_options_.gripper);
  RefreshGraspTable();
  UpdateGraspHandle();
  RenderView();
  WriteAutosave();
  UpdateTitle();
}

bool StudioWindow::StartBuild(QString* error) {
  if (!capture_) {
    *error = "open a capture first";
    return false;
  }
  if (building()) {
    *error = "a build is running already";
    return false;
  }
  std::string message;
  if (!build_form_->Apply(&message) || !build_options_.Check(&message)) {
    *error = QString::fromStdString(message);
    return false;
  }
  if (!MaybeSaveChanges()) {
    error->clear();
    return false;
  }
  edits_at_build_start_ = edits_;
  while (stage_layout_->count() > 1) {  // The stage rows of the last build; the stretch stays.
    QLayoutItem* item = stage_layout_->takeAt(0);
    delete item->widget();
    delete item;
  }
  // One progress object per build, deleted when the build ends (OnBuildDone): its connections
  // end with it and never reach the stage bars of a later build.
  build_progress_ = new QtProgress(this);
  stage_bar_ = nullptr;
  connect(build_progress_, &QtProgress::stageBegun, this,
          [this](const QString& stage, qulonglong total) {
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
            Log("[" + stage + "]");
          });
  connect(build_progress_, &QtProgress::advanced, this, [this](qulonglong done) {
    if (stage_bar_) stage_bar_->setValue(static_cast<int>(done));
  });
  connect(build_progress_, &QtProgress::message, this, [this](const QString& m) { Log(m); });

  build_worker_ = std::make_unique<Worker>();
  Worker* worker = build_worker_.get();
  const Capture* capture = capture_.get();
  const BuildOptions options = build_options_;
  QtProgress* progress = build_progress_;
  worker->thread = QThread::create([worker, capture, options, progress] {
    try {
      worker->result = std::make_unique<BuildResult>(BuildModel(*capture, options, progress));
    } catch (const CancelledError&) {
      worker->cancelled = true;
    } catch (const std::exception& e) {
      worker->error = e.what();
    }
  });
  connect(worker->thread, &QThread::finished, this, [this] { OnBuildDone(); });
  build_button_->setEnabled(false);
  cancel_button_->setEnabled(true);
  Log("building " + QString::fromStdString(capture_->path()) + " ...");
  worker->thread->start();
  return true;
}

void StudioWindow::CancelBuild() {
  if (build_progress_ && building()) {
    build_progress_->RequestCancel();
    Log("cancelling ...");
  }
}

QProgressBar* StudioWindow::stage_bar() const { return stage_bar_.data(); }

bool StudioWindow::building() const { return build_worker_ && build_worker_->thread; }

void StudioWindow::OnBuildDone() {
  std::unique_ptr<Worker> worker = std::move(build_worker_);
  worker->thread->wait();
  worker->thread->deleteLater();
  // The worker has ended and its progress signals were delivered before QThread::finished (same
  // queue): the build's progress object goes, and its connections with it.
  delete build_progress_;
  build_progress_ = nullptr;
  if (stage_bar_ && stage_bar_->maximum() == 0) {  // A stage without a count: mark it done.
    stage_bar_->setRange(0, 1);
    stage_bar_->setValue(1);
  }
  build_button_->setEnabled(true);
  cancel_button_->setEnabled(false);
  bool ok = false;
  if (worker->cancelled) {
    last_build_message_ = "build cancelled";
    if (stage_bar_) {  // Not a bar left at its last percent.
      if (stage_bar_->value() < stage_bar_->minimum()) stage_bar_->setValue(stage_bar_->minimum());
      stage_bar_->setFormat("cancelled");
    }
  } else if (!worker->error.empty()) {
    last_build_message_ = "build failed: " + QString::fromStdString(worker->error);
    if (stage_bar_) {
      if (stage_bar_->value() < stage_bar_->minimum()) stage_bar_->setValue(stage_bar_->minimum());
      stage_bar_->setFormat("failed");
    }
  } else if (edits_ != edits_at_build_start_ && !MaybeSaveChanges()) {
    // Edited while the build ran and the question was cancelled: those edits win.
    last_build_message_ = "built model not loaded: the model edited during the build stays open";
  } else {
    ok = true;
    undo_->clear();
    suggestions_.clear();
    RefreshSuggestionTable();
    SetModelInternal(worker->result->model, true);
    model_path_.clear();
    dirty_ = true;
    last_build_message_ =
        QString("built %1 points, %2 views").arg(model_.num_points()).arg(model_.views.size());
    Log(QString::fromStdString(FormatBuildSummary(worker->result->summary.ToJson())).trimmed());
    WriteAutosave();
  }
  Log(last_build_message_);
  if (!ok && !worker->cancelled && settings_.show_dialogs) {
    QMessageBox::warning(this, "Build", last_build_message_);
  }
  UpdateTitle();
  emit buildFinished(ok, last_build_message_);
}

bool StudioWindow::WaitForBuild(int timeout_ms) {
  QElapsedTimer timer;
  timer.start();
  while (building()) {
    if (timer.elapsed() > timeout_ms) return false;
    QApplication::processEvents(QEventLoop::AllEvents, 50);
    QThread::msleep(5);
  }
  return true;
}

void StudioWindow::SetPlaceGraspMode(bool on) {
  if (place_action_ && place_action_->isChecked() != on) place_action_->setChecked(on);
  statusBar()->showMessage(on ? "Click a model point to place a grasp" : "", 5000);
}

bool StudioWindow::eventFilter(QObject* watched, QEvent* event) {
  if (watched == view_ && place_action_ && place_action_->isChecked()) {
    if (event->type() == QEvent::MouseButtonPress) {
      auto* m = static_cast<QMouseEvent*>(event);
      if (m->button() == Qt::LeftButton) {
        press_pos_ = m->pos();
        press_active_ = true;
      }
    } else if (event->type() == QEvent::MouseButtonRelease) {
      auto* m = static_cast<QMouseEvent*>(event);
      if (m->button() == Qt::LeftButton && press_active_ &&
          (m->pos() - press_pos_).manhattanLength() <= 4) {
        PlaceGraspAt(m->pos());
      }
      press_active_ = false;
    }
  }
  return QMainWindow::eventFilter(watched, event);
}

int StudioWindow::PlaceGraspAt(const QPoint& pos) {
  if (!has_model_) return -1;
  const double ratio = view_->devicePixelRatioF();
  const int* size = render_window_->GetSize();
  const double x = pos.x() * ratio;
  const double y = size[1] - 1 - pos.y() * ratio;
  const int point = scene_->PickPoint(x, y);
  if (point < 0) {
    statusBar()->showMessage("no model point under the cursor", 4000);
    return -1;
  }
  const Eigen::Vector3d p = model_.points_in_object[point].cast<double>();
  Grasp g;
  try {
    g = MakeGrasp(UniqueGraspName(model_, "grasp"), p, {0, 0, -1}, {1, 0, 0},
                  new_grasp_width_->value() / 1000.0);
  } catch (const std::exception& e) {
    Log(e.what());
    return -1;
  }
  QString error;
  if (!AddGraspEdit(g, &error)) {
    Log(error);
    return -1;
  }
  Log(QString("placed %1 at model point %2 (%3) mm")
          .arg(QString::fromStdString(g.name))
          .arg(point)
          .arg(Vec3Text(p, 1000, 1)));
  return static_cast<int>(model_.grasps.size()) - 1;
}

bool StudioWindow::AddGraspEdit(const Grasp& grasp, QString* error) {
  if (!CheckOpening(grasp, error)) return false;
  std::vector<Grasp> after = model_.grasps;
  Model check;
  check.grasps = model_.grasps;
  try {
    AddGrasp(&check, grasp);
  } catch (const std::exception& e) {
    *error = e.what();
    return false;
  }
  after.push_back(grasp);
  selected_grasp_ = static_cast<int>(after.size()) - 1;
  undo_->push(new GraspListCommand(this, model_.grasps, after,
                                   "add grasp " + QString::fromStdString(grasp.name)));
  return true;
}

bool StudioWindow::ReplaceGraspEdit(int index, const Grasp& grasp, QString* error) {
  if (index < 0 || index >= static_cast<int>(model_.grasps.size())) {
    *error = "no such grasp";
    return false;
  }
  try {
    grasp.Validate();
  } catch (const std::exception& e) {
    *error = e.what();
    return false;
  }
  // A grasp read from a file wider than the gripper can still be turned or renamed.
  if (grasp.opening_width_m != model_.grasps[index].opening_width_m &&
      !CheckOpening(grasp, error)) {
    return false;
  }
  for (size_t i = 0; i < model_.grasps.size(); ++i) {
    if (static_cast<int>(i) != index && model_.grasps[i].name == grasp.name) {
      *error = "another grasp is named '" + QString::fromStdString(grasp.name) + "'";
      return false;
    }
  }
  std::vector<Grasp> after = model_.grasps;
  after[index] = grasp;
  undo_->push(new GraspListCommand(this, model_.grasps, after,
                                   "edit grasp " + QString::fromStdString(grasp.name)));
  return true;
}

bool StudioWindow::RemoveGraspEdit(int index) {
  if (index < 0 || index >= static_cast<int>(model_.grasps.size())) return false;
  std::vector<Grasp> after = model_.grasps;
  const QString name = QString::fromStdString(after[index].name);
  after.erase(after.begin() + index);
  undo_->push(new GraspListCommand(this, model_.grasps, after, "delete grasp " + name));
  return true;
}

bool StudioWindow::CropEdit(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, QString* error) {
  if (!has_model_) {
    *error = "no model";
    return false;
  }
  Model after = model_;
  try {
    const size_t removed = CropModelToBox(&after, lo, hi);
    Log(QString("crop removed %1 of %2 points").arg(removed).arg(model_.num_points()));
  } catch (const std::exception& e) {
    *error = e.what();
    return false;
  }
  undo_->push(new ModelCommand(this, model_, after, "crop"));
  dirty_ = true;
  WriteAutosave();
  return true;
}

void StudioWindow::ToggleCropBox(bool on) {
  if (!box_widget_) {
    box_widget_ = vtkBoxWidget2::New();
    auto rep = vtkSmartPointer<vtkBoxRepresentation>::New();
    box_widget_->SetRepresentation(rep);
    box_widget_->SetInteractor(view_->interactor());
    box_widget_->RotationEnabledOff();
  }
  if (on && has_model_) {
    double bounds[6] = {model_.bbox_min_in_object.x(), model_.bbox_max_in_object.x(),
                        model_.bbox_min_in_object.y(), model_.bbox_max_in_object.y(),
                        model_.bbox_min_in_object.z(), model_.bbox_max_in_object.z()};
    auto* rep = static_cast<vtkBoxRepresentation*>(box_widget_->GetRepresentation());
    rep->SetPlaceFactor(1.05);
    rep->PlaceWidget(bounds);
  }
  box_widget_->SetEnabled(on && has_model_ ? 1 : 0);
  apply_crop_action_->setEnabled(on && has_model_);
  if (on && !has_model_) {
    crop_action_->setChecked(false);
    SayNoModel("crop");
  }
  RenderView();
}

void StudioWindow::ApplyCropBox() {
  QString error;
  if (!ApplyCrop(&error)) Fail("Crop", error);
}

void StudioWindow::ShowCropBox(bool on) { crop_action_->setChecked(on); }

bool StudioWindow::ApplyCrop(QString* error) {
  if (!box_widget_ || !box_widget_->GetEnabled()) {
    *error = "switch the crop box on and drag its faces first";
    return false;
  }
  auto* rep = static_cast<vtkBoxRepresentation*>(box_widget_->GetRepresentation());
  const double* b = rep->GetBounds();
  if (!CropEdit({b[0], b[2], b[4]}, {b[1], b[3], b[5]}, error)) return false;
  crop_action_->setChecked(false);
  return true;
}

void StudioWindow::SelectGrasp(int index) {
  if (index >= static_cast<int>(model_.grasps.size())) index = -1;
  selected_grasp_ = index;
  scene_->SetGrasps(model_.grasps, selected_grasp_, suggest_options_.gripper);
  RefreshGraspTable();
  UpdateGraspHandle();
  RenderView();
}

void StudioWindow::UpdateGraspHandle() {
  if (!grasp_handle_) return;
  const bool show = has_model_ && orient_action_ && orient_action_->isChecked() &&
                    selected_grasp_ >= 0 &&
                    selected_grasp_ < static_cast<int>(model_.grasps.size());
  if (show) {
    grasp_handle_->Show(model_.grasps[selected_grasp_]);
  } else {
    grasp_handle_->Hide();
  }
}

void StudioWindow::RefreshGraspTable() {
  filling_table_ = true;
  grasp_table_->setRowCount(static_cast<int>(model_.grasps.size()));
  for (size_t i = 0; i < model_.grasps.size(); ++i) {
    const Grasp& g = model_.grasps[i];
    const int r = static_cast<int>(i);
    grasp_table_->setItem(r, kName, new QTableWidgetItem(QString::fromStdString(g.name)));
    grasp_table_->setItem(r, kPosition,
                          new QTableWidgetItem(Vec3Text(g.position_in_object, 1000, 1)));
    grasp_table_->setItem(r, kApproach, new QTableWidgetItem(Vec3Text(g.approach_in_object, 1, 3)));
    grasp_table_->setItem(r, kClosing, new QTableWidgetItem(Vec3Text(g.closing_in_object, 1, 3)));
    grasp_table_->setItem(r, kOpening,
                          new QTableWidgetItem(QString::number(1000 * g.opening_width_m, 'f', 1)));
    auto* quality = new QTableWidgetItem(g.quality < 0 ? "-" : QString::number(g.quality, 'f', 2));
    quality->setFlags(quality->flags() & ~Qt::ItemIsEditable);
    grasp_table_->setItem(r, kQuality, quality);
  }
  if (selected_grasp_ >= 0 && selected_grasp_ < grasp_table_->rowCount()) {
    grasp_table_->selectRow(selected_grasp_);
  }
  filling_table_ = false;
}

void StudioWindow::OnGraspCellChanged(int row, int column) {
  if (filling_table_ || row < 0 || row >= static_cast<int>(model_.grasps.size())) return;
  const Grasp& old = model_.grasps[row];
  const QString text = grasp_table_->item(row, column)->text();
  Eigen::Vector3d position = old.position_in_object, approach = old.approach_in_object,
                  closing = old.closing_in_object;
  std::string name = old.name;
  double opening = old.opening_width_m;
  bool ok = true;
  switch (column) {
    case kName:
      name = text.trimmed().toStdString();
      ok = !name.empty();
      break;
    case kPosition:
      ok = ParseVec3(text, 1000, &position);
      break;
    case kApproach:
      ok = ParseVec3(text, 1, &approach);
      break;
    case kClosing:
      ok = ParseVec3(text, 1, &closing);
      break;
    case kOpening:
      opening = text.toDouble(&ok) / 1000.0;
      break;
    default:
      break;
  }
  QString error = "expected three comma-separated numbers";
  if (ok) {
    try {
      Grasp g = MakeGrasp(name, position, approach, closing, opening, old.approach_distance_m);
      // A rename keeps the score; a moved, turned or resized grasp is not scored any more.
      g.quality = column == kName ? old.quality : -1;
      QMetaObject::invokeMethod(
          this,
          [this, row, g] {
            QString e;
            if (!ReplaceGraspEdit(row, g, &e)) {
              RefreshGraspTable();
              Fail("Grasp edit", e);
            }
          },
          Qt::QueuedConnection);
      return;
    } catch (const std::exception& e) {
      error = e.what();
    }
  }
  Log("grasp edit: " + error);
  QMetaObject::invokeMethod(
      this, [this] { RefreshGraspTable(); }, Qt::QueuedConnection);
}

bool StudioWindow::SuggestGraspsNow(QString* error) {
  if (!has_model_) {
    *error = "open or build a model first";
    return false;
  }
  suggest_options_.gripper.max_opening_m = gripper_width_->value() / 1000.0;
  suggest_options_.friction = friction_->value();
  try {
    const GraspSuggestResult r = SuggestGrasps(model_, suggest_options_);
    suggestions_ = r.suggestions;
    Log(QString("%1 suggestion(s): %2 contact candidates, %3 antipodal pairs, %4 below the "
                "support plane (%5 s)")
            .arg(r.suggestions.size())
            .arg(r.contact_candidates)
            .arg(r.antipodal_pairs)
            .arg(r.rejected_plane)
            .arg(r.seconds, 0, 'f', 2));
  } catch (const std::exception& e) {
    *error = e.what();
    return false;
  }
  RefreshSuggestionTable();
  if (suggestions_.empty()) {
    *error =
        "no antipodal pair fits the gripper: the model needs points on opposite sides of the "
        "object (or a wider gripper / higher friction)";
    return false;
  }
  return true;
}

void StudioWindow::RefreshSuggestionTable() {
  // The old Accept buttons go with deleteLater (one may be the button being clicked): hidden now.
  for (int r = 0; r < suggestion_table_->rowCount(); ++r) {
    if (QWidget* button = suggestion_table_->cellWidget(r, 4)) button->hide();
  }
  suggestion_table_->setRowCount(static_cast<int>(suggestions_.size()));
  std::vector<Grasp> grasps;
  for (size_t i = 0; i < suggestions_.size(); ++i) {
    const GraspSuggestion& s = suggestions_[i];
    const int r = static_cast<int>(i);
    grasps.push_back(s.grasp);
    suggestion_table_->setItem(r, 0, new QTableWidgetItem(QString::number(s.score.total, 'f', 3)));
    suggestion_table_->setItem(r, 1,
                               new QTableWidgetItem(QString::number(1000 * s.width_m, 'f', 1)));
    suggestion_table_->setItem(r, 2,
                               new QTableWidgetItem(QString::number(s.cone_angle_deg, 'f', 1)));
    suggestion_table_->setItem(r, 3,
                               new QTableWidgetItem(Vec3Text(s.grasp.position_in_object, 1000, 1)));
    auto* accept = new QPushButton("Accept", suggestion_table_);
    connect(accept, &QPushButton::clicked, this, [this, r] {
      QString error;
      if (!AcceptSuggestion(r, &error)) Fail("Accept", error);
    });
    suggestion_table_->setCellWidget(r, 4, accept);
  }
  scene_->SetSuggestions(grasps, -1, suggest_options_.gripper);
  RenderView();
}

bool StudioWindow::AcceptSuggestion(int index, QString* error) {
  if (index < 0 || index >= static_cast<int>(suggestions_.size())) {
    *error = "no such suggestion";
    return false;
  }
  Grasp g = suggestions_[index].grasp;
  g.name = UniqueGraspName(model_, g.name);
  if (!AddGraspEdit(g, error)) return false;
  // Accepted: now a grasp of the model, drawn as such and no longer offered.
  suggestions_.erase(suggestions_.begin() + index);
  RefreshSuggestionTable();
  return true;
}

bool StudioWindow::StartVerify(const QString& path, QString* error) {
  if (!has_model_) {
    *error = "no model open: open or build a model first";
    return false;
  }
  if (verify_worker_) {
    *error = "a verification is running";
    return false;
  }
  std::string message;
  if (!verify_form_->Apply(&message) || !verify_capture_options_.Check(&message) ||
      !verify_detector_.Check(&message) || !verify_stereo_.Check(&message) ||
      !verify_arm_.Check(&message)) {
    *error = QString::fromStdString(message);
    return false;
  }
  try {
    verify_capture_ = Capture::Open(path.toStdString(), verify_capture_options_);
    verify_rectified_ =
        std::make_unique<RectifiedStereo>(RectifiedStereo::Compute(verify_capture_->calibration()));
  } catch (const std::exception& e) {
    *error = e.what();
    return false;
  }
  verify_worker_ = std::make_unique<Worker>();
  Worker* worker = verify_worker_.get();
  const Capture* capture = verify_capture_.get();
  const Model model = model_;
  const DetectorOptions detector_options = verify_detector_;
  const StereoMatchOptions stereo_options = verify_stereo_;
  const ArmOptions arm_options = verify_arm_;
  worker->thread =
      QThread::create([worker, capture, model, detector_options, stereo_options, arm_options] {
        try {
          Detector detector({model}, capture->calibration(), detector_options, stereo_options,
                            arm_options);
          worker->detector_options = detector.options();
          for (size_t i = 0; i < capture->size(); ++i) {
            const StereoFrame frame = capture->Read(i);
            FrameDetections d = detector.Process(frame);
            worker->frames.push_back({frame.name, d.detections.at(0), d.total_ms});
          }
        } catch (const std::exception& e) {
          worker->error = e.what();
        }
      });
  connect(worker->thread, &QThread::finished, this, [this] { OnVerifyDone(); });
  verify_stats_->setText("running the detector on " + path + " ...");
  worker->thread->start();
  return true;
}

void StudioWindow::OnVerifyDone() {
  std::unique_ptr<Worker> worker = std::move(verify_worker_);
  worker->thread->wait();
  worker->thread->deleteLater();
  verify_results_ = std::move(worker->frames);
  verify_used_options_ = worker->detector_options;
  verify_list_->clear();
  std::vector<bool> found;
  std::vector<Eigen::Vector3d> xyz;
  double total_ms = 0;
  for (const VerifyFrame& f : verify_results_) {
    const Detection& d = f.detection;
    verify_list_->addItem(QString("%1 %2 %3 inl %4 ms")
                              .arg(QString::fromStdString(f.name), -12)
                              .arg(d.found ? "found" : "lost ")
                              .arg(d.inliers, 4)
                              .arg(f.total_ms, 6, 'f', 1));
    found.push_back(d.found);
    xyz.push_back(d.camera_from_object.block<3, 1>(0, 3));
    total_ms += f.total_ms;
  }
  pose_plot_->SetData(found, xyz);
  const int n = static_cast<int>(verify_results_.size());
  verify_message_ = QString("%1 of %2 frames detected (%3%), mean %4 ms per frame")
                        .arg(verify_found())
                        .arg(n)
                        .arg(n ? 100.0 * verify_found() / n : 0.0, 0, 'f', 1)
                        .arg(n ? total_ms / n : 0.0, 0, 'f', 1);
  if (!worker->error.empty())
    verify_message_ += "; error: " + QString::fromStdString(worker->error);
  verify_stats_->setText(verify_message_);
  Log("verify: " + verify_message_);
  if (n > 0) verify_list_->setCurrentRow(0);
  emit verifyFinished(worker->error.empty(), verify_message_);
}

int StudioWindow::verify_found() const {
  int found = 0;
  for (const VerifyFrame& f : verify_results_) found += f.detection.found;
  return found;
}

void StudioWindow::ShowVerifyFrame(int index) {
  if (index < 0 || index >= static_cast<int>(verify_results_.size()) || !verify_capture_) return;
  try {
    const StereoFrame frame = verify_capture_->Read(static_cast<size_t>(index));
    cv::Mat left_rect;
    verify_rectified_->RectifyLeft(frame.left, &left_rect);
    DrawDetection(verify_results_[index].detection, model_, *verify_rectified_, &left_rect);
    verify_view_->setPixmap(
        QPixmap::fromImage(ToQImage(left_rect))
            .scaled(verify_view_->size(), Qt::KeepAspectRatio, Qt::SmoothTransformation));
  } catch (const std::exception& e) {
    verify_view_->setText(e.what());
  }
}

bool StudioWindow::WaitForVerify(int timeout_ms) {
  QElapsedTimer timer;
  timer.start();
  while (verify_worker_) {
    if (timer.elapsed() > timeout_ms) return false;
    QApplication::processEvents(QEventLoop::AllEvents, 50);
    QThread::msleep(5);
  }
  return true;
}

bool StudioWindow::SaveModel(const QString& path, QString* error) {
  if (!has_model_) {
    *error = "no model to save";
    return false;
  }
  try {
    WriteModel(model_, path.toStdString());
  } catch (const std::exception& e) {
    *error = e.what();
    return false;
  }
  model_path_ = path;
  dirty_ = false;
  undo_->setClean();
  ClearAutosave();
  AddRecent(path);
  Log("saved " + path);
  UpdateTitle();
  return true;
}

bool StudioWindow::SaveCurrent(QString* error) {
  if (!has_model_) {
    *error = "no model open";
    return false;
  }
  QString path = model_path_;
  if (path.isEmpty()) path = ChooseSavePath("Save model", "agm", "aerograsp models (*.agm)");
  if (path.isEmpty()) {  // The dialog was cancelled.
    error->clear();
    return false;
  }
  return SaveModel(path, error);
}

bool StudioWindow::MaybeSaveChanges() {
  if (!has_model_ || !dirty_ || !settings_.ask_unsaved) return true;
  const QString name = model_path_.isEmpty()
                           ? QString::fromStdString(model_.name) + " (not saved yet)"
                           : QFileInfo(model_path_).fileName();
  QMessageBox box(QMessageBox::Question, "Unsaved changes", "Save changes to " + name + "?",
                  QMessageBox::Save | QMessageBox::Discard | QMessageBox::Cancel, this);
  box.setInformativeText("The model has edits that are not saved; they are lost otherwise.");
  box.setDefaultButton(QMessageBox::Save);
  const int answer = box.exec();
  if (answer == QMessageBox::Discard) return true;
  if (answer == QMessageBox::Save) {
    QString error;
    if (SaveCurrent(&error)) return true;
    if (!error.isEmpty()) Fail("Cannot save the model", error);
    return false;
  }
  statusBar()->showMessage("cancelled: the model and its edits stay open", 8000);
  return false;
}

QString StudioWindow::ProposedDir() const {
  if (!model_path_.isEmpty()) return QFileInfo(model_path_).absolutePath();
  if (capture_) {
    return QFileInfo(QDir::cleanPath(QString::fromStdString(capture_->path()))).absolutePath();
  }
  return QDir::homePath();
}

QString StudioWindow::ProposedPath(const QString& ext) const {
  QString name = has_model_ ? QString::fromStdString(model_.name) : QString();
  if (name.isEmpty() && capture_) {
    name = QFileInfo(QDir::cleanPath(QString::fromStdString(capture_->path()))).completeBaseName();
  }
  name.replace(QRegularExpression("[^A-Za-z0-9._-]+"), "_");
  if (name.isEmpty()) name = "model";
  return QDir(ProposedDir()).filePath(name + "." + ext);
}

QString StudioWindow::ChooseFile(const QString& kind, const QString& title, const QString& proposed,
                                 const QString& filter) {
  if (settings_.choose_file) return settings_.choose_file(kind, title, proposed);
  if (kind == "open") return QFileDialog::getOpenFileName(this, title, proposed, filter);
  if (kind == "folder") return QFileDialog::getExistingDirectory(this, title, proposed);
  return QFileDialog::getSaveFileName(this, title, proposed, filter);
}

QString StudioWindow::ChooseSavePath(const QString& title, const QString& ext,
                                     const QString& filter) {
  QString path;
  if (settings_.choose_file) {
    path = settings_.choose_file("save", title, ProposedPath(ext));
  } else {
    QFileDialog dialog(this, title, ProposedPath(ext), filter);
    dialog.setAcceptMode(QFileDialog::AcceptSave);
    dialog.setDefaultSuffix(ext);  // The dialog's overwrite check sees the full name.
    dialog.selectFile(ProposedPath(ext));
    if (dialog.exec() == QDialog::Accepted && !dialog.selectedFiles().isEmpty())
      path = dialog.selectedFiles().first();
  }
  if (!path.isEmpty() && !path.endsWith("." + ext, Qt::CaseInsensitive)) path += "." + ext;
  return path;
}

void StudioWindow::SayNoModel(const QString& action) {
  const QString message = "No model open: open or build a model to " + action + ".";
  Log(message);
  statusBar()->showMessage(message, 10000);
  if (settings_.show_dialogs) QMessageBox::information(this, "No model open", message);
}

double StudioWindow::gripper_max_opening_m() const { return gripper_width_->value() / 1000.0; }

bool StudioWindow::CheckOpening(const Grasp& grasp, QString* error) const {
  const double max = gripper_max_opening_m();
  if (grasp.opening_width_m <= max + 1e-9) return true;
  *error = QString(
               "%1: opening %2 mm is wider than the gripper's largest opening, %3 mm "
               "(Grasps tab: gripper max opening)")
               .arg(QString::fromStdString(grasp.name))
               .arg(1000 * grasp.opening_width_m, 0, 'f', 1)
               .arg(1000 * max, 0, 'f', 1);
  return false;
}

void StudioWindow::ShowHelp(const QString& title, const QString& text) {
  QMessageBox box(QMessageBox::NoIcon, title, text, QMessageBox::Close, this);
  box.setTextFormat(Qt::RichText);
  box.exec();
}

bool StudioWindow::ExportModel(const QString& kind, const QString& path, QString* error) {
  if (!has_model_) {
    *error = "no model to export";
    return false;
  }
  try {
    if (kind == "ply") {
      ExportModelPly(model_, path.toStdString());
    } else if (kind == "json") {
      ExportModelJson(model_, path.toStdString());
    } else if (kind == "colmap") {
      ExportModelColmap(model_, path.toStdString());
    } else {
      *error = "unknown export " + kind;
      return false;
    }
  } catch (const std::exception& e) {
    *error = e.what();
    return false;
  }
  Log("exported " + kind + " to " + path);
  return true;
}

QString StudioWindow::autosave_path() const {
  if (!settings_.autosave_path.isEmpty()) return settings_.autosave_path;
  const QString dir = QStandardPaths::writableLocation(QStandardPaths::AppLocalDataLocation);
  QDir().mkpath(dir);
  return dir + "/autosave.agm";
}

void StudioWindow::WriteAutosave() {
  if (!has_model_) return;
  try {
    WriteModel(model_, autosave_path().toStdString());
    WriteFileAtomic((autosave_path() + ".source").toStdString(), model_path_.toStdString());
  } catch (const std::exception& e) {
    Log(QString("autosave: ") + e.what());
  }
}

void StudioWindow::ClearAutosave() {
  QFile::remove(autosave_path());
  QFile::remove(autosave_path() + ".source");
}

void StudioWindow::OfferAutosave() {
  if (!QFile::exists(autosave_path())) return;
  QFile source(autosave_path() + ".source");
  QString original;
  if (source.open(QIODevice::ReadOnly)) original = QString::fromUtf8(source.readAll());
  const bool restore =
      settings_.restore_autosave
          ? settings_.restore_autosave(original)
          : QMessageBox::question(this, "Restore unsaved work?",
                                  "aerograsp-studio ended without saving the model" +
                                      (original.isEmpty() ? QString() : " " + original) +
                                      ". Restore the autosaved model with its grasp edits?") ==
                QMessageBox::Yes;
  if (!restore) {
    ClearAutosave();
    return;
  }
  QString error;
  if (OpenModel(autosave_path(), &error)) {
    RemoveRecent(autosave_path());
    model_path_ = original;
    dirty_ = true;
    UpdateTitle();
  } else {
    Fail("Cannot restore the autosave", error);
  }
}

void StudioWindow::AddRecent(const QString& path) {
  QSettings settings(settings_.settings_organization, settings_.settings_application);
  QStringList recent = settings.value("recent").toStringList();
  recent.removeAll(path);
  recent.prepend(path);
  while (recent.size() > 10) recent.removeLast();
  settings.setValue("recent", recent);
  RefreshRecentMenu();
}

void StudioWindow::RemoveRecent(const QString& path) {
  QSettings settings(settings_.settings_organization, settings_.settings_application);
  QStringList recent = settings.value("recent").toStringList();
  recent.removeAll(path);
  settings.setValue("recent", recent);
  RefreshRecentMenu();
}

void StudioWindow::RefreshRecentMenu() {
  if (!recent_menu_) return;
  recent_menu_->clear();
  for (const QString& path : recent_files()) {
    recent_menu_->addAction(path, this, [this, path] {
      QString error;
      if (!OpenPath(path, &error) && !error.isEmpty()) Fail("Cannot open " + path, error);
    });
  }
}

QStringList StudioWindow::recent_files() const {
  QSettings settings(settings_.settings_organization, settings_.settings_application);
  return settings.value("recent").toStringList();
}

void StudioWindow::UpdateTitle() {
  QString title = "aerograsp studio";
  if (has_model_) {
    title += " - " + QString::fromStdString(model_.name) +
             (model_path_.isEmpty() ? " (not saved)" : " (" + model_path_ + ")");
    if (dirty_) title += " *";
  } else if (capture_) {
    title += " - " + QString::fromStdString(capture_->path());
  }
  setWindowTitle(title);
}

bool StudioWindow::SaveScreenshot(const QString& path, QString* error) {
  RenderView();
  QApplication::processEvents();
  const QPixmap pixmap = grab();
  if (pixmap.isNull() || !pixmap.save(path, "PNG")) {
    *error = "cannot write the screenshot " + path;
    return false;
  }
  return true;
}

void StudioWindow::closeEvent(QCloseEvent* event) {
  if (!MaybeSaveChanges()) {
    event->ignore();
    return;
  }
  ClearAutosave();
  event->accept();
}

void StudioWindow::dragEnterEvent(QDragEnterEvent* event) {
  if (event->mimeData()->hasUrls()) event->acceptProposedAction();
}

void StudioWindow::dropEvent(QDropEvent* event) {
  const QList<QUrl> urls = event->mimeData()->urls();
  if (urls.isEmpty()) return;
  QString error;
  const QString path = urls.first().toLocalFile();
  if (!OpenPath(path, &error) && !error.isEmpty()) Fail("Cannot open " + path, error);
}

}  // namespace aerograsp
