#include "viewer/scene.h"

#include <dlfcn.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <random>

#include <gtest/gtest.h>
#include <vtkCamera.h>
#include <vtkCellData.h>
#include <vtkCellLocator.h>
#include <vtkDataArray.h>
#include <vtkGenericCell.h>
#include <vtkIdList.h>
#include <vtkLookupTable.h>
#include <vtkPNGWriter.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkPolygon.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkScalarBarActor.h>
#include <vtkStringArray.h>
#include <vtkWindowToImageFilter.h>
#include <Eigen/Geometry>

#include "io/error.h"
#include "modeling/quality.h"
#include "viewer/coverage_sphere.h"

namespace aerograsp {
namespace {

// Under LeakSanitizer: each offscreen render window loads Mesa's software driver and unloads it
// when it closes, and the allocations the driver kept (3 x 128 + 6 x 56 bytes, one set per
// window) are then unreachable and reported as leaks of an unnamed module, which no suppression
// can match. Held loaded for the whole run, the driver still reaches them: no report.
class KeepMesaDriverLoaded : public ::testing::Environment {
 public:
  void SetUp() override {
    for (const char* path : {"/usr/lib/x86_64-linux-gnu/dri/swrast_dri.so",
                             "/usr/lib/aarch64-linux-gnu/dri/swrast_dri.so"}) {
      if (std::filesystem::exists(path) && dlopen(path, RTLD_LAZY | RTLD_NODELETE)) break;
    }
  }
};
const ::testing::Environment* const kMesaDriver =
    ::testing::AddGlobalTestEnvironment(new KeepMesaDriverLoaded);

// Points on the top (z = 0.07) and the +y side of a 0.16 x 0.10 x 0.07 box, one view, one grasp.
Model SmallModel() {
  Model m;
  m.name = "box";
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1, 1);
  for (int i = 0; i < 400; ++i) {
    if (i % 2) {
      m.points_in_object.emplace_back(0.08f * u(rng), 0.05f * u(rng), 0.07f);
    } else {
      m.points_in_object.emplace_back(0.08f * u(rng), 0.05f, 0.035f + 0.035f * u(rng));
    }
    m.colors.push_back({uint8_t(i % 255), 100, 200});
    m.observation_counts.push_back(1 + i % 7);
    m.point_sigma_m.push_back(0.0001f * static_cast<float>(1 + i % 20));  // 0.1 .. 2 mm.
  }
  m.bbox_min_in_object = {-0.08, -0.05, 0};
  m.bbox_max_in_object = {0.08, 0.05, 0.07};
  m.camera = {640, 360, 400, 320, 180, 0.12};
  ModelingView v;
  v.left_rect_from_object << 1, 0, 0, 0, 0, -1, 0, 0.02, 0, 0, -1, 0.5, 0, 0, 0, 1;
  m.views.push_back(v);
  return m;
}

bool HaveDisplay() { return std::getenv("DISPLAY") != nullptr; }

TEST(ModelScene, PicksTheModelPointUnderTheCursorAndNothingElse) {
  if (!HaveDisplay()) GTEST_SKIP() << "no DISPLAY: run under xvfb-run";
  const Model model = SmallModel();
  ModelScene scene;
  scene.SetModel(model);
  EXPECT_EQ(scene.num_points(), 400);
  EXPECT_EQ(scene.num_frustums(), 1);
  GripperOptions gripper;
  const Grasp g = MakeGrasp("g", {0, 0, 0.035}, {0, 0, -1}, {0, 1, 0}, 0.11);
  scene.SetGrasps({g}, 0, gripper);
  EXPECT_EQ(scene.num_grasp_actors(), 1);
  auto window = vtkSmartPointer<vtkRenderWindow>::New();
  window->SetOffScreenRendering(1);
  window->SetSize(640, 480);
  window->AddRenderer(scene.renderer());
  scene.ResetView();
  window->Render();

  int picked = 0, exact = 0;
  for (int i = 0; i < 400; i += 17) {
    const Eigen::Vector3d p = model.points_in_object[i].cast<double>();
    const Eigen::Vector2d d = scene.WorldToDisplay(p);
    if (d.x() < 5 || d.y() < 5 || d.x() > 635 || d.y() > 475) continue;
    const int k = scene.PickPoint(d.x(), d.y());
    ASSERT_GE(k, 0) << "nothing picked at point " << i;
    ++picked;
    // The picked index is a model point under the cursor (maybe one in front of point i).
    const Eigen::Vector2d dk = scene.WorldToDisplay(model.points_in_object[k].cast<double>());
    EXPECT_LT((dk - d).norm(), 2 * scene.point_size() + 3);
    if (k == i) ++exact;
  }
  EXPECT_GT(picked, 15);
  EXPECT_GT(exact, picked / 2);
  // Far off the object (a corner of the window): no point.
  EXPECT_EQ(scene.PickPoint(3, 3), -1);
}

TEST(ModelScene, CropKeepsPointsInTheBoxAndRenumbersEverything) {
  Model model = SmallModel();
  model.descriptors = cv::Mat(400, 32, CV_8U, cv::Scalar(7));
  for (uint32_t i = 0; i < 400; ++i) model.descriptor_point.push_back(i);
  model.observations.push_back({0, 0, 0, 10, 10});
  model.observations.push_back({1, 0, 0, 11, 11});
  size_t inside = 0;
  for (const auto& p : model.points_in_object) inside += p.z() > 0.06f && p.y() < 0.049f;
  const size_t removed = CropModelToBox(&model, {-1, -1, 0.06}, {1, 0.049, 1});  // The top only.
  EXPECT_EQ(model.num_points(), inside);
  EXPECT_EQ(removed, 400 - inside);
  EXPECT_EQ(model.descriptors.rows, static_cast<int>(inside));
  // Point 1 (odd: on top) is kept as the new point 0; point 0 (side) is gone.
  ASSERT_EQ(model.observations.size(), 1u);
  EXPECT_EQ(model.observations[0].point, 0u);
  EXPECT_NEAR(model.bbox_min_in_object.z(), 0.07, 1e-6);
  EXPECT_NO_THROW(model.Validate());
  EXPECT_THROW(CropModelToBox(&model, {5, 5, 5}, {6, 6, 6}), Error);
}

// A view of the bounding-box centre from `distance` along the direction of azimuth / elevation
// (deg, about the object's z axis as in modeling/quality.cc).
ModelingView ViewFrom(const Eigen::Vector3d& centre, double azimuth_deg, double elevation_deg,
                      double distance) {
  const double az = azimuth_deg * M_PI / 180, el = elevation_deg * M_PI / 180;
  const Eigen::Vector3d d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  const Eigen::Vector3d camera = centre + distance * d;
  const Eigen::Vector3d z = -d;
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ());
  if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitX();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  ModelingView v;
  v.left_rect_from_object.setIdentity();
  v.left_rect_from_object.block<1, 3>(0, 0) = x.transpose();
  v.left_rect_from_object.block<1, 3>(1, 0) = y.transpose();
  v.left_rect_from_object.block<1, 3>(2, 0) = z.transpose();
  v.left_rect_from_object.block<3, 1>(0, 3) = -v.left_rect_from_object.block<3, 3>(0, 0) * camera;
  return v;
}

// The small box with four views in three cells, each view observing a known range of points;
// its quality report as AssessModel writes it into the model.
struct CoverageCase {
  Model model;
  // Per view: azimuth, elevation (deg), the cell index by the documented binning
  // (row (el + 90) / 30, bin (az + 180) / 30), and the points of its cell (the union over the
  // cell's views).
  struct View {
    double azimuth, elevation;
    int cell, cell_views, cell_points;
  };
  std::vector<View> views;
};

CoverageCase MakeCoverageCase() {
  CoverageCase c;
  c.model = SmallModel();
  c.model.views.clear();
  const Eigen::Vector3d centre = 0.5 * (c.model.bbox_min_in_object + c.model.bbox_max_in_object);
  // az 100, el 40: bin 9, row 4 -> cell 57; two views there, points 0..9 and 8..14 (15 in all).
  // az -170, el -50: bin 0, row 1 -> cell 12, points 5..7. az 20, el 80: bin 6, row 5 -> cell 66,
  // points 0..19.
  c.views = {
      {100, 40, 57, 2, 15}, {112, 50, 57, 2, 15}, {-170, -50, 12, 1, 3}, {20, 80, 66, 1, 20}};
  const int ranges[4][2] = {{0, 10}, {8, 15}, {5, 8}, {0, 20}};
  for (size_t k = 0; k < c.views.size(); ++k) {
    c.model.views.push_back(ViewFrom(centre, c.views[k].azimuth, c.views[k].elevation, 0.5));
    for (int p = ranges[k][0]; p < ranges[k][1]; ++p)
      c.model.observations.push_back({uint32_t(p), uint32_t(k), 0, 100, 100});
  }
  const BuildQuality q = AssessModel(c.model, 0.5, {1.0, 1.001}, "support plane", {});
  c.model.statistics["quality"] = q.ToJson();
  return c;
}

TEST(CoverageSphere, TheCellAViewFallsInIsColouredWithItsCount) {
  const CoverageCase c = MakeCoverageCase();
  const BuildQuality q = BuildQuality::FromJson(c.model.statistics["quality"]);
  const CoverageFrame frame = CoverageFrameOf(c.model);
  EXPECT_NEAR(frame.radius, 1.6 * 0.5 * std::sqrt(0.16 * 0.16 + 0.10 * 0.10 + 0.07 * 0.07), 1e-9);
  const int segments = 6;
  vtkSmartPointer<vtkPolyData> sphere = BuildCoverageSphere(q, frame, segments);
  ASSERT_EQ(sphere->GetNumberOfCells(), 72 * segments * segments);
  vtkDataArray* scalars = sphere->GetCellData()->GetScalars();
  ASSERT_NE(scalars, nullptr);
  EXPECT_STREQ(scalars->GetName(), "points");
  vtkDataArray* views = sphere->GetCellData()->GetArray("views");
  vtkDataArray* cells = sphere->GetCellData()->GetArray("cell");
  ASSERT_NE(views, nullptr);
  ASSERT_NE(cells, nullptr);

  // The ray from the centre along each view's direction hits a patch of its cell, which carries
  // the cell's point count as its scalar.
  auto locator = vtkSmartPointer<vtkCellLocator>::New();
  locator->SetDataSet(sphere);
  locator->BuildLocator();
  for (const CoverageCase::View& v : c.views) {
    const double az = v.azimuth * M_PI / 180, el = v.elevation * M_PI / 180;
    const Eigen::Vector3d d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
    Eigen::Vector3d a = frame.centre, b = frame.centre + 2 * frame.radius * d;
    double t = 0, x[3], pcoords[3];
    int sub_id = 0;
    vtkIdType hit = -1;
    auto cell = vtkSmartPointer<vtkGenericCell>::New();
    ASSERT_TRUE(
        locator->IntersectWithLine(a.data(), b.data(), 1e-9, t, x, pcoords, sub_id, hit, cell))
        << "az " << v.azimuth << " el " << v.elevation;
    EXPECT_EQ(static_cast<int>(cells->GetTuple1(hit)), v.cell) << "az " << v.azimuth;
    EXPECT_EQ(q.views_per_cell[static_cast<size_t>(v.cell)], v.cell_views);
    EXPECT_EQ(static_cast<int>(views->GetTuple1(hit)), v.cell_views);
    EXPECT_EQ(scalars->GetTuple1(hit), v.cell_points) << "az " << v.azimuth;
  }
  // Every other cell holds no view: NaN (the grey of the lookup table). The patches face out.
  int covered = 0;
  for (vtkIdType k = 0; k < sphere->GetNumberOfCells(); ++k) {
    const int cell = static_cast<int>(cells->GetTuple1(k));
    const bool has_view = cell == 57 || cell == 12 || cell == 66;
    EXPECT_EQ(std::isnan(scalars->GetTuple1(k)), !has_view) << "cell " << cell;
    covered += has_view;
    vtkIdType n = 0;
    const vtkIdType* ids = nullptr;
    sphere->GetCellPoints(k, n, ids);
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (vtkIdType i = 0; i < n; ++i) centroid += Eigen::Vector3d(sphere->GetPoint(ids[i])) / n;
    double normal[3];
    vtkPolygon::ComputeNormal(sphere->GetPoints(), static_cast<int>(n), ids, normal);
    EXPECT_GT(Eigen::Vector3d(normal).dot(centroid - frame.centre), 0) << "VTK cell " << k;
  }
  EXPECT_EQ(covered, 3 * segments * segments);
  for (vtkIdType k = 0; k < sphere->GetNumberOfPoints(); ++k)
    EXPECT_NEAR((Eigen::Vector3d(sphere->GetPoint(k)) - frame.centre).norm(), frame.radius, 1e-6);

  // The colour map runs over [0, largest count]; a count's colour differs from a smaller one's.
  vtkSmartPointer<vtkLookupTable> lut = CoverageLookupTable(q, 0.5);
  EXPECT_DOUBLE_EQ(lut->GetRange()[1], 20);
  double c3[3], c20[3];
  lut->GetColor(3, c3);
  lut->GetColor(20, c20);
  EXPECT_GT((Eigen::Vector3d(c20) - Eigen::Vector3d(c3)).norm(), 0.3);

  // One label per covered cell, with its count; one marker per view.
  vtkSmartPointer<vtkPolyData> labels = BuildCoverageLabels(q, frame);
  ASSERT_EQ(labels->GetNumberOfPoints(), 3);
  auto* text = vtkStringArray::SafeDownCast(labels->GetPointData()->GetAbstractArray("label"));
  ASSERT_NE(text, nullptr);
  std::vector<std::string> values;
  for (vtkIdType k = 0; k < text->GetNumberOfValues(); ++k) values.push_back(text->GetValue(k));
  EXPECT_EQ(values, (std::vector<std::string>{"3", "15", "20"}));  // Cells 12, 57, 66.
  EXPECT_EQ(BuildCoverageViewMarkers(c.model, frame)->GetNumberOfPoints(), 4);
}

TEST(CoverageSphere, ADamagedReportGivesNoViewAnywhere) {
  BuildQuality q;
  q.views_per_cell = {1, 2};  // Not 72 cells.
  vtkSmartPointer<vtkPolyData> sphere = BuildCoverageSphere(q, CoverageFrame(), 2);
  vtkDataArray* scalars = sphere->GetCellData()->GetScalars();
  for (vtkIdType k = 0; k < sphere->GetNumberOfCells(); ++k)
    EXPECT_TRUE(std::isnan(scalars->GetTuple1(k)));
  EXPECT_EQ(BuildCoverageLabels(q, CoverageFrame())->GetNumberOfPoints(), 0);
}

TEST(ModelScene, DrawsTheCoverageSphereOnlyForAModelWithAReport) {
  const CoverageCase c = MakeCoverageCase();
  ModelScene scene;
  scene.SetModel(c.model);
  EXPECT_TRUE(scene.has_coverage());
  EXPECT_FALSE(scene.coverage_visible());  // Off until switched on.
  scene.SetShowCoverage(true);
  EXPECT_TRUE(scene.coverage_visible());
  ASSERT_NE(scene.coverage_legend(), nullptr);
  EXPECT_TRUE(scene.coverage_legend()->GetVisibility());
  EXPECT_EQ(scene.coverage_sphere()->GetNumberOfCells(), 72 * 36);

  if (HaveDisplay()) {
    auto window = vtkSmartPointer<vtkRenderWindow>::New();
    window->SetOffScreenRendering(1);
    window->SetSize(640, 480);
    window->AddRenderer(scene.renderer());
    scene.ResetView();
    window->Render();
    auto grab = vtkSmartPointer<vtkWindowToImageFilter>::New();
    grab->SetInput(window);
    grab->Update();
    const char* bin = std::getenv("AEROGRASP_BINARY_DIR");
    const std::filesystem::path dir =
        std::filesystem::path(bin ? bin : std::filesystem::temp_directory_path().string()) /
        "test-artifacts";
    std::filesystem::create_directories(dir);
    auto png = vtkSmartPointer<vtkPNGWriter>::New();
    png->SetFileName((dir / "viewer_coverage.png").string().c_str());
    png->SetInputConnection(grab->GetOutputPort());
    png->Write();
  }

  // The switch stays on; a model without a report (an older file) draws no sphere.
  scene.SetModel(SmallModel());
  EXPECT_TRUE(scene.coverage_switched_on());
  EXPECT_FALSE(scene.has_coverage());
  EXPECT_FALSE(scene.coverage_visible());
  EXPECT_EQ(scene.coverage_sphere(), nullptr);
  scene.SetModel(c.model);
  EXPECT_TRUE(scene.coverage_visible());
  scene.SetShowCoverage(false);
  EXPECT_FALSE(scene.coverage_legend()->GetVisibility());
}

}  // namespace
}  // namespace aerograsp

namespace aerograsp {
namespace {

// WCAG contrast ratio of two sRGB colours (0..1).
double Luminance(const std::array<double, 3>& c) {
  double l[3];
  for (int i = 0; i < 3; ++i) {
    l[i] = c[i] <= 0.04045 ? c[i] / 12.92 : std::pow((c[i] + 0.055) / 1.055, 2.4);
  }
  return 0.2126 * l[0] + 0.7152 * l[1] + 0.0722 * l[2];
}
double Contrast(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  const double la = Luminance(a), lb = Luminance(b);
  return (std::max(la, lb) + 0.05) / (std::min(la, lb) + 0.05);
}

// The object first: Reset frames the box (not the camera orbit around it), its points readable
// whatever their colour, with a scale and a legend.
TEST(ModelScene, ResetFramesTheObjectWithAScaleBarInMillimetres) {
  if (!HaveDisplay()) GTEST_SKIP() << "no DISPLAY: run under xvfb-run";
  Model model = SmallModel();
  // A ring of modeling cameras 0.5 m around the box, as in an orbit capture.
  for (int k = 0; k < 24; ++k) {
    const double a = 2 * M_PI * k / 24;
    const Eigen::Vector3d eye(0.5 * std::cos(a), 0.5 * std::sin(a), 0.3);
    const Eigen::Matrix3d R =
        Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), (-eye).normalized())
            .toRotationMatrix()
            .transpose();
    ModelingView v;
    v.left_rect_from_object.setIdentity();
    v.left_rect_from_object.topLeftCorner<3, 3>() = R;
    v.left_rect_from_object.topRightCorner<3, 1>() = -R * eye;
    model.views.push_back(v);
  }
  ModelScene scene;
  scene.SetModel(model);
  auto window = vtkSmartPointer<vtkRenderWindow>::New();
  window->SetOffScreenRendering(1);
  window->SetSize(800, 600);
  window->AddRenderer(scene.renderer());
  scene.ResetView();
  window->Render();

  Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d corner(c & 1 ? 0.08 : -0.08, c & 2 ? 0.05 : -0.05, c & 4 ? 0.07 : 0.0);
    const Eigen::Vector2d d = scene.WorldToDisplay(corner);
    lo = lo.cwiseMin(d);
    hi = hi.cwiseMax(d);
  }
  EXPECT_GE(lo.x(), 0);
  EXPECT_GE(lo.y(), 0);
  EXPECT_LE(hi.x(), 800);
  EXPECT_LE(hi.y(), 600);
  const double fill = std::max((hi.x() - lo.x()) / 800, (hi.y() - lo.y()) / 600);
  EXPECT_GT(fill, 0.6) << "the box fills only " << 100 * fill << " % of the view";

  // The scale bar's label is a round distance in mm and the bar is as long on screen as that
  // distance at the focal point.
  const ScaleBar& bar = scene.scale_bar();
  ASSERT_GT(bar.metres(), 0);
  EXPECT_NE(bar.label().find(" mm"), std::string::npos) << bar.label();
  EXPECT_EQ(ScaleBar::Label(bar.metres()), bar.label());
  vtkCamera* camera = scene.renderer()->GetActiveCamera();
  Eigen::Vector3d focal, up, position;
  camera->GetFocalPoint(focal.data());
  camera->GetViewUp(up.data());
  camera->GetPosition(position.data());
  const Eigen::Vector3d right = (focal - position).cross(up).normalized();
  const double on_screen =
      (scene.WorldToDisplay(focal + bar.metres() * right) - scene.WorldToDisplay(focal)).norm();
  EXPECT_NEAR(bar.pixels(), on_screen, 0.02 * on_screen);
  EXPECT_DOUBLE_EQ(scene.grid_cell_m(), 0.02);  // 2 x 240 mm across / 10, rounded down.
  EXPECT_GT(bar.pixels(), 50);
  EXPECT_LT(bar.pixels(), 150);

  // Black and white points both stand out against the background.
  for (const auto& bg : {ModelScene::BackgroundBottom(), ModelScene::BackgroundTop()}) {
    EXPECT_GE(Contrast(bg, {0, 0, 0}), 3.0);
    EXPECT_GE(Contrast(bg, {1, 1, 1}), 3.0);
  }
  // The count colouring has its legend over 1..max views; the image colouring has none.
  EXPECT_FALSE(scene.observation_legend()->GetVisibility());
  scene.SetColoring(PointColoring::kObservations);
  EXPECT_TRUE(scene.observation_legend()->GetVisibility());
  EXPECT_DOUBLE_EQ(scene.observation_legend()->GetLookupTable()->GetRange()[1], 7);
  window->Render();
  // The precision colouring: its legend spans 0 .. the 95th percentile of sigma, in mm.
  scene.SetColoring(PointColoring::kPrecision);
  EXPECT_TRUE(scene.observation_legend()->GetVisibility());
  EXPECT_STREQ(scene.observation_legend()->GetTitle(), "sigma, mm");
  EXPECT_NEAR(scene.observation_legend()->GetLookupTable()->GetRange()[1], 2.0, 1e-4);
  window->Render();
  scene.SetColoring(PointColoring::kImage);
  EXPECT_FALSE(scene.observation_legend()->GetVisibility());
}

TEST(ScaleBar, RoundsToOneTwoOrFiveTimesAPowerOfTen) {
  EXPECT_DOUBLE_EQ(ScaleBar::RoundDown(0.0734), 0.05);
  EXPECT_DOUBLE_EQ(ScaleBar::RoundDown(0.034), 0.02);
  EXPECT_DOUBLE_EQ(ScaleBar::RoundDown(0.0199), 0.01);
  EXPECT_DOUBLE_EQ(ScaleBar::RoundDown(0.05), 0.05);
  EXPECT_DOUBLE_EQ(ScaleBar::RoundDown(3.0), 2.0);
  EXPECT_EQ(ScaleBar::Label(0.05), "50 mm");
  EXPECT_EQ(ScaleBar::Label(0.002), "2 mm");
  EXPECT_EQ(ScaleBar::Label(0.0005), "0.5 mm");
  EXPECT_EQ(ScaleBar::Label(2.0), "2 m");
}

}  // namespace
}  // namespace aerograsp
