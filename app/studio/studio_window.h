// aerograsp-studio's main window: import a stereo capture, build the model, place grasps in the 3D
// view, check the model against a test capture and export it for the drone.
//
// Layout: the 3D view (viewer/scene.h in a QVTKOpenGLNativeWidget) in the centre with a toolbar
// (colouring, point size, cameras, plane, coverage sphere, reset view, place-grasp mode, crop
// box; each with a tooltip, the switches always saying what is drawn, Apply crop enabled only
// while the box is shown) and, below it, the quality panel: the model's quality report
// (modeling/quality.h BuildQuality::Summary, the verdict coloured, PARTIAL models flagged) or, for
// a model written before builds stored one, a line saying there is none. The toolbar's "Coverage
// sphere" draws the report's sphere of viewing directions around the model
// (viewer/coverage_sphere.h); it is off at start and, like the other view switches, not kept
// between sessions. On the right a tab widget:
//   Capture  frame thumbnails, the rectified pair of the selected frame with its stable stereo
//            features (modeling/runtime/stereo_features.h), the calibration summary; a capture
//            that cannot be opened shows Capture::Open's message (the command line's).
//   Build    the form of every `aerograsp build` option generated from BuildOptions::Register
//            (options_form.h) under the Build/Cancel buttons, a progress bar per stage in an area
//            of fixed height (nothing moves while a build runs; a cancelled or failed stage says
//            so) and the log, which ends with the build summary in words (app/build_summary.h).
//            The build runs in a worker thread; Cancel calls Progress::RequestCancel.
//   Grasps   the model's grasps as an editable table (name, position, approach, closing, opening;
//            edits are checked with MakeGrasp, openings against the gripper's largest; a moved,
//            turned or resized grasp loses its suggestion score), delete, and the suggestions
//            (modeling/grasp) with their scores, each accepted with one click (it then leaves the
//            list). The selected grasp carries an
//            orientation handle in the 3D view (viewer/grasp_handle.h): drag the blue sphere to
//            aim the approach axis, the red one to turn the closing axis; the gripper follows
//            live and the release is one undo step.
//   Verify   a test capture run through the online detector (modeling/runtime/detector.h) in a
//            worker thread, with the form of every `aerograsp detect` option generated from
//            Capture/Detector/StereoMatch/ArmOptions::Register (the command's own registration):
//            each frame with its Figure-6 overlay, x/y/z of the pose over the frames, inliers and
//            timing per frame, and the detection rate.
// Menus: File (open, recent, save, export), Edit (undo/redo), Build (Ctrl+B), Help (workflow,
// shortcuts, about).
// Every grasp edit (place, table edit, drag, rename, delete, accept, crop) is one QUndoCommand;
// after each edit the model is autosaved (autosave_path()) and offered back at the next start
// when the studio ended without saving. Replacing an edited model (Build, Open, Open recent, a
// drop, Quit) first asks "Save changes to X?" with Save / Discard / Cancel (MaybeSaveChanges).
// File dialogs propose `<model name>.<ext>` beside the model (or beside the capture of a new
// build) and add the extension when it is missing. Recent files live in QSettings under
// StudioSettings::settings_organization / settings_application. Slots catch std::exception
// (library errors, OpenCV's included) and show the message.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <QMainWindow>
#include <QPointer>
#include <QString>
#include <QStringList>

#include "io/capture.h"
#include "io/model.h"
#include "modeling/build.h"
#include "modeling/grasp/grasp.h"
#include "modeling/runtime/detector.h"

class QLabel;
class QListWidget;
class QPlainTextEdit;
class QProgressBar;
class QPushButton;
class QTabWidget;
class QTableWidget;
class QUndoStack;
class QVBoxLayout;
class QVTKOpenGLNativeWidget;
class QComboBox;
class QDoubleSpinBox;
class QAction;
class QMenu;
class vtkBoxWidget2;
class vtkGenericOpenGLRenderWindow;

namespace aerograsp {

class GraspHandle;
class ModelScene;
class OptionsForm;
class QtProgress;
class PosePlot;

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

  // Starts building the open capture with the Build form's options (returns false with a message
  // when there is no capture, a build runs already or the form has a bad value; with an empty
  // message when the question about unsaved edits was cancelled).
  bool StartBuild(QString* error);
  void CancelBuild();
  bool building() const;
  // Waits (processing events) until the build ended; false on timeout.
  bool WaitForBuild(int timeout_ms);
  const QString& last_build_message() const { return last_build_message_; }

  // Place-grasp mode: a left click (without drag) on a model point adds a grasp there.
  void SetPlaceGraspMode(bool on);
  // What a click at widget pixel `pos` of the 3D view does in place mode; returns the grasp index
  // or -1 when no model point is under the cursor.
  int PlaceGraspAt(const QPoint& widget_pos);

  // Grasp edits, each one undo step. `grasp` is checked (MakeGrasp/Validate); errors -> false.
  bool AddGraspEdit(const Grasp& grasp, QString* error);
  bool ReplaceGraspEdit(int index, const Grasp& grasp, QString* error);
  bool RemoveGraspEdit(int index);
  // Selects a grasp (table row, highlighted gripper, orientation handle); -1 = none.
  void SelectGrasp(int index);
  int selected_grasp() const { return selected_grasp_; }
  GraspHandle* grasp_handle() const { return grasp_handle_.get(); }

  // The crop box widget (shown with the toolbar's Crop box) and Apply crop.
  void ShowCropBox(bool on);
  vtkBoxWidget2* crop_widget() const { return box_widget_; }
  bool ApplyCrop(QString* error);
  // Crops the model to the box (object frame), one undo step.
  bool CropEdit(const Eigen::Vector3d& min_in_object, const Eigen::Vector3d& max_in_object,
                QString* error);

  // Grasp suggestions for the current model with the Grasps tab's gripper/friction settings.
  bool SuggestGraspsNow(QString* error);
  const std::vector<GraspSuggestion>& suggestions() const { return suggestions_; }
  bool AcceptSuggestion(int index, QString* error);

  // Runs the detector on a test capture (worker thread) / waits for it.
  bool StartVerify(const QString& capture_path, QString* error);
  bool WaitForVerify(int timeout_ms);
  int verify_frames() const { return static_cast<int>(verify_results_.size()); }
  int verify_found() const;
  OptionsForm* verify_form() const { return verify_form_; }
  // The options the last verification's Detector ran with (Detector::options()).
  const DetectorOptions& verify_detector_options() const { return verify_used_options_; }

  bool SaveModel(const QString& path, QString* error);
  // File > Save: to the model's file, or to a file chosen in the dialog (false with an empty
  // *error when that was cancelled).
  bool SaveCurrent(QString* error);
  // When the model has unsaved edits: "Save changes to X?" Save (then true if saved), Discard
  // (true) or Cancel (false). True when there is nothing to save or ask_unsaved is off.
  bool MaybeSaveChanges();
  // Where a file dialog starts: `<model name>.<ext>` beside the model file, or beside the capture
  // (a new build), else in the home folder.
  QString ProposedPath(const QString& ext) const;
  // The largest grasp opening the Grasps tab's gripper allows, m.
  double gripper_max_opening_m() const;
  bool ExportModel(const QString& kind, const QString& path, QString* error);  // ply|colmap|json

  // Renders the whole window to a PNG.
  bool SaveScreenshot(const QString& path, QString* error);

  const Model& model() const { return model_; }
  bool has_model() const { return has_model_; }
  ModelScene* scene() const { return scene_.get(); }
  QVTKOpenGLNativeWidget* view() const { return view_; }
  QUndoStack* undo_stack() const { return undo_; }
  OptionsForm* build_form() const { return build_form_; }
  QPlainTextEdit* build_log() const { return log_; }
  QProgressBar* stage_bar() const;  // The running (or last) stage's bar.
  QTableWidget* grasp_table() const { return grasp_table_; }
  QTabWidget* tabs() const { return tabs_; }
  const std::vector<std::string>& frame_names() const { return frame_names_; }
  QString autosave_path() const;
  QMenu* recent_menu() const { return recent_menu_; }
  QStringList recent_files() const;
  // Renders the 3D view now.
  void RenderView();

  // The toolbar's "Coverage sphere" switch (also sets the scene's).
  void SetShowCoverage(bool on);
  QAction* coverage_action() const { return coverage_action_; }
  // The quality panel below the 3D view (hidden while there is no model).
  QLabel* quality_panel() const { return quality_panel_; }

  // Replaces the whole grasp list (used by the undo commands).
  void SetGraspsInternal(const std::vector<Grasp>& grasps);
  // Replaces the whole model (crop undo).
  void SetModelInternal(const Model& model, bool reset_view);

 signals:
  void buildFinished(bool ok, const QString& message);
  void verifyFinished(bool ok, const QString& message);

 protected:
  bool eventFilter(QObject* watched, QEvent* event) override;
  void closeEvent(QCloseEvent* event) override;
  void dragEnterEvent(QDragEnterEvent* event) override;
  void dropEvent(QDropEvent* event) override;

 private:
  void BuildMenus();
  QWidget* BuildCaptureTab();
  QWidget* BuildBuildTab();
  QWidget* BuildGraspTab();
  QWidget* BuildVerifyTab();
  void ShowFramePair(int index);
  void RefreshGraspTable();
  void OnGraspCellChanged(int row, int column);
  void RefreshSuggestionTable();
  void OnBuildDone();
  void OnVerifyDone();
  void ShowVerifyFrame(int index);
  void Log(const QString& text);
  void Fail(const QString& title, const QString& message);
  void WriteAutosave();
  void ClearAutosave();
  void OfferAutosave();
  void AddRecent(const QString& path);
  void RemoveRecent(const QString& path);
  void RefreshRecentMenu();
  void UpdateTitle();
  void ToggleCropBox(bool on);
  void ApplyCropBox();
  void UpdateGraspHandle();
  void UpdateQualityPanel();
  QString ChooseFile(const QString& kind, const QString& title, const QString& proposed,
                     const QString& filter);
  // A save dialog proposing ProposedPath(ext); adds ".ext" when the chosen name lacks it.
  QString ChooseSavePath(const QString& title, const QString& ext, const QString& filter);
  QString ProposedDir() const;
  // "No model open" in the status bar, the log and (show_dialogs) a message box.
  void SayNoModel(const QString& action);
  // Refuses an opening wider than the gripper's (message in *error).
  bool CheckOpening(const Grasp& grasp, QString* error) const;
  void ShowHelp(const QString& title, const QString& text);

  StudioSettings settings_;
  std::unique_ptr<ModelScene> scene_;
  QVTKOpenGLNativeWidget* view_ = nullptr;
  vtkGenericOpenGLRenderWindow* render_window_ = nullptr;
  vtkBoxWidget2* box_widget_ = nullptr;
  QTabWidget* tabs_ = nullptr;
  QUndoStack* undo_ = nullptr;

  // Capture tab.
  QListWidget* thumbnails_ = nullptr;
  QLabel* pair_view_ = nullptr;
  QLabel* pair_caption_ = nullptr;
  QPlainTextEdit* calibration_text_ = nullptr;
  // Build tab.
  OptionsForm* build_form_ = nullptr;
  QPushButton* build_button_ = nullptr;
  QPushButton* cancel_button_ = nullptr;
  QVBoxLayout* stage_layout_ = nullptr;
  QPlainTextEdit* log_ = nullptr;
  // Grasps tab.
  QTableWidget* grasp_table_ = nullptr;
  QTableWidget* suggestion_table_ = nullptr;
  QDoubleSpinBox* gripper_width_ = nullptr;
  QDoubleSpinBox* friction_ = nullptr;
  QDoubleSpinBox* new_grasp_width_ = nullptr;
  bool filling_table_ = false;
  // Verify tab.
  QListWidget* verify_list_ = nullptr;
  QLabel* verify_view_ = nullptr;
  QLabel* verify_stats_ = nullptr;
  PosePlot* pose_plot_ = nullptr;
  // Menus.
  QMenu* recent_menu_ = nullptr;
  QAction* place_action_ = nullptr;
  QAction* crop_action_ = nullptr;
  QAction* orient_action_ = nullptr;
  QAction* coverage_action_ = nullptr;
  QAction* cameras_action_ = nullptr;
  QAction* plane_action_ = nullptr;
  QAction* apply_crop_action_ = nullptr;
  QLabel* quality_panel_ = nullptr;
  std::unique_ptr<GraspHandle> grasp_handle_;

  std::unique_ptr<Capture> capture_;
  std::vector<std::string> frame_names_;
  BuildOptions build_options_;
  std::unique_ptr<OptionRegistry> build_registry_;
  Model model_;
  bool has_model_ = false;
  QString model_path_;
  bool dirty_ = false;
  quint64 edits_ = 0;                 // Undo stack moves (edits, undo, redo, clear).
  quint64 edits_at_build_start_ = 0;  // A build asks again at its end when the model was edited.
  int selected_grasp_ = -1;
  std::vector<GraspSuggestion> suggestions_;
  GraspSuggestOptions suggest_options_;

  struct Worker;
  std::unique_ptr<Worker> build_worker_;
  QtProgress* build_progress_ = nullptr;  // The running build's; deleted when it ends.
  QPointer<QProgressBar> stage_bar_;      // The running (or last) stage's bar.
  QString last_build_message_;

  struct VerifyFrame {
    std::string name;
    Detection detection;
    double total_ms = 0;
  };
  std::unique_ptr<Worker> verify_worker_;
  std::vector<VerifyFrame> verify_results_;
  std::unique_ptr<Capture> verify_capture_;
  std::unique_ptr<RectifiedStereo> verify_rectified_;
  QString verify_message_;
  OptionsForm* verify_form_ = nullptr;
  CaptureOptions verify_capture_options_;
  DetectorOptions verify_detector_;
  StereoMatchOptions verify_stereo_;
  ArmOptions verify_arm_;
  std::unique_ptr<OptionRegistry> verify_registry_;
  DetectorOptions verify_used_options_;

  QPoint press_pos_;
  bool press_active_ = false;
};

}  // namespace aerograsp
