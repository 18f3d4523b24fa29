// The orientation handle of the selected grasp in the 3D view (VTK, no Qt), in the manner of an
// RViz interactive marker: two sphere handles (vtkHandleWidget + vtkSphereHandleRepresentation)
// joined to the grasp position by guide lines.
//   approach handle (blue)  at the pre-grasp stand-off, position - L_a * approach. Dragging it
//                           aims the approach axis from the handle to the grasp position; the
//                           closing axis turns with it by the smallest rotation
//                           (AimGraspApproach, modeling/grasp/grasp.h);
//   closing handle (red)    beside the right finger, position + L_c * closing. Dragging it turns
//                           the closing axis about the approach axis towards the handle
//                           (AimGraspClosing).
// The grasp position and opening never change; the axes stay orthonormal. A handle moves in the
// plane through it parallel to the view plane (VTK's handle translation), and snaps back to its
// place on the new axis when released.
//
// While a handle is dragged, `on_drag` receives the grasp as it would be now (the caller redraws
// the gripper); on release, `on_release` receives the grasp before the drag and after it (the
// caller makes that one undo step). L_a = max(approach_distance_m, 0.06 m) and
// L_c = opening / 2 + 0.035 m.
#pragma once

#include <functional>

#include <vtkSmartPointer.h>
#include <Eigen/Core>

#include "io/model.h"

class vtkActor;
class vtkCommand;
class vtkHandleWidget;
class vtkPolyData;
class vtkRenderer;
class vtkRenderWindowInteractor;
class vtkSphereHandleRepresentation;

namespace aerograsp {

class GraspHandle {
 public:
  enum class Part { kNone, kApproach, kClosing };

  GraspHandle(vtkRenderer* renderer, vtkRenderWindowInteractor* interactor);
  ~GraspHandle();
  GraspHandle(const GraspHandle&) = delete;
  GraspHandle& operator=(const GraspHandle&) = delete;

  // Shows the handle on `grasp` (placing both spheres) / hides it.
  void Show(const Grasp& grasp);
  void Hide();
  bool visible() const { return visible_; }
  // The grasp the handle was last placed on (or is being dragged from).
  const Grasp& grasp() const { return grasp_; }
  // The part being dragged now.
  Part dragging() const { return dragging_; }

  // Where the handles sit for `grasp` (object frame).
  static Eigen::Vector3d ApproachHandlePoint(const Grasp& grasp);
  static Eigen::Vector3d ClosingHandlePoint(const Grasp& grasp);
  // Where a handle's sphere is now (during a drag: under the cursor).
  Eigen::Vector3d HandlePosition(Part part) const;

  std::function<void(const Grasp& live)> on_drag;
  std::function<void(const Grasp& before, const Grasp& after)> on_release;

 private:
  void OnEvent(Part part, unsigned long event);
  Grasp Aimed(Part part) const;
  void UpdateGuides(const Grasp& grasp);

  vtkRenderer* renderer_;
  vtkSmartPointer<vtkHandleWidget> approach_widget_, closing_widget_;
  vtkSmartPointer<vtkSphereHandleRepresentation> approach_rep_, closing_rep_;
  vtkSmartPointer<vtkPolyData> guides_;
  vtkSmartPointer<vtkActor> guides_actor_;
  vtkSmartPointer<vtkCommand> approach_observer_, closing_observer_;
  Grasp grasp_;
  Grasp live_;
  bool visible_ = false;
  Part dragging_ = Part::kNone;
};

}  // namespace aerograsp
