#include "app/studio/grasp_panel.h"

#include <cmath>

#include <QVTKOpenGLNativeWidget.h>
#include <Eigen/Geometry>
#include <QDoubleSpinBox>
#include <QFormLayout>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QPushButton>
#include <QStatusBar>
#include <QTableWidget>
#include <QUndoCommand>
#include <QUndoStack>
#include <QVBoxLayout>

#include "app/studio/options_form.h"
#include "app/studio/studio_common.h"
#include "app/studio/studio_window.h"
#include "app/studio/view_panel.h"
#include "viewer/grasp_handle.h"
#include "viewer/scene.h"

namespace aerograsp {
namespace {

// One undo step: the whole grasp list before and after.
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

enum GraspColumn { kName, kPosition, kApproach, kClosing, kOpening, kQuality, kNumColumns };

}  // namespace

GraspPanel::GraspPanel(StudioWindow* window, QWidget* parent) : QWidget(parent), window_(window) {
  options_.Register(&registry_);
  ModelScene* scene = window_->scene();
  handle_ = std::make_unique<GraspHandle>(scene->renderer(), window_->view()->interactor());
  handle_->on_drag = [this](const Grasp& live) {
    const std::vector<Grasp>& current = window_->model().grasps;
    if (selected_ < 0 || selected_ >= static_cast<int>(current.size())) return;
    std::vector<Grasp> grasps = current;
    grasps[selected_] = live;
    window_->scene()->SetGrasps(grasps, selected_, options_.gripper);
    window_->statusBar()->showMessage(QString("%1: approach %2, closing %3")
                                          .arg(QString::fromStdString(live.name))
                                          .arg(Vec3Text(live.approach_in_object, 1, 3))
                                          .arg(Vec3Text(live.closing_in_object, 1, 3)));
  };
  handle_->on_release = [this](const Grasp& before, const Grasp& after) {
    window_->Guard("orient", [&] {
      if (selected_ < 0 || selected_ >= static_cast<int>(window_->model().grasps.size())) return;
      if (after.approach_in_object == before.approach_in_object &&
          after.closing_in_object == before.closing_in_object) {
        return;
      }
      QString error;
      Grasp turned = after;
      turned.quality = Rescore(turned);  // The score was for the axes before the drag.
      if (!ReplaceGraspEdit(selected_, turned, &error)) {
        window_->Log("orient: " + error);
        GraspsChanged();
      }
    });
  };

  auto* layout = new QVBoxLayout(this);
  layout->addWidget(new QLabel("Grasps (double-click a cell to edit; mm for positions)", this));
  table_ = new QTableWidget(0, kNumColumns, this);
  table_->setHorizontalHeaderLabels(
      {"name", "position mm", "approach", "closing", "opening mm", "quality"});
  table_->horizontalHeader()->setSectionResizeMode(QHeaderView::Stretch);
  table_->setSelectionBehavior(QAbstractItemView::SelectRows);
  connect(table_, &QTableWidget::cellChanged, this,
          [this](int r, int c) { window_->Guard("Grasp edit", [&] { OnCellChanged(r, c); }); });
  connect(table_, &QTableWidget::currentCellChanged, this, [this](int row, int, int, int) {
    if (filling_table_ || row == selected_) return;
    window_->Guard("Select grasp", [&] {
      selected_ = row;
      window_->scene()->SetGrasps(window_->model().grasps, selected_, options_.gripper);
      UpdateGraspHandle();
      window_->RenderView();
    });
  });
  layout->addWidget(table_, 2);
  auto* edit_row = new QHBoxLayout;
  auto* remove = new QPushButton("Delete", this);
  connect(remove, &QPushButton::clicked, this,
          [this] { window_->Guard("Delete grasp", [&] { RemoveGraspEdit(selected_); }); });
  auto* from_above = new QPushButton("Approach from above", this);
  auto* rotate = new QPushButton("Turn closing axis 15 deg", this);
  auto* tilt = new QPushButton("Tilt approach 15 deg", this);
  connect(from_above, &QPushButton::clicked, this, [this] { Orient(0); });
  connect(rotate, &QPushButton::clicked, this, [this] { Orient(1); });
  connect(tilt, &QPushButton::clicked, this, [this] { Orient(2); });
  edit_row->addWidget(remove);
  edit_row->addWidget(from_above);
  edit_row->addWidget(rotate);
  edit_row->addWidget(tilt);
  layout->addLayout(edit_row);

  auto* form = new QFormLayout;
  gripper_width_ = MakeOptionSpinBox(*registry_.Find("gripper.max_opening_m"), this);
  friction_ = MakeOptionSpinBox(*registry_.Find("grasp.friction"), this);
  new_grasp_width_ = new QDoubleSpinBox(this);
  new_grasp_width_->setObjectName("placed_opening");
  new_grasp_width_->setDecimals(1);
  new_grasp_width_->setRange(1, gripper_width_->value());  // At most the gripper's opening.
  new_grasp_width_->setValue(80);
  new_grasp_width_->setSuffix(" mm");
  new_grasp_width_->setToolTip("Gripper opening of grasps placed by clicking the 3D view");
  form->addRow("opening of placed grasps", new_grasp_width_);
  form->addRow("gripper max opening", gripper_width_);
  form->addRow("friction mu", friction_);
  connect(gripper_width_, QOverload<double>::of(&QDoubleSpinBox::valueChanged), this,
          [this](double mm) { new_grasp_width_->setMaximum(mm); });
  layout->addLayout(form);
  auto* suggest = new QPushButton("Suggest grasps", this);
  connect(suggest, &QPushButton::clicked, this, [this] {
    window_->Guard("No suggestions", [&] {
      QString error;
      if (!SuggestGraspsNow(&error)) window_->Fail("No suggestions", error);
    });
  });
  layout->addWidget(suggest);
  suggestion_table_ = new QTableWidget(0, 5, this);
  suggestion_table_->setHorizontalHeaderLabels(
      {"score", "width mm", "cone deg", "position mm", ""});
  suggestion_table_->horizontalHeader()->setSectionResizeMode(QHeaderView::Stretch);
  suggestion_table_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  connect(suggestion_table_, &QTableWidget::currentCellChanged, this,
          [this](int row, int, int, int) {
            window_->Guard("Suggestions", [&] {
              std::vector<Grasp> grasps;
              for (const auto& s : suggestions_) grasps.push_back(s.grasp);
              window_->scene()->SetSuggestions(grasps, row, options_.gripper);
              window_->RenderView();
            });
          });
  layout->addWidget(suggestion_table_, 1);
}

GraspPanel::~GraspPanel() = default;

void GraspPanel::Orient(int mode) {
  window_->Guard("Grasp edit", [&] {
    const std::vector<Grasp>& grasps = window_->model().grasps;
    if (selected_ < 0 || selected_ >= static_cast<int>(grasps.size())) return;
    const Grasp& g = grasps[selected_];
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
    Grasp turned = MakeGrasp(g.name, g.position_in_object, a, c.normalized(), g.opening_width_m,
                             g.approach_distance_m);
    turned.quality = Rescore(turned);  // A suggestion's score held for its own axes only.
    QString error;
    if (!ReplaceGraspEdit(selected_, turned, &error)) window_->Fail("Grasp edit", error);
  });
}

double GraspPanel::Rescore(const Grasp& grasp) {
  QString ignored;
  ApplySpinBoxes(&ignored);  // A bad value in a box leaves the option as it was.
  if (window_->model().num_points() < 10) return -1;
  const GraspScore score = ScoreGrasp(window_->model(), grasp, options_);
  return score.total < 0 ? 0.0 : std::clamp(score.total, 0.0, 1.0);
}

bool GraspPanel::ApplySpinBoxes(QString* error) {
  return CatchInto(error, [&] {
    for (const QDoubleSpinBox* box : {gripper_width_, friction_}) {
      const OptionRegistry::Entry* e = registry_.Find(box->objectName().toStdString());
      OptionRegistry::SetFromText(*e, OptionSpinBoxText(*e, box));
    }
  });
}

double GraspPanel::gripper_max_opening_m() const {
  return gripper_width_->value() / OptionDisplayScale(*registry_.Find("gripper.max_opening_m"));
}

bool GraspPanel::CheckOpening(const Grasp& grasp, QString* error) const {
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

bool GraspPanel::AddGraspEdit(const Grasp& grasp, QString* error) {
  if (!CheckOpening(grasp, error)) return false;
  const std::vector<Grasp>& before = window_->model().grasps;
  Model check;
  check.grasps = before;
  if (!CatchInto(error, [&] { AddGrasp(&check, grasp); })) return false;
  std::vector<Grasp> after = before;
  after.push_back(grasp);
  selected_ = static_cast<int>(after.size()) - 1;
  window_->undo_stack()->push(new GraspListCommand(
      window_, before, after, "add grasp " + QString::fromStdString(grasp.name)));
  return true;
}

bool GraspPanel::ReplaceGraspEdit(int index, const Grasp& grasp, QString* error) {
  const std::vector<Grasp>& before = window_->model().grasps;
  if (index < 0 || index >= static_cast<int>(before.size())) {
    *error = "no such grasp";
    return false;
  }
  if (!CatchInto(error, [&] { grasp.Validate(); })) return false;
  // A grasp read from a file wider than the gripper can still be turned or renamed.
  if (grasp.opening_width_m != before[index].opening_width_m && !CheckOpening(grasp, error)) {
    return false;
  }
  for (size_t i = 0; i < before.size(); ++i) {
    if (static_cast<int>(i) != index && before[i].name == grasp.name) {
      *error = "another grasp is named '" + QString::fromStdString(grasp.name) + "'";
      return false;
    }
  }
  std::vector<Grasp> after = before;
  after[index] = grasp;
  window_->undo_stack()->push(new GraspListCommand(
      window_, before, after, "edit grasp " + QString::fromStdString(grasp.name)));
  return true;
}

bool GraspPanel::RemoveGraspEdit(int index) {
  const std::vector<Grasp>& before = window_->model().grasps;
  if (index < 0 || index >= static_cast<int>(before.size())) return false;
  std::vector<Grasp> after = before;
  const QString name = QString::fromStdString(after[index].name);
  after.erase(after.begin() + index);
  window_->undo_stack()->push(new GraspListCommand(window_, before, after, "delete grasp " + name));
  return true;
}

bool GraspPanel::PlaceGrasp(const Eigen::Vector3d& p, QString* error) {
  Grasp g;
  if (!CatchInto(error, [&] {
        g = MakeGrasp(UniqueGraspName(window_->model(), "grasp"), p, {0, 0, -1}, {1, 0, 0},
                      new_grasp_width_->value() / 1000.0);
      })) {
    return false;
  }
  return AddGraspEdit(g, error);
}

void GraspPanel::GraspsChanged() {
  const std::vector<Grasp>& grasps = window_->model().grasps;
  if (selected_ >= static_cast<int>(grasps.size())) selected_ = static_cast<int>(grasps.size()) - 1;
  window_->scene()->SetGrasps(grasps, selected_, options_.gripper);
  RefreshTable();
  UpdateGraspHandle();
}

void GraspPanel::ModelReplaced() {
  if (selected_ >= static_cast<int>(window_->model().grasps.size())) selected_ = -1;
  GraspsChanged();
}

void GraspPanel::UpdateGraspHandle() {
  const std::vector<Grasp>& grasps = window_->model().grasps;
  const bool show = window_->has_model() && window_->view_panel()->orient_handle_on() &&
                    selected_ >= 0 && selected_ < static_cast<int>(grasps.size());
  if (show) {
    handle_->Show(grasps[selected_]);
  } else {
    handle_->Hide();
  }
}

void GraspPanel::RefreshTable() {
  filling_table_ = true;
  const std::vector<Grasp>& grasps = window_->model().grasps;
  table_->setRowCount(static_cast<int>(grasps.size()));
  for (size_t i = 0; i < grasps.size(); ++i) {
    const Grasp& g = grasps[i];
    const int r = static_cast<int>(i);
    table_->setItem(r, kName, new QTableWidgetItem(QString::fromStdString(g.name)));
    table_->setItem(r, kPosition, new QTableWidgetItem(Vec3Text(g.position_in_object, 1000, 1)));
    table_->setItem(r, kApproach, new QTableWidgetItem(Vec3Text(g.approach_in_object, 1, 3)));
    table_->setItem(r, kClosing, new QTableWidgetItem(Vec3Text(g.closing_in_object, 1, 3)));
    table_->setItem(r, kOpening,
                    new QTableWidgetItem(QString::number(1000 * g.opening_width_m, 'f', 1)));
    auto* quality = new QTableWidgetItem(g.quality < 0 ? "-" : QString::number(g.quality, 'f', 2));
    quality->setFlags(quality->flags() & ~Qt::ItemIsEditable);
    table_->setItem(r, kQuality, quality);
  }
  if (selected_ >= 0 && selected_ < table_->rowCount()) table_->selectRow(selected_);
  filling_table_ = false;
}

void GraspPanel::OnCellChanged(int row, int column) {
  const std::vector<Grasp>& grasps = window_->model().grasps;
  if (filling_table_ || row < 0 || row >= static_cast<int>(grasps.size())) return;
  const Grasp& old = grasps[row];
  const QString text = table_->item(row, column)->text();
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
  Grasp g;
  if (ok && CatchInto(&error, [&] {
        g = MakeGrasp(name, position, approach, closing, opening, old.approach_distance_m);
      })) {
    // A rename keeps the score; a moved, turned or resized grasp is scored again.
    g.quality = column == kName ? old.quality : Rescore(g);
    // Not inside the table's own signal: the edit refills the table.
    QMetaObject::invokeMethod(
        this,
        [this, row, g] {
          window_->Guard("Grasp edit", [&] {
            QString e;
            if (!ReplaceGraspEdit(row, g, &e)) {
              RefreshTable();
              window_->Fail("Grasp edit", e);
            }
          });
        },
        Qt::QueuedConnection);
    return;
  }
  window_->Log("grasp edit: " + error);
  QMetaObject::invokeMethod(
      this, [this] { RefreshTable(); }, Qt::QueuedConnection);
}

bool GraspPanel::SuggestGraspsNow(QString* error) {
  if (!window_->has_model()) {
    *error = "open or build a model first";
    return false;
  }
  if (!ApplySpinBoxes(error)) return false;
  GraspSuggestResult r;
  if (!CatchInto(error, [&] { r = SuggestGrasps(window_->model(), options_); })) return false;
  suggestions_ = r.suggestions;
  window_->Log(QString("%1 suggestion(s): %2 contact candidates, %3 antipodal pairs, %4 below the "
                       "support plane (%5 s)")
                   .arg(r.suggestions.size())
                   .arg(r.contact_candidates)
                   .arg(r.antipodal_pairs)
                   .arg(r.rejected_plane)
                   .arg(r.seconds, 0, 'f', 2));
  RefreshSuggestionTable();
  // The gripper drawn with the grasps is the one suggested for.
  window_->scene()->SetGrasps(window_->model().grasps, selected_, options_.gripper);
  if (suggestions_.empty()) {
    *error =
        "no antipodal pair fits the gripper: the model needs points on opposite sides of the "
        "object (or a wider gripper / higher friction)";
    return false;
  }
  return true;
}

void GraspPanel::ClearSuggestions() {
  suggestions_.clear();
  RefreshSuggestionTable();
}

void GraspPanel::RefreshSuggestionTable() {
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
      window_->Guard("Accept", [&] {
        QString error;
        if (!AcceptSuggestion(r, &error)) window_->Fail("Accept", error);
      });
    });
    suggestion_table_->setCellWidget(r, 4, accept);
  }
  window_->scene()->SetSuggestions(grasps, -1, options_.gripper);
  window_->RenderView();
}

bool GraspPanel::AcceptSuggestion(int index, QString* error) {
  if (index < 0 || index >= static_cast<int>(suggestions_.size())) {
    *error = "no such suggestion";
    return false;
  }
  Grasp g = suggestions_[index].grasp;
  g.name = UniqueGraspName(window_->model(), g.name);
  if (!AddGraspEdit(g, error)) return false;
  // Accepted: now a grasp of the model, drawn as such and no longer offered.
  suggestions_.erase(suggestions_.begin() + index);
  RefreshSuggestionTable();
  return true;
}

}  // namespace aerograsp
