#include "viewer/scene.h"
#include "io/numeric.h"

#include <algorithm>
#include <cmath>

#include <vtkActor.h>
#include <vtkActor2D.h>
#include <vtkAppendPolyData.h>
#include <vtkAxesActor.h>
#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkCoordinate.h>
#include <vtkCubeSource.h>
#include <vtkLabeledDataMapper.h>
#include <vtkLineSource.h>
#include <vtkLookupTable.h>
#include <vtkMatrix4x4.h>
#include <vtkOutlineSource.h>
#include <vtkPlaneSource.h>
#include <vtkPointData.h>
#include <vtkPointPicker.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderer.h>
#include <vtkScalarBarActor.h>
#include <vtkTextProperty.h>
#include <vtkTransform.h>
#include <vtkTransformPolyDataFilter.h>
#include <vtkUnsignedCharArray.h>

#include "io/error.h"
#include "viewer/coverage_sphere.h"

namespace aerograsp {
namespace {

vtkSmartPointer<vtkActor> ActorFor(vtkPolyData* data) {
  auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
  mapper->SetInputData(data);
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  return actor;
}

// Blue (few observations) to red (many), as in a "jet" map.
std::array<uint8_t, 3> CountColor(double t) {
  t = std::clamp(t, 0.0, 1.0);
  const double r = std::clamp(1.5 - std::abs(4 * t - 3), 0.0, 1.0);
  const double g = std::clamp(1.5 - std::abs(4 * t - 2), 0.0, 1.0);
  const double b = std::clamp(1.5 - std::abs(4 * t - 1), 0.0, 1.0);
  return {static_cast<uint8_t>(255 * r), static_cast<uint8_t>(255 * g),
          static_cast<uint8_t>(255 * b)};
}

}  // namespace

ModelScene::ModelScene() {
  renderer_ = vtkSmartPointer<vtkRenderer>::New();
  renderer_->SetBackground(BackgroundBottom().data());
  renderer_->SetBackground2(BackgroundTop().data());
  renderer_->GradientBackgroundOn();
  scale_bar_ = std::make_unique<ScaleBar>();
  scale_bar_->Attach(renderer_);
  observation_legend_ = vtkSmartPointer<vtkScalarBarActor>::New();
  observation_legend_->SetTitle("views per point");
  observation_legend_->SetNumberOfLabels(4);
  observation_legend_->SetMaximumWidthInPixels(90);
  observation_legend_->SetMaximumHeightInPixels(260);
  observation_legend_->SetPosition(0.9, 0.1);
  observation_legend_->GetTitleTextProperty()->SetFontSize(14);
  observation_legend_->GetLabelTextProperty()->SetFontSize(12);
  observation_legend_->PickableOff();
  observation_legend_->SetVisibility(false);
  points_data_ = vtkSmartPointer<vtkPolyData>::New();
  points_actor_ = ActorFor(points_data_);
  points_actor_->GetProperty()->SetPointSize(point_size_);
  points_actor_->GetProperty()->SetRenderPointsAsSpheres(true);
  picker_ = vtkSmartPointer<vtkPointPicker>::New();
  picker_->PickFromListOn();
  picker_->AddPickList(points_actor_);
  picker_->SetTolerance(0.005);
  axes_actor_ = vtkSmartPointer<vtkAxesActor>::New();
  axes_actor_->SetTotalLength(0.05, 0.05, 0.05);
  axes_actor_->AxisLabelsOff();
  axes_actor_->SetConeRadius(0.3);
  axes_actor_->SetShaftTypeToCylinder();
  axes_actor_->SetCylinderRadius(0.02);
  axes_actor_->PickableOff();
}

ModelScene::~ModelScene() = default;

vtkScalarBarActor* ModelScene::observation_legend() const { return observation_legend_.Get(); }

std::array<double, 3> ModelScene::BackgroundBottom() { return {0.44, 0.47, 0.52}; }
std::array<double, 3> ModelScene::BackgroundTop() { return {0.35, 0.38, 0.44}; }

vtkRenderer* ModelScene::renderer() const { return renderer_.Get(); }

void ModelScene::Clear() {
  renderer_->RemoveAllViewProps();
  grasp_actors_.clear();
  drawn_grasps_.clear();
  suggestion_actors_.clear();
  coverage_sphere_ = nullptr;
  coverage_legend_ = nullptr;
  coverage_props_.clear();
  num_points_ = 0;
  num_frustums_ = 0;
  scale_bar_->Attach(renderer_);  // The bar outlives models.
  observation_legend_->SetVisibility(false);
}

void ModelScene::SetModel(const Model& model) {
  Clear();
  auto points = vtkSmartPointer<vtkPoints>::New();
  auto verts = vtkSmartPointer<vtkCellArray>::New();
  for (size_t i = 0; i < model.num_points(); ++i) {
    const Eigen::Vector3f& p = model.points_in_object[i];
    points->InsertNextPoint(p.x(), p.y(), p.z());
    const vtkIdType id = static_cast<vtkIdType>(i);
    verts->InsertNextCell(1, &id);
  }
  points_data_ = vtkSmartPointer<vtkPolyData>::New();
  points_data_->SetPoints(points);
  points_data_->SetVerts(verts);
  static_cast<vtkPolyDataMapper*>(points_actor_->GetMapper())->SetInputData(points_data_);
  image_colors_ = model.colors;
  observation_counts_ = model.observation_counts;
  point_sigma_m_ = model.point_sigma_m;
  num_points_ = static_cast<int>(model.num_points());
  UpdateColors();
  renderer_->AddActor(points_actor_);

  camera_ = model.camera;
  left_rect_from_object_.clear();
  for (const ModelingView& v : model.views)
    left_rect_from_object_.push_back(v.left_rect_from_object);
  BuildFrustums();

  bbox_min_ = model.bbox_min_in_object;
  bbox_max_ = model.bbox_max_in_object;
  if ((bbox_max_ - bbox_min_).minCoeff() <= 0 && num_points_ > 0) {
    bbox_min_ = bbox_max_ = model.points_in_object[0].cast<double>();
    for (const auto& p : model.points_in_object) {
      bbox_min_ = bbox_min_.cwiseMin(p.cast<double>());
      bbox_max_ = bbox_max_.cwiseMax(p.cast<double>());
    }
  }
  auto outline = vtkSmartPointer<vtkOutlineSource>::New();
  outline->SetBounds(bbox_min_.x(), bbox_max_.x(), bbox_min_.y(), bbox_max_.y(), bbox_min_.z(),
                     bbox_max_.z());
  outline->Update();
  bbox_actor_ = ActorFor(outline->GetOutput());
  bbox_actor_->GetProperty()->SetColor(0.9, 0.9, 0.3);
  bbox_actor_->PickableOff();
  renderer_->AddActor(bbox_actor_);

  // The support plane's grid: square cells of a round size (1, 2 or 5 x 10^k m), 10 to 25 across,
  // centred on the object; the scale bar names the cell size.
  const double wanted_half = std::max(0.1, 1.5 * (bbox_max_ - bbox_min_).head<2>().maxCoeff());
  grid_cell_m_ = ScaleBar::RoundDown(2 * wanted_half / 10);
  const int cells = 2 * static_cast<int>(std::ceil(wanted_half / grid_cell_m_));
  const double half = 0.5 * cells * grid_cell_m_;
  const Eigen::Vector2d c = 0.5 * (bbox_min_ + bbox_max_).head<2>();
  auto plane = vtkSmartPointer<vtkPlaneSource>::New();
  plane->SetOrigin(c.x() - half, c.y() - half, 0);
  plane->SetPoint1(c.x() + half, c.y() - half, 0);
  plane->SetPoint2(c.x() - half, c.y() + half, 0);
  plane->SetResolution(cells, cells);
  scale_bar_->SetNote("grid " + ScaleBar::Label(grid_cell_m_));
  plane->Update();
  plane_actor_ = ActorFor(plane->GetOutput());
  plane_actor_->GetProperty()->SetColor(0.45, 0.55, 0.7);
  plane_actor_->GetProperty()->SetOpacity(0.25);
  plane_actor_->GetProperty()->SetEdgeVisibility(true);
  plane_actor_->GetProperty()->SetEdgeColor(0.5, 0.6, 0.75);
  plane_actor_->PickableOff();
  renderer_->AddActor(plane_actor_);

  const double axis = std::max(0.02, 0.4 * (bbox_max_ - bbox_min_).maxCoeff());
  axes_actor_->SetTotalLength(axis, axis, axis);
  renderer_->AddActor(axes_actor_);
  BuildCoverage(model);
}

void ModelScene::BuildCoverage(const Model& model) {
  if (!model.statistics.is_object() || !model.statistics.contains("quality")) return;
  const BuildQuality quality = BuildQuality::FromJson(model.statistics["quality"]);
  const CoverageFrame frame = CoverageFrameOf(model);
  coverage_sphere_ = BuildCoverageSphere(quality, frame);
  // Two draws of the same cells: first the half behind the model (back faces), then the half in
  // front of it (front faces) fainter, so translucent layers blend in depth order.
  const std::pair<bool, double> halves[2] = {{false, 0.6}, {true, 0.3}};
  for (const auto& [front, opacity] : halves) {
    auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
    mapper->SetInputData(coverage_sphere_);
    mapper->SetLookupTable(CoverageLookupTable(quality, opacity));
    mapper->SetScalarModeToUseCellData();
    mapper->UseLookupTableScalarRangeOn();
    mapper->ScalarVisibilityOn();
    auto actor = vtkSmartPointer<vtkActor>::New();
    actor->SetMapper(mapper);
    actor->GetProperty()->SetAmbient(0.35);
    actor->GetProperty()->SetDiffuse(0.65);
    actor->GetProperty()->SetBackfaceCulling(front);
    actor->GetProperty()->SetFrontfaceCulling(!front);
    actor->PickableOff();
    coverage_props_.push_back(actor);
    if (!front) {
      auto grid = ActorFor(BuildCoverageGrid(frame));
      grid->GetProperty()->SetColor(0.80, 0.83, 0.90);
      grid->GetProperty()->SetOpacity(0.45);
      grid->GetProperty()->SetLineWidth(1.5);
      grid->PickableOff();
      coverage_props_.push_back(grid);
    }
  }
  auto markers = ActorFor(BuildCoverageViewMarkers(model, frame));
  markers->GetProperty()->SetColor(1, 1, 1);
  markers->GetProperty()->SetPointSize(6);
  markers->GetProperty()->SetRenderPointsAsSpheres(true);
  markers->PickableOff();
  coverage_props_.push_back(markers);

  auto labels = vtkSmartPointer<vtkLabeledDataMapper>::New();
  labels->SetInputData(BuildCoverageLabels(quality, frame));
  labels->SetLabelModeToLabelFieldData();
  labels->SetFieldDataName("label");
  vtkTextProperty* text = labels->GetLabelTextProperty();
  text->SetFontSize(15);
  text->SetBold(true);
  text->SetItalic(false);
  text->SetShadow(true);
  text->SetColor(1, 1, 1);
  text->SetJustificationToCentered();
  text->SetVerticalJustificationToCentered();
  auto labels_actor = vtkSmartPointer<vtkActor2D>::New();
  labels_actor->SetMapper(labels);
  labels_actor->PickableOff();
  coverage_props_.push_back(labels_actor);

  coverage_legend_ = vtkSmartPointer<vtkScalarBarActor>::New();
  vtkSmartPointer<vtkLookupTable> legend_colors = CoverageLookupTable(quality, 1.0);
  coverage_legend_->SetLookupTable(legend_colors);
  coverage_legend_->SetTitle("points per cell");
  coverage_legend_->SetDrawNanAnnotation(true);
  coverage_legend_->SetNanAnnotation("no view");
  coverage_legend_->SetLabelFormat("%.0f");
  const int top = static_cast<int>(legend_colors->GetRange()[1]);
  coverage_legend_->SetNumberOfLabels(top < 4 ? top + 1 : 5);  // Whole counts only.
  coverage_legend_->SetUnconstrainedFontSize(true);
  coverage_legend_->GetTitleTextProperty()->SetFontSize(15);
  coverage_legend_->GetLabelTextProperty()->SetFontSize(13);
  coverage_legend_->GetAnnotationTextProperty()->SetFontSize(13);
  for (vtkTextProperty* p :
       {coverage_legend_->GetTitleTextProperty(), coverage_legend_->GetLabelTextProperty(),
        coverage_legend_->GetAnnotationTextProperty()}) {
    p->SetColor(0.92, 0.92, 0.92);
    p->SetShadow(false);
    p->SetItalic(false);
  }
  coverage_legend_->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  coverage_legend_->GetPositionCoordinate()->SetValue(0.86, 0.08);
  coverage_legend_->SetWidth(0.11);
  coverage_legend_->SetHeight(0.5);
  coverage_legend_->PickableOff();
  coverage_props_.push_back(coverage_legend_);

  for (auto& prop : coverage_props_) {
    prop->SetVisibility(show_coverage_);
    renderer_->AddViewProp(prop);
  }
}

vtkPolyData* ModelScene::coverage_sphere() const { return coverage_sphere_.Get(); }
vtkScalarBarActor* ModelScene::coverage_legend() const { return coverage_legend_.Get(); }

void ModelScene::SetShowCoverage(bool show) {
  show_coverage_ = show;
  for (auto& prop : coverage_props_) prop->SetVisibility(show);
}

void ModelScene::BuildFrustums() {
  if (cameras_actor_) renderer_->RemoveActor(cameras_actor_);
  cameras_actor_ = nullptr;
  num_frustums_ = 0;
  if (left_rect_from_object_.empty() || camera_.f <= 0) return;
  auto points = vtkSmartPointer<vtkPoints>::New();
  auto lines = vtkSmartPointer<vtkCellArray>::New();
  const double d = kFrustumDepthM;
  const double corners[4][2] = {{0, 0},
                                {double(camera_.width), 0},
                                {double(camera_.width), double(camera_.height)},
                                {0, double(camera_.height)}};
  for (const Eigen::Matrix4d& left_rect_from_object : left_rect_from_object_) {
    const Eigen::Matrix3d R = left_rect_from_object.block<3, 3>(0, 0).transpose();
    const Eigen::Vector3d centre = -R * left_rect_from_object.block<3, 1>(0, 3);
    const vtkIdType apex = points->InsertNextPoint(centre.data());
    vtkIdType ids[4];
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d ray((corners[k][0] - camera_.cx) / camera_.f,
                                (corners[k][1] - camera_.cy) / camera_.f, 1.0);
      const Eigen::Vector3d p = centre + R * (d * ray);
      ids[k] = points->InsertNextPoint(p.data());
    }
    for (int k = 0; k < 4; ++k) {
      const vtkIdType side[2] = {apex, ids[k]};
      lines->InsertNextCell(2, side);
      const vtkIdType edge[2] = {ids[k], ids[(k + 1) % 4]};
      lines->InsertNextCell(2, edge);
    }
    ++num_frustums_;
  }
  auto data = vtkSmartPointer<vtkPolyData>::New();
  data->SetPoints(points);
  data->SetLines(lines);
  cameras_actor_ = ActorFor(data);
  cameras_actor_->GetProperty()->SetColor(0.4, 0.8, 1.0);
  cameras_actor_->PickableOff();
  renderer_->AddActor(cameras_actor_);
}

void ModelScene::UpdateColors() {
  auto colors = vtkSmartPointer<vtkUnsignedCharArray>::New();
  colors->SetNumberOfComponents(3);
  colors->SetName("colors");
  uint32_t max_count = 1;
  for (uint32_t c : observation_counts_) max_count = std::max(max_count, c);
  // The precision colouring spans 0 .. the 95th percentile of sigma (a few uncertain points do
  // not wash out the rest).
  double max_sigma_mm = 1;
  if (!point_sigma_m_.empty()) {
    max_sigma_mm = std::max(0.01, 1000.0 * Percentile(point_sigma_m_, 95));
  }
  const bool by_sigma = coloring_ == PointColoring::kPrecision;
  for (int i = 0; i < num_points_; ++i) {
    std::array<uint8_t, 3> c = {200, 200, 200};
    if (coloring_ == PointColoring::kImage && i < static_cast<int>(image_colors_.size())) {
      c = image_colors_[i];
    } else if (coloring_ == PointColoring::kObservations &&
               i < static_cast<int>(observation_counts_.size())) {
      c = CountColor(static_cast<double>(observation_counts_[i]) / max_count);
    } else if (by_sigma && i < static_cast<int>(point_sigma_m_.size())) {
      c = CountColor(1000.0 * point_sigma_m_[i] / max_sigma_mm);
    }
    colors->InsertNextTypedTuple(c.data());
  }
  points_data_->GetPointData()->SetScalars(colors);
  points_data_->Modified();
  // The legend: the same colours over 1..max_count views, or over 0..max_sigma_mm.
  auto table = vtkSmartPointer<vtkLookupTable>::New();
  table->SetNumberOfTableValues(64);
  if (by_sigma) {
    table->SetRange(0, max_sigma_mm);
  } else {
    table->SetRange(1, std::max<uint32_t>(2, max_count));
  }
  for (int k = 0; k < 64; ++k) {
    const std::array<uint8_t, 3> c =
        by_sigma ? CountColor(k / 63.0) : CountColor((1 + k * (max_count - 1) / 63.0) / max_count);
    table->SetTableValue(k, c[0] / 255.0, c[1] / 255.0, c[2] / 255.0, 1.0);
  }
  table->Build();
  observation_legend_->SetLookupTable(table);
  observation_legend_->SetTitle(by_sigma ? "sigma, mm" : "views per point");
  const bool legend = num_points_ > 0 && (coloring_ == PointColoring::kObservations ||
                                          (by_sigma && !point_sigma_m_.empty()));
  observation_legend_->SetVisibility(legend);
  if (legend && !renderer_->HasViewProp(observation_legend_)) {
    renderer_->AddViewProp(observation_legend_);
  }
}

void ModelScene::SetColoring(PointColoring coloring) {
  coloring_ = coloring;
  UpdateColors();
}

void ModelScene::SetPointSize(double pixels) {
  point_size_ = pixels;
  points_actor_->GetProperty()->SetPointSize(pixels);
}

void ModelScene::SetShowCameras(bool show) {
  if (cameras_actor_) cameras_actor_->SetVisibility(show);
}

void ModelScene::SetShowPlane(bool show) {
  if (plane_actor_) plane_actor_->SetVisibility(show);
}

std::vector<vtkSmartPointer<vtkActor>> ModelScene::MakeGrippers(
    const std::vector<Grasp>& grasps, int highlighted, const GripperOptions& gripper,
    const std::array<double, 3>& color, const std::array<double, 3>& highlight, double opacity) {
  std::vector<vtkSmartPointer<vtkActor>> actors;
  for (size_t i = 0; i < grasps.size(); ++i) {
    const Grasp& g = grasps[i];
    const Eigen::Matrix4d object_from_grasp = g.ObjectFromGrasp();
    auto matrix = vtkSmartPointer<vtkMatrix4x4>::New();
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) matrix->SetElement(r, c, object_from_grasp(r, c));
    }
    auto transform = vtkSmartPointer<vtkTransform>::New();
    transform->SetMatrix(matrix);
    auto append = vtkSmartPointer<vtkAppendPolyData>::New();
    for (const GripperBox& box : GripperBoxes(g.opening_width_m, gripper)) {
      auto cube = vtkSmartPointer<vtkCubeSource>::New();
      cube->SetCenter(box.centre_in_grasp.data());
      cube->SetXLength(box.size.x());
      cube->SetYLength(box.size.y());
      cube->SetZLength(box.size.z());
      append->AddInputConnection(cube->GetOutputPort());
    }
    // The approach axis: from the pre-grasp stand-off to the grasp position.
    auto line = vtkSmartPointer<vtkLineSource>::New();
    line->SetPoint1(0, 0, -std::max(g.approach_distance_m, gripper.finger_length_m));
    line->SetPoint2(0, 0, 0);
    append->AddInputConnection(line->GetOutputPort());
    auto moved = vtkSmartPointer<vtkTransformPolyDataFilter>::New();
    moved->SetTransform(transform);
    moved->SetInputConnection(append->GetOutputPort());
    moved->Update();
    auto actor = ActorFor(moved->GetOutput());
    const auto& c = static_cast<int>(i) == highlighted ? highlight : color;
    actor->GetProperty()->SetColor(c[0], c[1], c[2]);
    actor->GetProperty()->SetLineWidth(2);
    actor->GetProperty()->SetOpacity(static_cast<int>(i) == highlighted ? 1.0 : opacity);
    actor->PickableOff();
    renderer_->AddActor(actor);
    actors.push_back(actor);
  }
  return actors;
}

void ModelScene::SetGrasps(const std::vector<Grasp>& grasps, int selected,
                           const GripperOptions& gripper) {
  for (auto& a : grasp_actors_) renderer_->RemoveActor(a);
  drawn_grasps_ = grasps;
  grasp_actors_ = MakeGrippers(grasps, selected, gripper, {0.3, 0.9, 0.4}, {1.0, 1.0, 0.2}, 1.0);
}

void ModelScene::SetSuggestions(const std::vector<Grasp>& suggestions, int highlighted,
                                const GripperOptions& gripper) {
  for (auto& a : suggestion_actors_) renderer_->RemoveActor(a);
  suggestion_actors_ =
      MakeGrippers(suggestions, highlighted, gripper, {1.0, 0.55, 0.1}, {1.0, 0.35, 0.0}, 0.35);
}

void ModelScene::ResetView() {
  vtkCamera* camera = renderer_->GetActiveCamera();
  const Eigen::Vector3d centre = 0.5 * (bbox_min_ + bbox_max_);
  const double radius = std::max(0.05, 0.5 * (bbox_max_ - bbox_min_).norm());
  const double elevation = 35.0 * M_PI / 180.0, azimuth = -60.0 * M_PI / 180.0;
  const Eigen::Vector3d direction(std::cos(elevation) * std::cos(azimuth),
                                  std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
  camera->SetFocalPoint(centre.data());
  const Eigen::Vector3d eye = centre + radius * direction;
  camera->SetPosition(eye.data());
  camera->SetViewUp(0, 0, 1);
  camera->SetViewAngle(30);
  // Fit the bounding box's sphere (VTK fits the sphere of the bounds), keeping the direction;
  // then move in so the box, not its sphere, fills the view.
  renderer_->ResetCamera(bbox_min_.x(), bbox_max_.x(), bbox_min_.y(), bbox_max_.y(), bbox_min_.z(),
                         bbox_max_.z());
  camera->Dolly(1.1);
  renderer_->ResetCameraClippingRange();
}

int ModelScene::PickPoint(double display_x, double display_y) const {
  if (num_points_ == 0) return -1;
  if (!picker_->Pick(display_x, display_y, 0, renderer_)) return -1;
  const vtkIdType id = picker_->GetPointId();
  if (id < 0 || id >= num_points_) return -1;
  // The picker accepts points within its tolerance of the pick ray; make sure the point is
  // really under the cursor (a few pixels).
  const Eigen::Vector3d p(points_data_->GetPoint(id));
  const Eigen::Vector2d d = WorldToDisplay(p);
  if ((d - Eigen::Vector2d(display_x, display_y)).norm() > 2.0 * point_size_ + 3) return -1;
  return static_cast<int>(id);
}

Eigen::Vector2d ModelScene::WorldToDisplay(const Eigen::Vector3d& p) const {
  auto coordinate = vtkSmartPointer<vtkCoordinate>::New();
  coordinate->SetCoordinateSystemToWorld();
  coordinate->SetValue(p.x(), p.y(), p.z());
  const double* d = coordinate->GetComputedDoubleDisplayValue(renderer_);
  return Eigen::Vector2d(d[0], d[1]);
}

size_t CropModelToBox(Model* model, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  const size_t n = model->num_points();
  std::vector<int64_t> new_index(n, -1);
  size_t kept = 0;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = model->points_in_object[i].cast<double>();
    if ((p.array() >= lo.array()).all() && (p.array() <= hi.array()).all()) {
      new_index[i] = static_cast<int64_t>(kept++);
    }
  }
  if (kept == 0)
    throw Error("the crop box holds none of the model's " + std::to_string(n) + " points");
  Model& m = *model;
  auto filter = [&](auto& v) {
    if (v.size() != n) return;
    std::remove_reference_t<decltype(v)> out;
    out.reserve(kept);
    for (size_t i = 0; i < n; ++i) {
      if (new_index[i] >= 0) out.push_back(v[i]);
    }
    v.swap(out);
  };
  filter(m.points_in_object);
  filter(m.colors);
  filter(m.observation_counts);
  filter(m.point_sigma_m);
  if (!m.descriptors.empty()) {
    cv::Mat descriptors;
    std::vector<uint32_t> descriptor_point;
    for (size_t r = 0; r < m.descriptor_point.size(); ++r) {
      const int64_t ni = new_index[m.descriptor_point[r]];
      if (ni < 0) continue;
      descriptors.push_back(m.descriptors.row(static_cast<int>(r)));
      descriptor_point.push_back(static_cast<uint32_t>(ni));
    }
    m.descriptors = descriptors;
    m.descriptor_point = descriptor_point;
  }
  std::vector<Observation> observations;
  for (const Observation& o : m.observations) {
    const int64_t ni = new_index[o.point];
    if (ni < 0) continue;
    Observation k = o;
    k.point = static_cast<uint32_t>(ni);
    observations.push_back(k);
  }
  m.observations.swap(observations);
  m.bbox_min_in_object = m.bbox_max_in_object = m.points_in_object[0].cast<double>();
  for (const auto& p : m.points_in_object) {
    m.bbox_min_in_object = m.bbox_min_in_object.cwiseMin(p.cast<double>());
    m.bbox_max_in_object = m.bbox_max_in_object.cwiseMax(p.cast<double>());
  }
  for (ModelingView& v : m.views) {
    v.num_observations = 0;
  }
  for (const Observation& o : m.observations) {
    if (o.view < m.views.size()) ++m.views[o.view].num_observations;
  }
  return n - kept;
}

}  // namespace aerograsp
