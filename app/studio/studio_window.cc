#include "app/studio/studio_window.h"

#include <QVTKOpenGLNativeWidget.h>
#include <QApplication>
#include <QCloseEvent>
#include <QDir>
#include <QDragEnterEvent>
#include <QDropEvent>
#include <QElapsedTimer>
#include <QFileDialog>
#include <QFileInfo>
#include <QMenuBar>
#include <QMessageBox>
#include <QMimeData>
#include <QRegularExpression>
#include <QSplitter>
#include <QStatusBar>
#include <QTabWidget>
#include <QThread>
#include <QToolBar>
#include <QUndoStack>
#include <QUrl>

#include "app/studio/build_panel.h"
#include "app/studio/capture_panel.h"
#include "app/studio/grasp_panel.h"
#include "app/studio/session.h"
#include "app/studio/studio_common.h"
#include "app/studio/verify_panel.h"
#include "app/studio/view_panel.h"
#include "io/model_export.h"
#include "io/model_io.h"
#include "viewer/scene.h"

namespace aerograsp {

StudioWindow::StudioWindow(const StudioSettings& settings, QWidget* parent)
    : QMainWindow(parent), settings_(settings) {
  setWindowTitle("aerograsp studio");
  setAcceptDrops(true);
  resize(1500, 900);
  undo_ = new QUndoStack(this);
  session_ = new Session(settings_.autosave_path, settings_.settings_organization,
                         settings_.settings_application, this);
  // The view first: the grasp panel's handle lives in its scene.
  view_panel_ = new ViewPanel(this, this);
  tabs_ = new QTabWidget(this);
  capture_panel_ = new CapturePanel(this, tabs_);
  build_panel_ = new BuildPanel(this, tabs_);
  grasp_panel_ = new GraspPanel(this, tabs_);
  verify_panel_ = new VerifyPanel(this, tabs_);
  tabs_->addTab(capture_panel_, "Capture");
  tabs_->addTab(build_panel_, "Build");
  tabs_->addTab(grasp_panel_, "Grasps");
  tabs_->addTab(verify_panel_, "Verify");

  splitter_ = new QSplitter(this);
  splitter_->addWidget(view_panel_);
  splitter_->addWidget(tabs_);
  splitter_->setStretchFactor(0, 3);
  splitter_->setStretchFactor(1, 2);
  splitter_->setSizes({880, 620});
  setCentralWidget(splitter_);
  // The Verify tab is about images and plots: while it is open it gets 62 % of the width.
  connect(tabs_, &QTabWidget::currentChanged, this, [this](int index) {
    if (index == kVerifyTab && sizes_before_verify_.isEmpty()) {
      sizes_before_verify_ = splitter_->sizes();
      const int total = sizes_before_verify_.value(0) + sizes_before_verify_.value(1);
      const int tabs = static_cast<int>(0.62 * total);
      if (tabs > sizes_before_verify_.value(1)) splitter_->setSizes({total - tabs, tabs});
    } else if (index != kVerifyTab && !sizes_before_verify_.isEmpty()) {
      splitter_->setSizes(sizes_before_verify_);
      sizes_before_verify_.clear();
    }
  });
  BuildMenus();
  statusBar()->showMessage("Open a capture folder (File > Open capture, or drop it here)");
  connect(undo_, &QUndoStack::cleanChanged, this, [this](bool) { UpdateTitle(); });
  connect(undo_, &QUndoStack::indexChanged, this, [this](int) { ++edits_; });
  if (settings_.ask_restore_autosave) {
    QMetaObject::invokeMethod(
        this, [this] { Guard("Cannot restore the autosave", [&] { OfferAutosave(); }); },
        Qt::QueuedConnection);
  }
}

StudioWindow::~StudioWindow() {
  // The undo stack is a child QObject, destroyed by ~QWidget after this window's members: its
  // cleanChanged on destruction must not reach UpdateTitle then.
  disconnect(undo_, nullptr, this, nullptr);
  // A running build (it reads the Capture panel's capture) and verification end first; then the
  // tabs go before the 3D view (Qt would delete them after it, in the order they were made): the
  // grasp handle lives in the view's renderer.
  delete build_panel_;
  delete verify_panel_;
  delete tabs_;
  tabs_ = nullptr;
  capture_panel_ = nullptr;
  build_panel_ = nullptr;
  grasp_panel_ = nullptr;
  verify_panel_ = nullptr;
}

// The menus' actions, one entry after another in menu order (title, slot, shortcut, object name):
// a declarative table, longer than 120 lines on purpose.
void StudioWindow::BuildMenus() {
  QMenu* file = menuBar()->addMenu("&File");
  QAction* open_capture = file->addAction(
      "Open &capture...", this,
      [this] {
        Guard("Cannot open the capture", [&] {
          const QString dir = ChooseFile("folder", "Open capture folder", ProposedDir(), QString());
          QString error;
          if (!dir.isEmpty() && !OpenCapture(dir, &error)) Fail("Cannot open the capture", error);
        });
      },
      QKeySequence("Ctrl+Shift+O"));
  open_capture->setObjectName("open_capture");
  QAction* open_model = file->addAction(
      "Open &model...", this,
      [this] {
        Guard("Cannot open the model", [&] {
          const QString path =
              ChooseFile("open", "Open model", ProposedDir(), "aerograsp models (*.agm)");
          QString error;
          if (!path.isEmpty() && !OpenModel(path, &error) && !error.isEmpty())
            Fail("Cannot open the model", error);
        });
      },
      QKeySequence::Open);
  open_model->setObjectName("open_model");
  recent_menu_ = file->addMenu("Open &recent");
  session_->SetRecentMenu(recent_menu_, [this](const QString& path) {
    Guard("Cannot open " + path, [&] {
      QString error;
      if (!OpenPath(path, &error) && !error.isEmpty()) Fail("Cannot open " + path, error);
    });
  });
  file->addSeparator();
  QAction* save = file->addAction(
      "&Save", this,
      [this] {
        if (!has_model_) return SayNoModel("save");
        Guard("Cannot save the model", [&] {
          QString error;
          if (!SaveCurrent(&error) && !error.isEmpty()) Fail("Cannot save the model", error);
        });
      },
      QKeySequence::Save);
  save->setObjectName("save");
  QAction* save_as = file->addAction(
      "Save &as...", this,
      [this] {
        if (!has_model_) return SayNoModel("save");
        Guard("Cannot save the model", [&] {
          const QString path = ChooseSavePath("Save model as", "agm", "aerograsp models (*.agm)");
          QString error;
          if (!path.isEmpty() && !SaveModel(path, &error)) Fail("Cannot save the model", error);
        });
      },
      QKeySequence::SaveAs);
  save_as->setObjectName("save_as");
  QMenu* exports = file->addMenu("&Export");
  for (const char* kind : {"ply", "json", "colmap"}) {
    QAction* action = exports->addAction(QString(kind).toUpper(), this, [this, kind] {
      const QString k(kind);
      if (!has_model_) return SayNoModel("export");
      Guard("Export failed", [&] {
        const QString path =
            k == "colmap"
                ? ChooseFile("folder", "COLMAP folder", ProposedDir(), QString())
                : ChooseSavePath("Export " + k.toUpper(), k, k.toUpper() + " (*." + k + ")");
        QString error;
        if (!path.isEmpty() && !ExportModel(k, path, &error)) Fail("Export failed", error);
      });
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
        Guard("Cannot build", [&] {
          QString error;
          if (!StartBuild(&error) && !error.isEmpty()) Fail("Cannot build", error);
        });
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

  view_panel_->AddToolbar(addToolBar("View"));
}

void StudioWindow::Guard(const QString& title, const std::function<void()>& body) {
  GuardSlot(body, [&](const QString& message) { Fail(title, message); });
}

void StudioWindow::Log(const QString& text) {
  if (build_panel_) build_panel_->AppendLog(text);
  statusBar()->showMessage(text.section('\n', 0, 0), 8000);
}

void StudioWindow::Fail(const QString& title, const QString& message, bool log) {
  if (log) Log(title + ": " + message);
  if (settings_.show_dialogs) QMessageBox::warning(this, title, message);
}

void StudioWindow::SayNoModel(const QString& action) {
  const QString message = "No model open: open or build a model to " + action + ".";
  Log(message);
  statusBar()->showMessage(message, 10000);
  if (settings_.show_dialogs) QMessageBox::information(this, "No model open", message);
}

bool StudioWindow::ProcessEventsWhile(const std::function<bool()>& busy, int timeout_ms) {
  QElapsedTimer timer;
  timer.start();
  while (busy()) {
    if (timer.elapsed() > timeout_ms) return false;
    QApplication::processEvents(QEventLoop::AllEvents, 50);
    QThread::msleep(5);
  }
  return true;
}

void StudioWindow::RenderView() { view_panel_->RenderView(); }

bool StudioWindow::OpenPath(const QString& path, QString* error) {
  if (path.endsWith(".agm", Qt::CaseInsensitive)) return OpenModel(path, error);
  return OpenCapture(path, error);
}

bool StudioWindow::OpenCapture(const QString& path, QString* error) {
  if (building()) {
    *error = "a build is running";
    return false;
  }
  if (!capture_panel_->Open(path, error)) {
    Log("capture: " + *error);
    return false;
  }
  const Capture& capture = *capture_panel_->capture();
  session_->AddRecent(path);
  Log(QString("opened capture %1 (%2 frames, %3)")
          .arg(path)
          .arg(capture.size())
          .arg(QString::fromStdString(capture.format())));
  UpdateTitle();
  return true;
}

bool StudioWindow::OpenModel(const QString& path, QString* error) {
  Model model;
  if (!CatchInto(error, [&] { model = ReadModel(path.toStdString()); })) {
    Log("model: " + *error);
    return false;
  }
  if (!MaybeSaveChanges()) {
    error->clear();
    return false;
  }
  undo_->clear();
  grasp_panel_->ClearSuggestions();
  SetModelInternal(model, true);
  model_path_ = path;
  dirty_ = false;
  session_->AddRecent(path);
  if (!capture_panel_->capture() && !building()) tabs_->setCurrentIndex(kGraspsTab);
  Log(QString("opened model %1 (%2 points, %3 grasps)")
          .arg(path)
          .arg(model_.num_points())
          .arg(model_.grasps.size()));
  UpdateTitle();
  return true;
}

void StudioWindow::SetModelInternal(const Model& model, bool reset_view) {
  model_ = model;
  has_model_ = true;
  view_panel_->ShowModel(model_, reset_view);
  build_panel_->ShowViews(model_);
  grasp_panel_->ModelReplaced();
  RenderView();
}

void StudioWindow::SetGraspsInternal(const std::vector<Grasp>& grasps) {
  model_.grasps = grasps;
  grasp_panel_->GraspsChanged();
  RenderView();
  ModelEdited();
}

void StudioWindow::ModelEdited() {
  dirty_ = true;
  WriteAutosave();
  UpdateTitle();
}

bool StudioWindow::TakeBuiltModel(const Model& model, bool ask) {
  if (ask && !MaybeSaveChanges()) return false;
  undo_->clear();
  grasp_panel_->ClearSuggestions();
  SetModelInternal(model, true);
  model_path_.clear();
  dirty_ = true;
  WriteAutosave();
  return true;
}

void StudioWindow::BuildEnded(bool ok, const QString& message) {
  UpdateTitle();
  emit buildFinished(ok, message);
}

bool StudioWindow::SaveModel(const QString& path, QString* error) {
  if (!has_model_) {
    *error = "no model to save";
    return false;
  }
  if (!CatchInto(error, [&] { WriteModel(model_, path.toStdString()); })) return false;
  model_path_ = path;
  dirty_ = false;
  undo_->setClean();
  session_->ClearAutosave();
  session_->AddRecent(path);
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
  if (const Capture* capture = capture_panel_->capture()) {
    return QFileInfo(QDir::cleanPath(QString::fromStdString(capture->path()))).absolutePath();
  }
  return QDir::homePath();
}

QString StudioWindow::ProposedPath(const QString& ext) const {
  QString name = has_model_ ? QString::fromStdString(model_.name) : QString();
  if (name.isEmpty() && capture_panel_->capture()) {
    name = QFileInfo(QDir::cleanPath(QString::fromStdString(capture_panel_->capture()->path())))
               .completeBaseName();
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
  if (kind != "ply" && kind != "json" && kind != "colmap") {
    *error = "unknown export " + kind;
    return false;
  }
  if (!CatchInto(error, [&] {
        if (kind == "ply") {
          ExportModelPly(model_, path.toStdString());
        } else if (kind == "json") {
          ExportModelJson(model_, path.toStdString());
        } else {
          ExportModelColmap(model_, path.toStdString());
        }
      })) {
    return false;
  }
  Log("exported " + kind + " to " + path);
  return true;
}

void StudioWindow::WriteAutosave() {
  if (!has_model_) return;
  QString error;
  if (!session_->WriteAutosave(model_, model_path_, &error)) Log("autosave: " + error);
}

void StudioWindow::OfferAutosave() {
  if (!session_->has_autosave()) return;
  const QString original = session_->autosave_source();
  const bool restore =
      settings_.restore_autosave
          ? settings_.restore_autosave(original)
          : QMessageBox::question(this, "Restore unsaved work?",
                                  "aerograsp-studio ended without saving the model" +
                                      (original.isEmpty() ? QString() : " " + original) +
                                      ". Restore the autosaved model with its grasp edits?") ==
                QMessageBox::Yes;
  if (!restore) {
    session_->ClearAutosave();
    return;
  }
  QString error;
  if (OpenModel(session_->autosave_path(), &error)) {
    session_->RemoveRecent(session_->autosave_path());
    model_path_ = original;
    dirty_ = true;
    UpdateTitle();
  } else {
    Fail("Cannot restore the autosave", error);
  }
}

void StudioWindow::UpdateTitle() {
  QString title = "aerograsp studio";
  if (has_model_) {
    title += " - " + QString::fromStdString(model_.name) +
             (model_path_.isEmpty() ? " (not saved)" : " (" + model_path_ + ")");
    if (dirty_) title += " *";
  } else if (const Capture* capture = capture_panel_->capture()) {
    title += " - " + QString::fromStdString(capture->path());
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
  session_->ClearAutosave();
  event->accept();
}

void StudioWindow::dragEnterEvent(QDragEnterEvent* event) {
  if (event->mimeData()->hasUrls()) event->acceptProposedAction();
}

void StudioWindow::dropEvent(QDropEvent* event) {
  const QList<QUrl> urls = event->mimeData()->urls();
  if (urls.isEmpty()) return;
  const QString path = urls.first().toLocalFile();
  Guard("Cannot open " + path, [&] {
    QString error;
    if (!OpenPath(path, &error) && !error.isEmpty()) Fail("Cannot open " + path, error);
  });
}

// Shorthands into the panels.
ModelScene* StudioWindow::scene() const { return view_panel_->scene(); }
QVTKOpenGLNativeWidget* StudioWindow::view() const { return view_panel_->view(); }
const std::vector<std::string>& StudioWindow::frame_names() const {
  return capture_panel_->frame_names();
}
bool StudioWindow::StartBuild(QString* error) { return build_panel_->Start(error); }
void StudioWindow::CancelBuild() { build_panel_->Cancel(); }
bool StudioWindow::building() const { return build_panel_->building(); }
bool StudioWindow::WaitForBuild(int timeout_ms) { return build_panel_->Wait(timeout_ms); }
const QString& StudioWindow::last_build_message() const { return build_panel_->last_message(); }
OptionsForm* StudioWindow::build_form() const { return build_panel_->form(); }
QPlainTextEdit* StudioWindow::build_log() const { return build_panel_->log(); }
QProgressBar* StudioWindow::stage_bar() const { return build_panel_->stage_bar(); }
void StudioWindow::SetPlaceGraspMode(bool on) { view_panel_->SetPlaceGraspMode(on); }
int StudioWindow::PlaceGraspAt(const QPoint& pos) { return view_panel_->PlaceGraspAt(pos); }
void StudioWindow::ShowCropBox(bool on) { view_panel_->ShowCropBox(on); }
vtkBoxWidget2* StudioWindow::crop_widget() const { return view_panel_->crop_widget(); }
bool StudioWindow::ApplyCrop(QString* error) { return view_panel_->ApplyCrop(error); }
bool StudioWindow::CropEdit(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, QString* error) {
  return view_panel_->CropEdit(lo, hi, error);
}
void StudioWindow::SetShowCoverage(bool on) { view_panel_->SetShowCoverage(on); }

void StudioWindow::SetColoring(int index) { view_panel_->SetColoring(index); }
QAction* StudioWindow::coverage_action() const { return view_panel_->coverage_action(); }
QLabel* StudioWindow::quality_panel() const { return view_panel_->quality_panel(); }
bool StudioWindow::AddGraspEdit(const Grasp& grasp, QString* error) {
  return grasp_panel_->AddGraspEdit(grasp, error);
}
bool StudioWindow::ReplaceGraspEdit(int index, const Grasp& grasp, QString* error) {
  return grasp_panel_->ReplaceGraspEdit(index, grasp, error);
}
bool StudioWindow::RemoveGraspEdit(int index) { return grasp_panel_->RemoveGraspEdit(index); }
int StudioWindow::selected_grasp() const { return grasp_panel_->selected_grasp(); }
GraspHandle* StudioWindow::grasp_handle() const { return grasp_panel_->grasp_handle(); }
QTableWidget* StudioWindow::grasp_table() const { return grasp_panel_->grasp_table(); }
bool StudioWindow::SuggestGraspsNow(QString* error) {
  return grasp_panel_->SuggestGraspsNow(error);
}
const std::vector<GraspSuggestion>& StudioWindow::suggestions() const {
  return grasp_panel_->suggestions();
}
bool StudioWindow::AcceptSuggestion(int index, QString* error) {
  return grasp_panel_->AcceptSuggestion(index, error);
}
double StudioWindow::gripper_max_opening_m() const { return grasp_panel_->gripper_max_opening_m(); }
bool StudioWindow::StartVerify(const QString& path, QString* error) {
  return verify_panel_->Start(path, error);
}
bool StudioWindow::WaitForVerify(int timeout_ms) { return verify_panel_->Wait(timeout_ms); }
int StudioWindow::verify_frames() const { return static_cast<int>(verify_panel_->frames().size()); }
int StudioWindow::verify_found() const { return verify_panel_->found(); }
OptionsForm* StudioWindow::verify_form() const { return verify_panel_->form(); }
const DetectorOptions& StudioWindow::verify_detector_options() const {
  return verify_panel_->used_detector_options();
}
QString StudioWindow::autosave_path() const { return session_->autosave_path(); }
QStringList StudioWindow::recent_files() const { return session_->recent_files(); }

}  // namespace aerograsp
