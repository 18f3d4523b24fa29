// The 3D view and what belongs to it: the model scene (viewer/scene.h) in a
// QVTKOpenGLNativeWidget, the toolbar of view switches and tools (reset view, colouring, point
// size, cameras, support plane, coverage sphere, place grasp, crop box, apply crop, orient
// handle; each with a tooltip, the switches always saying what is drawn, Apply crop enabled only
// while the box is shown) and, under the view, the quality panel: the model's quality report
// (modeling/quality.h BuildQuality::Summary, the verdict coloured, PARTIAL models flagged) or,
// for a model written before builds stored one, a line saying there is none. The coverage sphere
// is off at start and, like the other switches, not kept between sessions.
//
// Place-grasp mode: a left click (press and release within 4 px) on a model point adds a grasp
// there (GraspPanel::PlaceGrasp). The crop box (vtkBoxWidget2) keeps the points inside it, one
// undo step holding the whole model before and after.
#pragma once

#include <memory>

#include <Eigen/Core>
#include <QPoint>
#include <QString>
#include <QWidget>

#include "io/model.h"

class QAction;
class QComboBox;
class QLabel;
class QToolBar;
class QVTKOpenGLNativeWidget;
class vtkBoxWidget2;
class vtkGenericOpenGLRenderWindow;

namespace aerograsp {

class ModelScene;
class StudioWindow;

class ViewPanel : public QWidget {
 public:
  ViewPanel(StudioWindow* window, QWidget* parent);
  ~ViewPanel() override;

  // Adds the view's actions and widgets to `bar`.
  void AddToolbar(QToolBar* bar);

  // Draws `model` with the toolbar's switches; `reset_view` frames it anew.
  void ShowModel(const Model& model, bool reset_view);
  void RenderView();

  void SetPlaceGraspMode(bool on);
  // What a click at widget pixel `pos` of the 3D view does in place mode; returns the new grasp's
  // index or -1 when no model point is under the cursor.
  int PlaceGraspAt(const QPoint& widget_pos);

  void ShowCropBox(bool on);
  vtkBoxWidget2* crop_widget() const { return box_widget_; }
  bool ApplyCrop(QString* error);
  // Crops the model to the box (object frame), one undo step.
  bool CropEdit(const Eigen::Vector3d& min_in_object, const Eigen::Vector3d& max_in_object,
                QString* error);

  void SetShowCoverage(bool on);
  // 0 image colour, 1 observation count, 2 precision (as the toolbar's box).
  void SetColoring(int index);
  QAction* coverage_action() const { return coverage_action_; }
  QLabel* quality_panel() const { return quality_panel_; }
  void UpdateQualityPanel();
  bool orient_handle_on() const;

  ModelScene* scene() const { return scene_.get(); }
  QVTKOpenGLNativeWidget* view() const { return view_; }

 protected:
  bool eventFilter(QObject* watched, QEvent* event) override;

 private:
  void ToggleCropBox(bool on);

  StudioWindow* window_;
  std::unique_ptr<ModelScene> scene_;
  QVTKOpenGLNativeWidget* view_ = nullptr;
  vtkGenericOpenGLRenderWindow* render_window_ = nullptr;
  vtkBoxWidget2* box_widget_ = nullptr;
  QLabel* quality_panel_ = nullptr;
  QAction* place_action_ = nullptr;
  QAction* crop_action_ = nullptr;
  QAction* apply_crop_action_ = nullptr;
  QAction* orient_action_ = nullptr;
  QAction* coverage_action_ = nullptr;
  QComboBox* coloring_ = nullptr;
  QAction* cameras_action_ = nullptr;
  QAction* plane_action_ = nullptr;
  QPoint press_pos_;
  bool press_active_ = false;
};

}  // namespace aerograsp
