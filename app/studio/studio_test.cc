// The studio end to end under Xvfb: open a capture, build, place a grasp with a simulated click on
// the 3D view, undo/redo, save and reload, suggest and accept, cancel a build, verify on a test
// capture. Screenshots are kept in <build>/test-artifacts/.
#include <cstdlib>
#include <filesystem>
#include <random>

#include <QVTKOpenGLNativeWidget.h>
#include <gtest/gtest.h>
#include <vtkBoxRepresentation.h>
#include <vtkBoxWidget2.h>
#include <vtkCamera.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <Eigen/Geometry>
#include <QApplication>
#include <QLineEdit>
#include <QSurfaceFormat>
#include <QTabWidget>
#include <QTest>
#include <QUndoStack>

#include "app/studio/options_form.h"
#include "app/studio/studio_window.h"
#include "io/error.h"
#include "io/model_io.h"
#include "viewer/grasp_handle.h"
#include "viewer/scene.h"

namespace aerograsp {
namespace {

namespace fs = std::filesystem;

QApplication* App() {
  static int argc = 1;
  static char name[] = "studio_test";
  static char* argv[] = {name, nullptr};
  static QApplication* app = [] {
    QSurfaceFormat::setDefaultFormat(QVTKOpenGLNativeWidget::defaultFormat());
    return new QApplication(argc, argv);
  }();
  return app;
}

fs::path ArtifactDir() {
  const char* bin = std::getenv("AEROGRASP_BINARY_DIR");
  fs::path dir = fs::path(bin ? bin : fs::temp_directory_path().string()) / "test-artifacts";
  fs::create_directories(dir);
  return dir;
}

fs::path TempDir(const std::string& name) {
  fs::path dir = fs::temp_directory_path() / ("aerograsp_studio_test_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

StudioSettings TestSettings(const std::string& name) {
  StudioSettings s;
  s.ask_restore_autosave = false;
  s.show_dialogs = false;
  s.autosave_path = QString::fromStdString((TempDir("settings_" + name) / "autosave.agm").string());
  return s;
}

void Show(StudioWindow* w) {
  w->resize(1500, 900);
  w->show();
  ASSERT_TRUE(QTest::qWaitForWindowExposed(w));
  for (int i = 0; i < 5; ++i) QApplication::processEvents();
  w->RenderView();
}

void Screenshot(StudioWindow* w, const std::string& name) {
  QString error;
  const fs::path path = ArtifactDir() / name;
  EXPECT_TRUE(w->SaveScreenshot(QString::fromStdString(path.string()), &error))
      << error.toStdString();
  EXPECT_TRUE(fs::exists(path));
  EXPECT_GT(fs::file_size(path), 10000u);
}

// Clicks the first visible model point in place-grasp mode; returns the point index or -1.
int ClickAModelPoint(StudioWindow* w) {
  const Model& model = w->model();
  const int* size = w->view()->renderWindow()->GetSize();
  const double ratio = w->view()->devicePixelRatioF();
  for (size_t i = 0; i < model.num_points(); i += 7) {
    const Eigen::Vector2d d = w->scene()->WorldToDisplay(model.points_in_object[i].cast<double>());
    if (d.x() < 20 || d.y() < 20 || d.x() > size[0] - 20 || d.y() > size[1] - 20) continue;
    // Only points that are the front-most under their pixel.
    if (w->scene()->PickPoint(d.x(), d.y()) != static_cast<int>(i)) continue;
    const QPoint pos(static_cast<int>(std::lround(d.x() / ratio)),
                     static_cast<int>(std::lround((size[1] - 1 - d.y()) / ratio)));
    QTest::mouseClick(w->view(), Qt::LeftButton, Qt::NoModifier, pos);
    return static_cast<int>(i);
  }
  return -1;
}

// The widget pixel (Qt, top-left origin) of a display point (VTK, bottom-left origin).
QPoint WidgetPixel(StudioWindow* w, const Eigen::Vector2d& display) {
  const int* size = w->view()->renderWindow()->GetSize();
  const double ratio = w->view()->devicePixelRatioF();
  return QPoint(static_cast<int>(std::lround(display.x() / ratio)),
                static_cast<int>(std::lround((size[1] - 1 - display.y()) / ratio)));
}

QPoint WidgetPixelOf(StudioWindow* w, const Eigen::Vector3d& point_in_object) {
  return WidgetPixel(w, w->scene()->WorldToDisplay(point_in_object));
}

// A left-button drag on the 3D view through Qt's mouse events (QVTKOpenGLNativeWidget hands them
// to the VTK interactor): press at `path[0]`, move through the rest, release at the last point.
// `during` runs after the last move, before the release.
void DragOnView(StudioWindow* w, const std::vector<QPoint>& path,
                const std::function<void()>& during = nullptr) {
  QWidget* view = w->view();
  QTest::mousePress(view, Qt::LeftButton, Qt::NoModifier, path.front());
  for (size_t i = 1; i < path.size(); ++i) {
    QMouseEvent move(QEvent::MouseMove, path[i], view->mapToGlobal(path[i]), Qt::NoButton,
                     Qt::LeftButton, Qt::NoModifier);
    QApplication::sendEvent(view, &move);
  }
  if (during) during();
  QTest::mouseRelease(view, Qt::LeftButton, Qt::NoModifier, path.back());
  QApplication::processEvents();
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / M_PI;
}

void ExpectOrthonormal(const Grasp& g) {
  EXPECT_NEAR(g.approach_in_object.norm(), 1.0, 1e-12);
  EXPECT_NEAR(g.closing_in_object.norm(), 1.0, 1e-12);
  EXPECT_LT(std::abs(g.approach_in_object.dot(g.closing_in_object)), 1e-12);
}

double NearestPointDistance(const Model& model, const Eigen::Vector3d& p) {
  double best = 1e9;
  for (const auto& q : model.points_in_object) best = std::min(best, (q.cast<double>() - p).norm());
  return best;
}

TEST(Studio, BadCaptureShowsTheCommandLineMessage) {
  App();
  StudioWindow w(TestSettings("bad"));
  const fs::path dir = TempDir("bad_capture");
  fs::create_directories(dir / "left");
  std::string expected;
  try {
    Capture::Open(dir.string());
  } catch (const Error& e) {
    expected = e.what();
  }
  ASSERT_FALSE(expected.empty());
  QString error;
  EXPECT_FALSE(w.OpenCapture(QString::fromStdString(dir.string()), &error));
  EXPECT_EQ(error.toStdString(), expected);
}

TEST(Studio, OptionsFormIsTheBuildRegistry) {
  App();
  BuildOptions options;
  OptionRegistry registry;
  options.Register(&registry);
  OptionsForm form(&registry);
  EXPECT_EQ(form.num_rows(), static_cast<int>(registry.entries().size()));
  EXPECT_NE(form.FieldWidget("build.frame_step"), nullptr);
  EXPECT_NE(form.FieldWidget("features.type")->toolTip().indexOf("default"), -1);
  form.SetFieldText("build.max_point_error_px", "1.25");
  form.SetFieldText("build.frame_step", "2");
  std::string error;
  ASSERT_TRUE(form.Apply(&error)) << error;
  EXPECT_DOUBLE_EQ(options.max_point_error_px, 1.25);
  EXPECT_EQ(options.frame_step, 2);
  const fs::path file = TempDir("form") / "options.json";
  ASSERT_TRUE(form.SaveFile(file.string(), &error)) << error;
  form.SetFieldText("build.max_point_error_px", "abc");
  EXPECT_FALSE(form.Apply(&error));
  EXPECT_NE(error.find("build.max_point_error_px"), std::string::npos) << error;
  ASSERT_TRUE(form.LoadFile(file.string(), &error)) << error;
  EXPECT_EQ(static_cast<QLineEdit*>(form.FieldWidget("build.max_point_error_px"))->text(), "1.25");
}

TEST(Studio, BuildPlaceGraspUndoRedoSaveReloadAndVerify) {
  App();
  if (!fs::exists("samples/box_orbit/calibration.yaml"))
    GTEST_SKIP() << "samples/box_orbit missing";
  StudioWindow w(TestSettings("flow"));
  Show(&w);
  QString error;
  ASSERT_TRUE(w.OpenCapture("samples/box_orbit", &error)) << error.toStdString();
  EXPECT_EQ(w.frame_names().size(), 36u);
  Screenshot(&w, "studio_capture.png");

  w.tabs()->setCurrentIndex(1);
  ASSERT_TRUE(w.StartBuild(&error)) << error.toStdString();
  ASSERT_TRUE(w.WaitForBuild(180000));
  ASSERT_TRUE(w.has_model()) << w.last_build_message().toStdString();
  EXPECT_GT(w.model().num_points(), 200u);
  EXPECT_EQ(w.scene()->num_points(), static_cast<int>(w.model().num_points()));
  EXPECT_EQ(w.scene()->num_frustums(), static_cast<int>(w.model().views.size()));
  w.RenderView();
  Screenshot(&w, "studio_built.png");

  // Place a grasp by a simulated click: it lands on a model point.
  w.tabs()->setCurrentIndex(2);
  w.SetPlaceGraspMode(true);
  const int clicked = ClickAModelPoint(&w);
  ASSERT_GE(clicked, 0) << "no visible model point to click";
  ASSERT_EQ(w.model().grasps.size(), 1u);
  const Eigen::Vector3d placed = w.model().grasps[0].position_in_object;
  EXPECT_LT(NearestPointDistance(w.model(), placed), 1e-7);
  EXPECT_LT((placed - w.model().points_in_object[clicked].cast<double>()).norm(), 1e-7);
  EXPECT_EQ(w.scene()->num_grasp_actors(), 1);
  EXPECT_TRUE(fs::exists(w.autosave_path().toStdString()));  // Unsaved edit autosaved.
  w.RenderView();
  Screenshot(&w, "studio_grasp.png");

  // Undo / redo.
  w.undo_stack()->undo();
  EXPECT_TRUE(w.model().grasps.empty());
  EXPECT_EQ(w.scene()->num_grasp_actors(), 0);
  w.undo_stack()->redo();
  ASSERT_EQ(w.model().grasps.size(), 1u);
  EXPECT_LT((w.model().grasps[0].position_in_object - placed).norm(), 1e-12);
  // A numeric edit is one more undo step.
  Grasp edited = w.model().grasps[0];
  edited.name = "handle";
  edited.opening_width_m = 0.05;
  ASSERT_TRUE(w.ReplaceGraspEdit(0, edited, &error)) << error.toStdString();
  EXPECT_EQ(w.model().grasps[0].name, "handle");
  w.undo_stack()->undo();
  EXPECT_EQ(w.model().grasps[0].name, "grasp");
  w.undo_stack()->redo();

  // Save, reload, find the grasp.
  const fs::path file = TempDir("flow_save") / "box.agm";
  ASSERT_TRUE(w.SaveModel(QString::fromStdString(file.string()), &error)) << error.toStdString();
  EXPECT_FALSE(fs::exists(w.autosave_path().toStdString()));  // Saved: no autosave left.
  const Model reloaded = ReadModel(file.string());
  ASSERT_EQ(reloaded.grasps.size(), 1u);
  EXPECT_EQ(reloaded.grasps[0].name, "handle");
  EXPECT_NEAR(reloaded.grasps[0].opening_width_m, 0.05, 1e-12);
  EXPECT_LT((reloaded.grasps[0].position_in_object - placed).norm(), 1e-9);
  StudioWindow w2(TestSettings("flow2"));
  ASSERT_TRUE(w2.OpenModel(QString::fromStdString(file.string()), &error)) << error.toStdString();
  EXPECT_EQ(w2.model().grasps.size(), 1u);
  EXPECT_EQ(w2.scene()->num_grasp_actors(), 1);

  // Exports.
  EXPECT_TRUE(
      w.ExportModel("ply", QString::fromStdString((file.parent_path() / "m.ply").string()), &error))
      << error.toStdString();
  EXPECT_TRUE(fs::file_size(file.parent_path() / "m.ply") > 100u);

  // Verify on the rendered approach.
  if (fs::exists("samples/box_approach/calibration.yaml")) {
    w.tabs()->setCurrentIndex(3);
    ASSERT_TRUE(w.StartVerify("samples/box_approach", &error)) << error.toStdString();
    ASSERT_TRUE(w.WaitForVerify(180000));
    EXPECT_EQ(w.verify_frames(), 30);
    std::printf("verify: %d of %d frames detected\n", w.verify_found(), w.verify_frames());
    EXPECT_GE(w.verify_found(), 10);
    Screenshot(&w, "studio_verify.png");
  }
}

TEST(Studio, CancelledBuildLeavesNoModel) {
  App();
  if (!fs::exists("samples/box_orbit/calibration.yaml"))
    GTEST_SKIP() << "samples/box_orbit missing";
  StudioWindow w(TestSettings("cancel"));
  QString error;
  ASSERT_TRUE(w.OpenCapture("samples/box_orbit", &error)) << error.toStdString();
  ASSERT_TRUE(w.StartBuild(&error)) << error.toStdString();
  w.CancelBuild();
  ASSERT_TRUE(w.WaitForBuild(60000));
  EXPECT_EQ(w.last_build_message().toStdString(), "build cancelled");
  EXPECT_FALSE(w.has_model());
}

// A model whose points cover the five visible faces of the synth box (0.16 x 0.10 x 0.07 m).
Model TrueBoxModel() {
  Model m;
  m.name = "true-box";
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0, 0.0005);
  const Eigen::Vector3d size(0.16, 0.10, 0.07), h = 0.5 * size;
  for (int axis = 0; axis < 3; ++axis) {
    for (int side = (axis == 2 ? 1 : 0); side < 2; ++side) {
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      const Eigen::Vector3d lo(-h.x(), -h.y(), 0), hi(h.x(), h.y(), size.z());
      for (double a = lo[u]; a <= hi[u] + 1e-9; a += 0.004) {
        for (double b = lo[v]; b <= hi[v] + 1e-9; b += 0.004) {
          Eigen::Vector3d p;
          p[axis] = (side ? hi[axis] : lo[axis]) + noise(rng);
          p[u] = a;
          p[v] = b;
          m.points_in_object.push_back(p.cast<float>());
          m.colors.push_back({uint8_t(120 + 40 * axis), 120, uint8_t(200 - 60 * side)});
          m.observation_counts.push_back(3);
        }
      }
    }
  }
  m.bbox_min_in_object = {-h.x(), -h.y(), 0};
  m.bbox_max_in_object = {h.x(), h.y(), size.z()};
  return m;
}

TEST(Studio, SuggestAndAcceptAGrasp) {
  App();
  const fs::path file = TempDir("suggest") / "true_box.agm";
  WriteModel(TrueBoxModel(), file.string());
  StudioWindow w(TestSettings("suggest"));
  Show(&w);
  QString error;
  ASSERT_TRUE(w.OpenModel(QString::fromStdString(file.string()), &error)) << error.toStdString();
  w.tabs()->setCurrentIndex(2);
  ASSERT_TRUE(w.SuggestGraspsNow(&error)) << error.toStdString();
  ASSERT_FALSE(w.suggestions().empty());
  const GraspSuggestion& top = w.suggestions()[0];
  EXPECT_NEAR(top.width_m, 0.10, 0.002);
  EXPECT_EQ(w.scene()->num_suggestion_actors(), static_cast<int>(w.suggestions().size()));
  ASSERT_TRUE(w.AcceptSuggestion(0, &error)) << error.toStdString();
  ASSERT_EQ(w.model().grasps.size(), 1u);
  EXPECT_EQ(w.model().grasps[0].name, "suggested-1");
  EXPECT_NEAR(w.model().grasps[0].quality, top.score.total, 1e-12);
  ASSERT_TRUE(w.AcceptSuggestion(0, &error));  // Twice: a unique name.
  EXPECT_EQ(w.model().grasps[1].name, "suggested-1-2");
  w.undo_stack()->undo();
  EXPECT_EQ(w.model().grasps.size(), 1u);
  w.RenderView();
  Screenshot(&w, "studio_suggest.png");
  // Crop to the upper half: one undo step.
  ASSERT_TRUE(w.CropEdit({-1, -1, 0.035}, {1, 1, 1}, &error)) << error.toStdString();
  EXPECT_LT(w.model().num_points(), TrueBoxModel().num_points());
  w.undo_stack()->undo();
  EXPECT_EQ(w.model().num_points(), TrueBoxModel().num_points());
}

// The orientation handle, dragged with the mouse: the closing handle from a top view (the drag
// plane is then orthogonal to the approach axis, so the turn is exact), then the approach handle
// in the default view along an arc about the viewing direction (which keeps the handle in its
// drag plane). Each release is one undo step; undo restores the axes exactly.
TEST(Studio, DragTheGraspOrientationHandle) {
  App();
  const fs::path file = TempDir("handle") / "true_box.agm";
  WriteModel(TrueBoxModel(), file.string());
  StudioWindow w(TestSettings("handle"));
  Show(&w);
  QString error;
  ASSERT_TRUE(w.OpenModel(QString::fromStdString(file.string()), &error)) << error.toStdString();
  w.tabs()->setCurrentIndex(2);
  const Grasp g0 = MakeGrasp("top", {0.01, 0, 0.07}, {0, 0, -1}, {0, 1, 0}, 0.11);
  ASSERT_TRUE(w.AddGraspEdit(g0, &error)) << error.toStdString();
  ASSERT_EQ(w.selected_grasp(), 0);
  GraspHandle* handle = w.grasp_handle();
  ASSERT_TRUE(handle->visible());
  const int steps_before = w.undo_stack()->count();

  // 1. Closing axis, seen from straight above the grasp.
  vtkCamera* camera = w.scene()->renderer()->GetActiveCamera();
  const Eigen::Vector3d p = g0.position_in_object;
  camera->SetFocalPoint(p.data());
  camera->SetPosition(p.x(), p.y(), p.z() + 0.6);
  camera->SetViewUp(0, 1, 0);
  w.scene()->renderer()->ResetCameraClippingRange();
  w.RenderView();
  const double turn_deg = 40;
  const Eigen::Vector3d c_target =
      Eigen::AngleAxisd(turn_deg * M_PI / 180, g0.approach_in_object) * g0.closing_in_object;
  const Eigen::Vector3d h0 = GraspHandle::ClosingHandlePoint(g0);
  EXPECT_LT((handle->HandlePosition(GraspHandle::Part::kClosing) - h0).norm(), 1e-9);
  const double lc = (h0 - p).norm();
  std::vector<QPoint> path;
  for (int k = 0; k <= 8; ++k) {
    const Eigen::Vector3d c =
        Eigen::AngleAxisd(k / 8.0 * turn_deg * M_PI / 180, g0.approach_in_object) *
        g0.closing_in_object;
    path.push_back(WidgetPixelOf(&w, p + lc * c));
  }
  DragOnView(&w, path, [&] {
    // Mid-drag: the model is unchanged, the drawn gripper follows the handle.
    EXPECT_EQ(handle->dragging(), GraspHandle::Part::kClosing);
    EXPECT_EQ(w.model().grasps[0].closing_in_object, g0.closing_in_object);
    ASSERT_EQ(w.scene()->drawn_grasps().size(), 1u);
    EXPECT_NEAR(AngleDeg(w.scene()->drawn_grasps()[0].closing_in_object, c_target), 0, 1.5);
  });
  ASSERT_EQ(w.undo_stack()->count(), steps_before + 1);
  const Grasp g1 = w.model().grasps[0];
  std::printf("closing drag: turned %.2f deg (asked %.0f), error %.2f deg\n",
              AngleDeg(g1.closing_in_object, g0.closing_in_object), turn_deg,
              AngleDeg(g1.closing_in_object, c_target));
  EXPECT_NEAR(AngleDeg(g1.closing_in_object, c_target), 0, 1.0);
  EXPECT_LT(AngleDeg(g1.approach_in_object, g0.approach_in_object), 1e-9);
  EXPECT_EQ(g1.position_in_object, g0.position_in_object);
  EXPECT_EQ(g1.opening_width_m, g0.opening_width_m);
  ExpectOrthonormal(g1);
  EXPECT_EQ(w.scene()->drawn_grasps()[0].closing_in_object, g1.closing_in_object);
  // The handle snapped back onto the new axis.
  EXPECT_LT(
      (handle->HandlePosition(GraspHandle::Part::kClosing) - GraspHandle::ClosingHandlePoint(g1))
          .norm(),
      1e-9);

  // 2. Approach axis, in the default view: 30 deg about the viewing direction.
  w.scene()->ResetView();
  w.RenderView();
  Eigen::Vector3d view_dir;
  camera->GetDirectionOfProjection(view_dir.data());
  const double tilt_deg = 30;
  const Eigen::Vector3d s0 = GraspHandle::ApproachHandlePoint(g1);
  const double la = (s0 - p).norm();
  path.clear();
  for (int k = 0; k <= 10; ++k) {
    const Eigen::Vector3d a =
        Eigen::AngleAxisd(k / 10.0 * tilt_deg * M_PI / 180, view_dir) * g1.approach_in_object;
    path.push_back(WidgetPixelOf(&w, p - la * a));
  }
  const Eigen::Vector3d a_target =
      Eigen::AngleAxisd(tilt_deg * M_PI / 180, view_dir) * g1.approach_in_object;
  DragOnView(&w, path, [&] {
    EXPECT_EQ(handle->dragging(), GraspHandle::Part::kApproach);
    EXPECT_EQ(w.model().grasps[0].approach_in_object, g1.approach_in_object);
    EXPECT_NEAR(AngleDeg(w.scene()->drawn_grasps()[0].approach_in_object, a_target), 0, 1.5);
  });
  ASSERT_EQ(w.undo_stack()->count(), steps_before + 2);
  const Grasp g2 = w.model().grasps[0];
  // A turn about the viewing direction tilts an axis that is not orthogonal to it by less.
  const double expected_deg = AngleDeg(a_target, g1.approach_in_object);
  EXPECT_GT(expected_deg, 20);
  std::printf("approach drag: tilted %.2f deg (expected %.2f), error %.2f deg\n",
              AngleDeg(g2.approach_in_object, g1.approach_in_object), expected_deg,
              AngleDeg(g2.approach_in_object, a_target));
  EXPECT_NEAR(AngleDeg(g2.approach_in_object, g1.approach_in_object), expected_deg, 1.0);
  EXPECT_NEAR(AngleDeg(g2.approach_in_object, a_target), 0, 1.0);
  ExpectOrthonormal(g2);
  // The closing axis turned with the approach axis by the same smallest rotation.
  const Eigen::Vector3d c_turned =
      Eigen::Quaterniond::FromTwoVectors(g1.approach_in_object, g2.approach_in_object) *
      g1.closing_in_object;
  EXPECT_LT(AngleDeg(g2.closing_in_object, c_turned), 1e-6);
  w.RenderView();
  Screenshot(&w, "studio_handle.png");

  // A press away from the handles orbits the camera and edits nothing.
  const QPoint corner(30, 30);
  DragOnView(&w, {corner, corner + QPoint(40, 10), corner + QPoint(80, 20)});
  EXPECT_EQ(w.undo_stack()->count(), steps_before + 2);

  // Undo restores each step's axes exactly.
  w.undo_stack()->undo();
  EXPECT_EQ(w.model().grasps[0].approach_in_object, g1.approach_in_object);
  EXPECT_EQ(w.model().grasps[0].closing_in_object, g1.closing_in_object);
  w.undo_stack()->undo();
  EXPECT_EQ(w.model().grasps[0].approach_in_object, g0.approach_in_object);
  EXPECT_EQ(w.model().grasps[0].closing_in_object, g0.closing_in_object);
  EXPECT_LT(
      (handle->HandlePosition(GraspHandle::Part::kApproach) - GraspHandle::ApproachHandlePoint(g0))
          .norm(),
      1e-9);
  w.undo_stack()->redo();
  w.undo_stack()->redo();
  EXPECT_EQ(w.model().grasps[0].approach_in_object, g2.approach_in_object);
}

}  // namespace
}  // namespace aerograsp
