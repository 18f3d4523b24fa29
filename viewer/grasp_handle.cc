#include "viewer/grasp_handle.h"

#include <algorithm>

#include <vtkActor.h>
#include <vtkCellArray.h>
#include <vtkCommand.h>
#include <vtkHandleWidget.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindowInteractor.h>
#include <vtkRenderer.h>
#include <vtkSphereHandleRepresentation.h>

#include "io/error.h"
#include "modeling/grasp/grasp.h"

namespace aerograsp {
namespace {

class FunctionCommand : public vtkCommand {
 public:
  static FunctionCommand* New() { return new FunctionCommand; }
  void Execute(vtkObject*, unsigned long event, void*) override {
    if (function) function(event);
  }
  std::function<void(unsigned long)> function;
};

vtkSmartPointer<vtkSphereHandleRepresentation> MakeRep(double r, double g, double b) {
  auto rep = vtkSmartPointer<vtkSphereHandleRepresentation>::New();
  rep->SetHandleSize(16);  // Pixels.
  rep->GetProperty()->SetColor(r, g, b);
  rep->GetSelectedProperty()->SetColor(std::min(1.0, r + 0.4), std::min(1.0, g + 0.4),
                                       std::min(1.0, b + 0.4));
  return rep;
}

void SetPosition(vtkSphereHandleRepresentation* rep, const Eigen::Vector3d& p) {
  double xyz[3] = {p.x(), p.y(), p.z()};
  rep->SetWorldPosition(xyz);
}

}  // namespace

GraspHandle::GraspHandle(vtkRenderer* renderer, vtkRenderWindowInteractor* interactor)
    : renderer_(renderer) {
  approach_rep_ = MakeRep(0.25, 0.45, 1.0);
  closing_rep_ = MakeRep(1.0, 0.25, 0.25);
  approach_widget_ = vtkSmartPointer<vtkHandleWidget>::New();
  closing_widget_ = vtkSmartPointer<vtkHandleWidget>::New();
  const std::pair<vtkHandleWidget*, vtkSphereHandleRepresentation*> pairs[2] = {
      {approach_widget_, approach_rep_}, {closing_widget_, closing_rep_}};
  for (const auto& [widget, rep] : pairs) {
    widget->SetInteractor(interactor);
    widget->SetRepresentation(rep);
    widget->SetCurrentRenderer(renderer_);
    widget->AllowHandleResizeOff();
    widget->EnableAxisConstraintOff();
  }
  for (Part part : {Part::kApproach, Part::kClosing}) {
    auto command = vtkSmartPointer<FunctionCommand>::New();
    command->function = [this, part](unsigned long event) { OnEvent(part, event); };
    vtkHandleWidget* widget = part == Part::kApproach ? approach_widget_ : closing_widget_;
    for (unsigned long e : {vtkCommand::StartInteractionEvent, vtkCommand::InteractionEvent,
                            vtkCommand::EndInteractionEvent}) {
      widget->AddObserver(e, command);
    }
    (part == Part::kApproach ? approach_observer_ : closing_observer_) = command;
  }

  guides_ = vtkSmartPointer<vtkPolyData>::New();
  auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
  mapper->SetInputData(guides_);
  guides_actor_ = vtkSmartPointer<vtkActor>::New();
  guides_actor_->SetMapper(mapper);
  guides_actor_->GetProperty()->SetColor(0.95, 0.95, 0.95);
  guides_actor_->GetProperty()->SetLineWidth(2);
  guides_actor_->GetProperty()->SetLineStipplePattern(0xF0F0);
  guides_actor_->PickableOff();
  guides_actor_->VisibilityOff();
  renderer_->AddActor(guides_actor_);
}

GraspHandle::~GraspHandle() {
  approach_widget_->SetEnabled(0);
  closing_widget_->SetEnabled(0);
  approach_widget_->RemoveAllObservers();
  closing_widget_->RemoveAllObservers();
  renderer_->RemoveActor(guides_actor_);
}

Eigen::Vector3d GraspHandle::ApproachHandlePoint(const Grasp& g) {
  return g.position_in_object - std::max(g.approach_distance_m, 0.06) * g.approach_in_object;
}

Eigen::Vector3d GraspHandle::ClosingHandlePoint(const Grasp& g) {
  return g.position_in_object + (0.5 * g.opening_width_m + 0.035) * g.closing_in_object;
}

Eigen::Vector3d GraspHandle::HandlePosition(Part part) const {
  double p[3] = {0, 0, 0};
  (part == Part::kClosing ? closing_rep_ : approach_rep_)->GetWorldPosition(p);
  return Eigen::Vector3d(p[0], p[1], p[2]);
}

void GraspHandle::Show(const Grasp& grasp) {
  grasp_ = live_ = grasp;
  SetPosition(approach_rep_, ApproachHandlePoint(grasp));
  SetPosition(closing_rep_, ClosingHandlePoint(grasp));
  // The renderer may have been cleared (ModelScene::SetModel).
  if (!renderer_->HasViewProp(guides_actor_)) renderer_->AddActor(guides_actor_);
  if (visible_) {
    for (vtkSphereHandleRepresentation* rep : {approach_rep_.Get(), closing_rep_.Get()}) {
      if (!renderer_->HasViewProp(rep)) renderer_->AddViewProp(rep);
    }
  }
  UpdateGuides(grasp);
  guides_actor_->VisibilityOn();
  if (!visible_) {
    approach_widget_->SetEnabled(1);
    closing_widget_->SetEnabled(1);
  }
  visible_ = true;
}

void GraspHandle::Hide() {
  if (!visible_) return;
  approach_widget_->SetEnabled(0);
  closing_widget_->SetEnabled(0);
  guides_actor_->VisibilityOff();
  visible_ = false;
  dragging_ = Part::kNone;
}

Grasp GraspHandle::Aimed(Part part) const {
  const Eigen::Vector3d p = HandlePosition(part);
  return part == Part::kApproach ? AimGraspApproach(grasp_, p) : AimGraspClosing(grasp_, p);
}

void GraspHandle::UpdateGuides(const Grasp& g) {
  auto points = vtkSmartPointer<vtkPoints>::New();
  points->InsertNextPoint(g.position_in_object.data());
  points->InsertNextPoint(ApproachHandlePoint(g).data());
  points->InsertNextPoint(ClosingHandlePoint(g).data());
  auto lines = vtkSmartPointer<vtkCellArray>::New();
  const vtkIdType a[2] = {0, 1}, c[2] = {0, 2};
  lines->InsertNextCell(2, a);
  lines->InsertNextCell(2, c);
  guides_->SetPoints(points);
  guides_->SetLines(lines);
  guides_->Modified();
}

void GraspHandle::OnEvent(Part part, unsigned long event) {
  if (event == vtkCommand::StartInteractionEvent) {
    dragging_ = part;
    live_ = grasp_;
    return;
  }
  if (dragging_ != part) return;
  try {
    live_ = Aimed(part);
  } catch (const Error&) {
    // The handle passed through the grasp position: keep the last valid orientation.
  }
  if (event == vtkCommand::InteractionEvent) {
    // The other handle follows the new axes; the dragged one stays under the cursor.
    if (part == Part::kApproach) {
      SetPosition(closing_rep_, ClosingHandlePoint(live_));
    } else {
      SetPosition(approach_rep_, ApproachHandlePoint(live_));
    }
    UpdateGuides(live_);
    if (on_drag) on_drag(live_);
    return;
  }
  if (event == vtkCommand::EndInteractionEvent) {
    dragging_ = Part::kNone;
    const Grasp before = grasp_, after = live_;
    Show(after);
    if (on_release) on_release(before, after);
  }
}

}  // namespace aerograsp
