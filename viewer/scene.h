// The studio's 3D scene of a model, in VTK (no Qt): what the 3D view draws and picks.
//
// Everything is drawn in the object frame (io/model.h): the model points (coloured by their image
// colour or by how many views observed them), the modeling cameras as frustums (rectified left
// camera of each view: apex at the camera centre, the image rectangle at `frustum_depth_m`), the
// object frame's axes at the origin (x red, y green, z blue), the model's bounding box, the
// support plane z = 0 as a translucent square, the grasps as parallel grippers (two fingers and a
// palm, modeling/grasp/grasp.h GripperBoxes, with the approach axis as a line ending at the grasp
// position) and the grasp suggestions in a separate colour.
//
// The quality report's coverage sphere (viewer/coverage_sphere.h), when the model has one
// (model.statistics["quality"]) and it is switched on (SetShowCoverage): the sphere of viewing
// directions around the model, its 12 x 6 cells coloured by the model points seen from each
// (points_per_cell) with a scalar bar, faint grey where no view lies, with the cell borders, the
// count on each covered cell and a white dot where each modeling view's direction leaves the
// sphere. The half behind the model is drawn more opaque than the half in front of it (face
// culling on the outward-wound cells), so the model stays visible through the sphere.
//
// Picking: PickPoint() returns the index of the MODEL point under a display pixel (vtkPointPicker
// restricted to the points actor, so frustums, planes and grippers are never picked), or -1.
// Display coordinates are VTK's: pixels from the bottom-left corner of the render window.
//
// Readability: the background is a mid grey-blue gradient, on which dark and light points both
// stand out (contrast at least 3:1 either way); points are shaded spheres. A scale bar (viewer/
// scale_bar.h) in the lower left corner gives a round distance in mm at the focal point's depth,
// and the observation-count colouring has its legend (views per point). ResetView frames the
// object's box, not the camera orbit.
//
// The scene only builds actors; the caller owns the render window and calls Render().
#pragma once

#include <array>
#include <memory>
#include <vector>

#include <vtkSmartPointer.h>
#include <Eigen/Core>

#include "io/model.h"
#include "modeling/grasp/grasp.h"
#include "viewer/scale_bar.h"

class vtkActor;
class vtkAxesActor;
class vtkPointPicker;
class vtkPolyData;
class vtkProp;
class vtkRenderer;
class vtkScalarBarActor;

namespace aerograsp {

// kPrecision: by each point's position standard deviation (Model::point_sigma_m), blue (precise)
// to red (at or beyond the model's 95th percentile); grey where the model has none.
enum class PointColoring { kImage, kObservations, kPrecision };

class ModelScene {
 public:
  ModelScene();
  ~ModelScene();

  vtkRenderer* renderer() const;

  // Replaces the model (points, cameras, bounding box, coverage sphere); grasps are set
  // separately.
  void SetModel(const Model& model);
  void Clear();
  bool has_model() const { return num_points_ > 0; }

  // Grippers for `grasps`; `selected` (index, -1 = none) is drawn highlighted.
  void SetGrasps(const std::vector<Grasp>& grasps, int selected, const GripperOptions& gripper);
  // Suggestions, drawn translucent orange; `highlighted` (-1 = none) opaque.
  void SetSuggestions(const std::vector<Grasp>& suggestions, int highlighted,
                      const GripperOptions& gripper);

  void SetColoring(PointColoring coloring);
  PointColoring coloring() const { return coloring_; }
  void SetPointSize(double pixels);
  double point_size() const { return point_size_; }
  void SetShowCameras(bool show);
  void SetShowPlane(bool show);
  // The coverage sphere is drawn when it is switched on and the model has a quality report; the
  // switch is kept across SetModel (off at first).
  void SetShowCoverage(bool show);
  bool coverage_switched_on() const { return show_coverage_; }
  bool has_coverage() const { return coverage_sphere_ != nullptr; }
  bool coverage_visible() const { return show_coverage_ && has_coverage(); }
  // The cell patches drawn (BuildCoverageSphere), null without a report; and the legend.
  vtkPolyData* coverage_sphere() const;
  vtkScalarBarActor* coverage_legend() const;

  // Looks at the bounding box from the front, above (35 deg elevation), the box filling about
  // two thirds of the view (the modeling cameras may lie outside it).
  void ResetView();

  const ScaleBar& scale_bar() const { return *scale_bar_; }
  // Side of the support plane's grid cells, m (a round size; 0 before a model).
  double grid_cell_m() const { return grid_cell_m_; }
  // The legend of the count or precision colouring (title and range follow the colouring),
  // hidden with PointColoring::kImage.
  vtkScalarBarActor* observation_legend() const;
  // The two colours of the background gradient (bottom, top), RGB 0..1.
  static std::array<double, 3> BackgroundBottom();
  static std::array<double, 3> BackgroundTop();

  // Index of the model point under display pixel (x, y), -1 when none is within a few pixels.
  int PickPoint(double display_x, double display_y) const;
  // Display coordinates of a point in the object frame (for tests and overlays).
  Eigen::Vector2d WorldToDisplay(const Eigen::Vector3d& point_in_object) const;

  // Counts for tests: drawn points, frustums, grasp grippers, suggestion grippers.
  int num_points() const { return num_points_; }
  int num_frustums() const { return num_frustums_; }
  int num_grasp_actors() const { return static_cast<int>(grasp_actors_.size()); }
  int num_suggestion_actors() const { return static_cast<int>(suggestion_actors_.size()); }
  // The grasps the grippers are drawn at now (SetGrasps).
  const std::vector<Grasp>& drawn_grasps() const { return drawn_grasps_; }

 private:
  void UpdateColors();
  void BuildCoverage(const Model& model);
  std::vector<vtkSmartPointer<vtkActor>> MakeGrippers(
      const std::vector<Grasp>& grasps, int highlighted, const GripperOptions& gripper,
      const std::array<double, 3>& color, const std::array<double, 3>& highlight, double opacity);

  vtkSmartPointer<vtkRenderer> renderer_;
  vtkSmartPointer<vtkPolyData> points_data_;
  vtkSmartPointer<vtkActor> points_actor_;
  vtkSmartPointer<vtkActor> cameras_actor_;
  vtkSmartPointer<vtkActor> bbox_actor_;
  vtkSmartPointer<vtkActor> plane_actor_;
  vtkSmartPointer<vtkAxesActor> axes_actor_;
  vtkSmartPointer<vtkPointPicker> picker_;
  std::vector<vtkSmartPointer<vtkActor>> grasp_actors_;
  std::vector<vtkSmartPointer<vtkActor>> suggestion_actors_;
  std::vector<Grasp> drawn_grasps_;
  vtkSmartPointer<vtkPolyData> coverage_sphere_;
  vtkSmartPointer<vtkScalarBarActor> coverage_legend_;
  vtkSmartPointer<vtkScalarBarActor> observation_legend_;
  std::unique_ptr<ScaleBar> scale_bar_;
  std::vector<vtkSmartPointer<vtkProp>> coverage_props_;  // Everything SetShowCoverage toggles.
  bool show_coverage_ = false;

  std::vector<std::array<uint8_t, 3>> image_colors_;
  std::vector<uint32_t> observation_counts_;
  std::vector<float> point_sigma_m_;
  std::vector<Eigen::Matrix4d> left_rect_from_object_;
  PinholeCamera camera_;
  Eigen::Vector3d bbox_min_ = Eigen::Vector3d::Zero(), bbox_max_ = Eigen::Vector3d::Zero();
  PointColoring coloring_ = PointColoring::kImage;
  double point_size_ = 5;
  static constexpr double kFrustumDepthM = 0.04;  // Frustum size of the modeling cameras, m.
  double grid_cell_m_ = 0;
  int num_points_ = 0;
  int num_frustums_ = 0;
  void BuildFrustums();
};

// Keeps the model points inside the axis-aligned box [min, max] (object frame) and drops the
// rest with their descriptors and observations (indices renumbered); the bounding box becomes
// that of the kept points. Returns the number of points removed. Throws Error when no point would
// remain.
size_t CropModelToBox(Model* model, const Eigen::Vector3d& min_in_object,
                      const Eigen::Vector3d& max_in_object);

}  // namespace aerograsp
