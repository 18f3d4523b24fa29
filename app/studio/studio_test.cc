// The studio end to end under Xvfb: open a capture, build, place a grasp with a simulated click on
// the 3D view, undo/redo, save and reload, suggest and accept, cancel a build, verify on a test
// capture. Screenshots are kept in <build>/test-artifacts/.
#include <cstdlib>
#include <filesystem>
#include <random>

#include <QVTKOpenGLNativeWidget.h>
#include <gtest/gtest.h>
#include <vtkRenderWindow.h>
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

}  // namespace
}  // namespace aerograsp
