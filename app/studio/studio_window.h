// aerograsp-studio's main window: import a stereo capture, build the model, place grasps in the 3D
// view, check the model against a test capture and export it for the drone.
//
// The window owns the open model (with its file, its unsaved-edit state and the undo stack), the
// menus and everything that reads or writes files; the panels own the rest, one file each, as
// COLMAP's ui/ is split:
//   view_panel.h     the 3D view in the centre, its toolbar, the quality panel under it, the crop
//                    box and place-grasp clicks;
//   capture_panel.h  the Capture tab;        build_panel.h   the Build tab and the log;
//   grasp_panel.h    the Grasps tab, every grasp edit with its undo command, the orientation
//                    handle;
//   verify_panel.h   the Verify tab with its plots;
//   session.h        the autosave and the recent files.
// Menus: File (open capture Ctrl+Shift+O, open model Ctrl+O, recent, save, save as, export PLY /
// JSON / COLMAP, quit), Edit (undo/redo), Build (Ctrl+B, cancel), Help (workflow, shortcuts,
// about). Replacing an edited model (Build, Open, Open recent, a drop, Quit) first asks "Save
// changes to X?" with Save / Discard / Cancel (MaybeSaveChanges). File dialogs propose
// `<model name>.<ext>` beside the model (or beside the capture of a new build) and add the
// extension when it is missing. After each edit the model is autosaved and offered back at the
// next start when the studio ended without saving.
//
// Errors: code that Qt runs catches std::exception through Guard (studio_common.h states the
// policy); the message goes to the log, the status bar and, with show_dialogs, a message box.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <QList>
#include <QMainWindow>
#include <QString>
#include <QStringList>

#include "io/model.h"
#include "modeling/grasp/grasp.h"
#include "modeling/runtime/detector.h"

class QAction;
class QLabel;
class QMenu;
class QPlainTextEdit;
class QProgressBar;
class QSplitter;
class QTabWidget;
class QTableWidget;
class QUndoStack;
class QVTKOpenGLNativeWidget;
class vtkBoxWidget2;

namespace aerograsp {

class BuildPanel;
class CapturePanel;
class GraspHandle;
class GraspPanel;
class ModelScene;
class OptionsForm;
class Session;
class VerifyPanel;
class ViewPanel;

struct StudioSettings {
  bool ask_restore_autosave = true;  // Offer an autosave back at start (off in tests).
  bool show_dialogs = true;          // Error message boxes (off in tests: errors go to the log).
  QString autosave_path;             // Empty = the platform's app data folder.
  // QSettings scope of the recent files (tests use their own, never the user's).
  QString settings_organization = "aerograsp";
  QString settings_application = "aerograsp-studio";
  // When set, answers "restore the autosave of `source`?" instead of a dialog (tests).
  std::function<bool(const QString& source)> restore_autosave;
  // Ask "Save changes to X?" before an edited model is replaced or the window closes (off in
  // tests unless a test answers the question: the edits are then discarded).
  bool ask_unsaved = true;
  // When set, answers the file dialogs instead of QFileDialog (tests): `kind` is "save", "open"
  // or "folder", `proposed` the path the dialog would start at; empty = cancelled.
  std::function<QString(const QString& kind, const QString& title, const QString& proposed)>
      choose_file;
};

class StudioWindow : public QMainWindow {
  Q_OBJECT

 public:
  enum Tab { kCaptureTab, kBuildTab, kGraspsTab, kVerifyTab };

  explicit StudioWindow(const StudioSettings& settings = StudioSettings(),
                        QWidget* parent = nullptr);
  ~StudioWindow() override;

  // Opens a capture folder (or side-by-side video). On failure returns false with Capture::Open's
  // message in *error (also shown in the Capture tab).
  bool OpenCapture(const QString& path, QString* error);
  // Opens a model file (.agm). Asks first when the open model has unsaved edits (MaybeSaveChanges);
  // false with an empty *error when that was cancelled.
  bool OpenModel(const QString& path, QString* error);
  // Opens either (a path ending in .agm is a model).
  bool OpenPath(const QString& path, QString* error);

  bool SaveModel(const QString& path, QString* error);
  // File > Save: to the model's file, or to a file chosen in the dialog (false with an empty
  // *error when that was cancelled).
  bool SaveCurrent(QString* error);
  // When the model has unsaved edits: "Save changes to X?" Save (then true if saved), Discard
  // (true) or Cancel (false). True when there is nothing to save or ask_unsaved is off.
  bool MaybeSaveChanges();
  // Where a file dialog starts: `<model name>.<ext>` beside the model file, or beside the capture
  // (a new build), else in the home folder; ProposedDir is its folder.
  QString ProposedPath(const QString& ext) const;
  QString ProposedDir() const;
  // A file dialog (or StudioSettings::choose_file): `kind` "open", "folder" or "save".
  QString ChooseFile(const QString& kind, const QString& title, const QString& proposed,
                     const QString& filter);
  // A save dialog proposing ProposedPath(ext); adds ".ext" when the chosen name lacks it.
  QString ChooseSavePath(const QString& title, const QString& ext, const QString& filter);
  bool ExportModel(const QString& kind, const QString& path, QString* error);  // ply|colmap|json
  // Renders the whole window to a PNG.
  bool SaveScreenshot(const QString& path, QString* error);

  // The open model. Edits go through the undo stack, whose commands apply them here.
  const Model& model() const { return model_; }
  bool has_model() const { return has_model_; }
  QUndoStack* undo_stack() const { return undo_; }
  // Undo stack moves so far (edits, undo, redo, clear): a build asks again at its end when the
  // model was edited while it ran.
  quint64 edits() const { return edits_; }
  // Replaces the grasp list / the whole model (the undo commands).
  void SetGraspsInternal(const std::vector<Grasp>& grasps);
  void SetModelInternal(const Model& model, bool reset_view);
  // An undo step changed the model: unsaved, autosaved, in the title.
  void ModelEdited();
  // A finished build's model replaces the open one (after MaybeSaveChanges when `ask`); false
  // when that was cancelled.
  bool TakeBuiltModel(const Model& model, bool ask);
  // The build panel's end of a build: emits buildFinished.
  void BuildEnded(bool ok, const QString& message);

  // The catch policy (studio_common.h): runs `body`, a std::exception goes to Fail(title, ...).
  void Guard(const QString& title, const std::function<void()>& body);
  // Log line (and status bar); Fail also shows a message box when show_dialogs is on.
  void Log(const QString& text);
  void Fail(const QString& title, const QString& message, bool log = true);
  // "No model open" in the status bar, the log and (show_dialogs) a message box.
  void SayNoModel(const QString& action);
  // Processes events while `busy()` holds; false on timeout.
  bool ProcessEventsWhile(const std::function<bool()>& busy, int timeout_ms);
  void RenderView();

  // The panels.
  ViewPanel* view_panel() const { return view_panel_; }
  CapturePanel* capture_panel() const { return capture_panel_; }
  BuildPanel* build_panel() const { return build_panel_; }
  GraspPanel* grasp_panel() const { return grasp_panel_; }
  VerifyPanel* verify_panel() const { return verify_panel_; }
  Session* session() const { return session_; }
  QTabWidget* tabs() const { return tabs_; }
  QMenu* recent_menu() const { return recent_menu_; }

  // Shorthands into the panels (their headers say what each does).
  ModelScene* scene() const;
  QVTKOpenGLNativeWidget* view() const;
  const std::vector<std::string>& frame_names() const;
  bool StartBuild(QString* error);
  void CancelBuild();
  bool building() const;
  bool WaitForBuild(int timeout_ms);
  const QString& last_build_message() const;
  OptionsForm* build_form() const;
  QPlainTextEdit* build_log() const;
  QProgressBar* stage_bar() const;
  void SetPlaceGraspMode(bool on);
  int PlaceGraspAt(const QPoint& widget_pos);
  void ShowCropBox(bool on);
  vtkBoxWidget2* crop_widget() const;
  bool ApplyCrop(QString* error);
  bool CropEdit(const Eigen::Vector3d& min_in_object, const Eigen::Vector3d& max_in_object,
                QString* error);
  void SetShowCoverage(bool on);
  // The 3D view's point colouring: 0 image colour, 1 observation count, 2 precision (sigma).
  void SetColoring(int index);
  QAction* coverage_action() const;
  QLabel* quality_panel() const;
  bool AddGraspEdit(const Grasp& grasp, QString* error);
  bool ReplaceGraspEdit(int index, const Grasp& grasp, QString* error);
  bool RemoveGraspEdit(int index);
  int selected_grasp() const;
  GraspHandle* grasp_handle() const;
  QTableWidget* grasp_table() const;
  bool SuggestGraspsNow(QString* error);
  const std::vector<GraspSuggestion>& suggestions() const;
  bool AcceptSuggestion(int index, QString* error);
  double gripper_max_opening_m() const;
  bool StartVerify(const QString& capture_path, QString* error);
  bool WaitForVerify(int timeout_ms);
  int verify_frames() const;
  int verify_found() const;
  OptionsForm* verify_form() const;
  const DetectorOptions& verify_detector_options() const;
  QString autosave_path() const;
  QStringList recent_files() const;

 signals:
  void buildFinished(bool ok, const QString& message);

 protected:
  void closeEvent(QCloseEvent* event) override;
  void dragEnterEvent(QDragEnterEvent* event) override;
  void dropEvent(QDropEvent* event) override;

 private:
  void BuildMenus();
  void WriteAutosave();
  void OfferAutosave();
  void UpdateTitle();
  void ShowHelp(const QString& title, const QString& text);

  StudioSettings settings_;
  QUndoStack* undo_ = nullptr;
  QSplitter* splitter_ = nullptr;   // The 3D view | the tabs.
  QList<int> sizes_before_verify_;  // The Verify tab widens the tabs; leaving it restores these.
  QTabWidget* tabs_ = nullptr;
  QMenu* recent_menu_ = nullptr;
  Session* session_ = nullptr;
  ViewPanel* view_panel_ = nullptr;
  CapturePanel* capture_panel_ = nullptr;
  BuildPanel* build_panel_ = nullptr;
  GraspPanel* grasp_panel_ = nullptr;
  VerifyPanel* verify_panel_ = nullptr;

  Model model_;
  bool has_model_ = false;
  QString model_path_;
  bool dirty_ = false;
  quint64 edits_ = 0;
};

}  // namespace aerograsp
