// The Grasps tab and every grasp edit.
//
// The model's grasps as an editable table (name, position mm, approach, closing, opening mm,
// quality); an edit is checked with MakeGrasp and the opening against the gripper's largest; a
// moved, turned or resized grasp loses its suggestion score, a renamed one keeps it. Under the
// table: Delete, Approach from above, Turn closing axis 15 deg, Tilt approach 15 deg; the opening
// of grasps placed by clicking the 3D view; the gripper's largest opening and the friction
// coefficient, spin boxes made from the option registry of `aerograsp grasp suggest`
// (GraspSuggestOptions::Register: the same ranges and help as the command line); and the
// suggestions (modeling/grasp) with their scores, each accepted with one click (it then leaves
// the list). The selected grasp carries an orientation handle in the 3D view
// (viewer/grasp_handle.h): drag the blue sphere to aim the approach axis, the red one to turn the
// closing axis; the gripper follows live and the release is one undo step.
//
// Every edit is one QUndoCommand holding the whole grasp list before and after
// (StudioWindow::SetGraspsInternal applies either).
#pragma once

#include <memory>
#include <vector>

#include <QPoint>
#include <QString>
#include <QWidget>

#include "io/model.h"
#include "io/options.h"
#include "modeling/grasp/grasp.h"

class QDoubleSpinBox;
class QTableWidget;

namespace aerograsp {

class GraspHandle;
class StudioWindow;

class GraspPanel : public QWidget {
 public:
  GraspPanel(StudioWindow* window, QWidget* parent);
  ~GraspPanel() override;

  // Grasp edits, each one undo step. `grasp` is checked (MakeGrasp/Validate, the gripper's
  // opening, a unique name); errors -> false with the message.
  bool AddGraspEdit(const Grasp& grasp, QString* error);
  bool ReplaceGraspEdit(int index, const Grasp& grasp, QString* error);
  bool RemoveGraspEdit(int index);
  // A grasp at `position_in_object` approached from above with the opening for placed grasps.
  bool PlaceGrasp(const Eigen::Vector3d& position_in_object, QString* error);
  int selected_grasp() const { return selected_; }
  GraspHandle* grasp_handle() const { return handle_.get(); }
  QTableWidget* grasp_table() const { return table_; }

  // Suggestions for the model with the tab's gripper and friction.
  bool SuggestGraspsNow(QString* error);
  const std::vector<GraspSuggestion>& suggestions() const { return suggestions_; }
  bool AcceptSuggestion(int index, QString* error);
  void ClearSuggestions();

  // The largest opening the gripper allows, m; the spin boxes' registry entries.
  double gripper_max_opening_m() const;
  const GripperOptions& gripper() const { return options_.gripper; }
  QDoubleSpinBox* gripper_width_box() const { return gripper_width_; }
  QDoubleSpinBox* friction_box() const { return friction_; }
  const OptionRegistry& registry() const { return registry_; }

  // The model's grasps changed (an edit, undo, redo): table, 3D view, handle; the selection
  // stays, or moves to the last grasp when its row went.
  void GraspsChanged();
  // A new model (or a crop of it): as GraspsChanged, but a selection past the grasps is cleared.
  void ModelReplaced();
  // Shows or hides the orientation handle of the selected grasp (the toolbar's switch).
  void UpdateGraspHandle();

 private:
  void RefreshTable();
  void RefreshSuggestionTable();
  void OnCellChanged(int row, int column);
  void Orient(int mode);
  bool CheckOpening(const Grasp& grasp, QString* error) const;
  // The spin boxes into options_ through the registry (its range checks); false with a message.
  bool ApplySpinBoxes(QString* error);
  // `grasp`'s quality as the suggestions score it (ScoreGrasp with the tab's gripper and
  // friction): 0 when it holds nothing, -1 (not scored) on a model of fewer than 10 points.
  double Rescore(const Grasp& grasp);

  StudioWindow* window_;
  GraspSuggestOptions options_;
  OptionRegistry registry_;
  QTableWidget* table_ = nullptr;
  QTableWidget* suggestion_table_ = nullptr;
  QDoubleSpinBox* gripper_width_ = nullptr;
  QDoubleSpinBox* friction_ = nullptr;
  QDoubleSpinBox* new_grasp_width_ = nullptr;
  bool filling_table_ = false;
  int selected_ = -1;
  std::vector<GraspSuggestion> suggestions_;
  std::unique_ptr<GraspHandle> handle_;
};

}  // namespace aerograsp
