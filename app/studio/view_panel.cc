#include "app/studio/view_panel.h"

#include <QVTKOpenGLNativeWidget.h>
#include <vtkBoxRepresentation.h>
#include <vtkBoxWidget2.h>
#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkInteractorStyleTrackballCamera.h>
#include <vtkRenderWindowInteractor.h>
#include <vtkRenderer.h>
#include <QAction>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QLabel>
#include <QMouseEvent>
#include <QStatusBar>
#include <QToolBar>
#include <QUndoCommand>
#include <QUndoStack>
#include <QVBoxLayout>

#include "app/studio/grasp_panel.h"
#include "app/studio/studio_common.h"
#include "app/studio/studio_window.h"
#include "modeling/quality.h"
#include "viewer/scene.h"

namespace aerograsp {
namespace {

// One undo step: the whole model before and after (a crop).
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

}  // namespace

ViewPanel::ViewPanel(StudioWindow* window, QWidget* parent)
    : QWidget(parent), window_(window), scene_(std::make_unique<ModelScene>()) {
  view_ = new QVTKOpenGLNativeWidget(this);
  auto render_window = vtkSmartPointer<vtkGenericOpenGLRenderWindow>::New();
  view_->setRenderWindow(render_window);
  render_window_ = render_window;
  render_window_->AddRenderer(scene_->renderer());
  auto style = vtkSmartPointer<vtkInteractorStyleTrackballCamera>::New();
  view_->interactor()->SetInteractorStyle(style);
  view_->installEventFilter(this);
  view_->setMinimumSize(400, 300);

  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(0, 0, 0, 0);
  layout->setSpacing(0);
  layout->addWidget(view_, 1);
  quality_panel_ = new QLabel(this);
  quality_panel_->setTextFormat(Qt::RichText);
  quality_panel_->setWordWrap(true);
  quality_panel_->setTextInteractionFlags(Qt::TextSelectableByMouse);
  quality_panel_->setStyleSheet("QLabel { background: #1b1c21; color: #dcdcdc; padding: 5px; }");
  quality_panel_->hide();
  layout->addWidget(quality_panel_);
}

ViewPanel::~ViewPanel() {
  if (box_widget_) box_widget_->Delete();
}

void ViewPanel::AddToolbar(QToolBar* bar) {
  bar->addAction("Reset view", this,
                 [this] {
                   scene_->ResetView();
                   RenderView();
                 })
      ->setToolTip("Look at the whole model again from the front, above");
  auto* coloring = coloring_ = new QComboBox(bar);
  coloring->addItems({"image colour", "observation count", "precision (sigma)"});
  coloring->setToolTip(
      "Colour the model points by their image colour, by observation count, or by their position "
      "standard deviation (blue precise, red uncertain)");
  connect(coloring, QOverload<int>::of(&QComboBox::currentIndexChanged), this, [this](int i) {
    scene_->SetColoring(i == 0   ? PointColoring::kImage
                        : i == 1 ? PointColoring::kObservations
                                 : PointColoring::kPrecision);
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
    if (on && window_->has_model() && !scene_->has_coverage())
      window_->statusBar()->showMessage("this model has no quality report: no coverage sphere",
                                        6000);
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
  connect(crop_action_, &QAction::toggled, this,
          [this](bool on) { window_->Guard("Crop", [&] { ToggleCropBox(on); }); });
  apply_crop_action_ = bar->addAction("Apply crop", this, [this] {
    window_->Guard("Crop", [&] {
      QString error;
      if (!ApplyCrop(&error)) window_->Fail("Crop", error);
    });
  });
  apply_crop_action_->setToolTip("Keep only the model points inside the crop box (one undo step)");
  apply_crop_action_->setEnabled(false);  // Until the crop box is shown.
  orient_action_ = bar->addAction("Orient handle");
  orient_action_->setCheckable(true);
  orient_action_->setChecked(true);
  orient_action_->setToolTip(
      "Handles on the selected grasp: drag the blue sphere to aim the approach axis, the red one "
      "to turn the closing axis");
  connect(orient_action_, &QAction::toggled, this, [this](bool) {
    window_->grasp_panel()->UpdateGraspHandle();
    RenderView();
  });
}

bool ViewPanel::orient_handle_on() const { return orient_action_ && orient_action_->isChecked(); }

void ViewPanel::RenderView() {
  if (render_window_) render_window_->Render();
  view_->update();
}

void ViewPanel::ShowModel(const Model& model, bool reset_view) {
  scene_->SetModel(model);
  // The toolbar switches say what is drawn: a new model follows them.
  scene_->SetShowCameras(!cameras_action_ || cameras_action_->isChecked());
  scene_->SetShowPlane(!plane_action_ || plane_action_->isChecked());
  if (reset_view) scene_->ResetView();
  UpdateQualityPanel();
}

void ViewPanel::SetShowCoverage(bool on) {
  if (coverage_action_->isChecked() != on) {
    coverage_action_->setChecked(on);  // Its toggled handler updates the scene.
  } else {
    scene_->SetShowCoverage(on);
  }
}

void ViewPanel::SetColoring(int index) { coloring_->setCurrentIndex(index); }

void ViewPanel::UpdateQualityPanel() {
  if (!window_->has_model()) {
    quality_panel_->hide();
    return;
  }
  quality_panel_->show();
  const Model& model = window_->model();
  if (!model.statistics.is_object() || !model.statistics.contains("quality")) {
    quality_panel_->setText(
        "<i>No quality report in this model (it was written before builds stored one): no "
        "coverage sphere to show. Rebuild it to get one.</i>");
    return;
  }
  const BuildQuality q = BuildQuality::FromJson(model.statistics["quality"]);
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

void ViewPanel::SetPlaceGraspMode(bool on) {
  if (place_action_ && place_action_->isChecked() != on) place_action_->setChecked(on);
  window_->statusBar()->showMessage(on ? "Click a model point to place a grasp" : "", 5000);
}

bool ViewPanel::eventFilter(QObject* watched, QEvent* event) {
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
        window_->Guard("Place grasp", [&] { PlaceGraspAt(m->pos()); });
      }
      press_active_ = false;
    }
  }
  return QWidget::eventFilter(watched, event);
}

int ViewPanel::PlaceGraspAt(const QPoint& pos) {
  if (!window_->has_model()) return -1;
  const double ratio = view_->devicePixelRatioF();
  const int* size = render_window_->GetSize();
  const double x = pos.x() * ratio;
  const double y = size[1] - 1 - pos.y() * ratio;
  const int point = scene_->PickPoint(x, y);
  if (point < 0) {
    window_->statusBar()->showMessage("no model point under the cursor", 4000);
    return -1;
  }
  const Eigen::Vector3d p = window_->model().points_in_object[point].cast<double>();
  QString error;
  if (!window_->grasp_panel()->PlaceGrasp(p, &error)) {
    window_->Log(error);
    return -1;
  }
  const Grasp& g = window_->model().grasps.back();
  window_->Log(QString("placed %1 at model point %2 (%3) mm")
                   .arg(QString::fromStdString(g.name))
                   .arg(point)
                   .arg(Vec3Text(p, 1000, 1)));
  return static_cast<int>(window_->model().grasps.size()) - 1;
}

bool ViewPanel::CropEdit(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, QString* error) {
  if (!window_->has_model()) {
    *error = "no model";
    return false;
  }
  const Model& before = window_->model();
  Model after = before;
  size_t removed = 0;
  if (!CatchInto(error, [&] { removed = CropModelToBox(&after, lo, hi); })) return false;
  window_->Log(QString("crop removed %1 of %2 points").arg(removed).arg(before.num_points()));
  window_->undo_stack()->push(new ModelCommand(window_, before, after, "crop"));
  window_->ModelEdited();
  return true;
}

void ViewPanel::ToggleCropBox(bool on) {
  if (!box_widget_) {
    box_widget_ = vtkBoxWidget2::New();
    auto rep = vtkSmartPointer<vtkBoxRepresentation>::New();
    box_widget_->SetRepresentation(rep);
    box_widget_->SetInteractor(view_->interactor());
    box_widget_->RotationEnabledOff();
  }
  const bool has_model = window_->has_model();
  if (on && has_model) {
    const Model& m = window_->model();
    double bounds[6] = {m.bbox_min_in_object.x(), m.bbox_max_in_object.x(),
                        m.bbox_min_in_object.y(), m.bbox_max_in_object.y(),
                        m.bbox_min_in_object.z(), m.bbox_max_in_object.z()};
    auto* rep = static_cast<vtkBoxRepresentation*>(box_widget_->GetRepresentation());
    rep->SetPlaceFactor(1.05);
    rep->PlaceWidget(bounds);
  }
  box_widget_->SetEnabled(on && has_model ? 1 : 0);
  apply_crop_action_->setEnabled(on && has_model);
  if (on && !has_model) {
    crop_action_->setChecked(false);
    window_->SayNoModel("crop");
  }
  RenderView();
}

void ViewPanel::ShowCropBox(bool on) { crop_action_->setChecked(on); }

bool ViewPanel::ApplyCrop(QString* error) {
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

}  // namespace aerograsp
