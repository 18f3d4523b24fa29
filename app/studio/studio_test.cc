// The studio end to end under Xvfb: open a capture, build, place a grasp with a simulated click on
// the 3D view, undo/redo, save and reload, suggest and accept, cancel a build, verify on a test
// capture, the quality panel and the coverage sphere; the Save/Discard/Cancel question before
// unsaved edits are replaced (modal boxes answered by a timer, file dialogs through
// StudioSettings::choose_file), the file names proposed, the gripper limit, the toolbar's state,
// the Help menu and a Build tab that stays put; the Verify tab scored against the capture's gt.json
// (the numbers recomputed here and compared with `aerograsp detect --ground-truth`), its plots
// following the selected frame; the Grasps tab's registry spin boxes; exceptions in slots caught
// and shown. Screenshots are kept in <build>/test-artifacts/.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include <QVTKOpenGLNativeWidget.h>
#include <gtest/gtest.h>
#include <vtkBoxRepresentation.h>
#include <vtkBoxWidget2.h>
#include <vtkCamera.h>
#include <vtkProp.h>
#include <vtkPropCollection.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <Eigen/Geometry>
#include <QAction>
#include <QApplication>
#include <QDoubleSpinBox>
#include <QDragEnterEvent>
#include <QDropEvent>
#include <QElapsedTimer>
#include <QHeaderView>
#include <QLabel>
#include <QLineEdit>
#include <QMenu>
#include <QMessageBox>
#include <QMimeData>
#include <QPlainTextEdit>
#include <QProgressBar>
#include <QPushButton>
#include <QScrollBar>
#include <QSettings>
#include <QStatusBar>
#include <QSurfaceFormat>
#include <QTabWidget>
#include <QTableWidget>
#include <QTest>
#include <QThread>
#include <QTimer>
#include <QToolBar>
#include <QUndoStack>
#include <QWidgetAction>
#include <opencv2/imgproc.hpp>

#include "app/ground_truth.h"
#include "app/pose_error.h"
#include "app/studio/build_panel.h"
#include "app/studio/grasp_panel.h"
#include "app/studio/options_form.h"
#include "app/studio/qt_progress.h"
#include "app/studio/studio_common.h"
#include "app/studio/studio_window.h"
#include "app/studio/verify_panel.h"
#include "io/capture.h"
#include "io/error.h"
#include "io/model_io.h"
#include "io/rectify.h"
#include "modeling/build.h"
#include "modeling/quality.h"
#include "modeling/runtime/annotate.h"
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
    // Settings of the tests (recent files) go to a scratch folder, never the user's.
    const std::string settings =
        (fs::temp_directory_path() / "aerograsp_studio_test_qsettings").string();
    fs::remove_all(settings);
    QSettings::setPath(QSettings::NativeFormat, QSettings::UserScope,
                       QString::fromStdString(settings));
    auto* application = new QApplication(argc, argv);
    application->setQuitOnLastWindowClosed(false);  // Tests close windows.
    return application;
  }();
  return app;
}

fs::path ArtifactDir() {
  const char* bin = std::getenv("AEROGRASP_BINARY_DIR");
  fs::path dir = fs::path(bin ? bin : fs::temp_directory_path().string()) / "test-artifacts";
  fs::create_directories(dir);
  return dir;
}

fs::path StudioTempDir(const std::string& name) {
  fs::path dir = fs::temp_directory_path() / ("aerograsp_studio_test_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

StudioSettings TestSettings(const std::string& name) {
  StudioSettings s;
  s.ask_restore_autosave = false;
  s.show_dialogs = false;
  s.autosave_path =
      QString::fromStdString((StudioTempDir("settings_" + name) / "autosave.agm").string());
  s.settings_organization = "aerograsp-test";
  s.settings_application = QString::fromStdString("studio_test_" + name);
  s.ask_unsaved = false;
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

// A modal message box answered as a user would: once it is shown, its `button` is clicked.
struct BoxAnswer {
  bool shown = false;
  QString title, text;
};
std::shared_ptr<BoxAnswer> AnswerNextMessageBox(QMessageBox::StandardButton button) {
  auto answer = std::make_shared<BoxAnswer>();
  auto* timer = new QTimer;
  auto tries = std::make_shared<int>(0);
  QObject::connect(timer, &QTimer::timeout, [timer, button, answer, tries] {
    auto* box = qobject_cast<QMessageBox*>(QApplication::activeModalWidget());
    if (!box && ++*tries < 500) return;  // 10 s at most.
    timer->stop();
    timer->deleteLater();
    if (!box) return;
    answer->shown = true;
    answer->title = box->windowTitle();
    answer->text = box->text();
    QAbstractButton* b = box->button(button);
    if (b) {
      QTest::mouseClick(b, Qt::LeftButton);
    } else {
      box->reject();
    }
  });
  timer->start(20);
  return answer;
}

QAction* ActionNamed(StudioWindow* w, const QString& name) { return w->findChild<QAction*>(name); }

QPushButton* ButtonNamed(QWidget* parent, const QString& text) {
  for (QPushButton* b : parent->findChildren<QPushButton*>())
    if (b->text() == text) return b;
  return nullptr;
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
  const fs::path dir = StudioTempDir("bad_capture");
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
  const fs::path file = StudioTempDir("form") / "options.json";
  ASSERT_TRUE(form.SaveFile(file.string(), &error)) << error;
  form.SetFieldText("build.max_point_error_px", "abc");
  EXPECT_FALSE(form.Apply(&error));
  EXPECT_NE(error.find("build.max_point_error_px"), std::string::npos) << error;
  ASSERT_TRUE(form.LoadFile(file.string(), &error)) << error;
  EXPECT_EQ(static_cast<QLineEdit*>(form.FieldWidget("build.max_point_error_px"))->text(), "1.25");
}

TEST(Studio, VerifyFormIsTheDetectRegistry) {
  App();
  StudioWindow w(TestSettings("verify_form"));
  // The registration of `aerograsp detect` (app/cmd_detect.cc), in its order.
  CaptureOptions capture;
  DetectOptions detect;
  OptionRegistry registry;
  capture.Register(&registry);
  detect.Register(&registry);
  OptionsForm* form = w.verify_form();
  ASSERT_EQ(form->num_rows(), static_cast<int>(registry.entries().size()));
  for (const OptionRegistry::Entry& e : registry.entries()) {
    QWidget* field = form->FieldWidget(e.name);
    ASSERT_NE(field, nullptr) << e.name;
    EXPECT_NE(field->toolTip().indexOf(QString::fromStdString(e.help)), -1) << e.name;
    EXPECT_NE(field->toolTip().indexOf("default"), -1) << e.name;
  }
  EXPECT_NE(form->FieldWidget("detect.min_inliers"), nullptr);
  EXPECT_NE(form->FieldWidget("stereo.max_depth_m"), nullptr);
  EXPECT_NE(form->FieldWidget("arm.mount_tx_m"), nullptr);
  EXPECT_EQ(form->FieldWidget("build.frame_step"), nullptr);  // A build option is not here.
}

// A click on row `row` of `table` (scrolled into sight first), as a user selects it.
void ClickRow(QTableWidget* table, int row) {
  table->scrollToItem(table->item(row, 0));
  QApplication::processEvents();
  QTest::mouseClick(table->viewport(), Qt::LeftButton, Qt::NoModifier,
                    table->visualItemRect(table->item(row, 0)).center());
}

// The pixels of column `x` of `plot` (as drawn now) in the selected-frame marker's colour.
int MarkerPixels(FramePlot* plot, int x) {
  const QImage image = plot->grab().toImage();
  int n = 0;
  for (int y = 0; y < image.height(); ++y) {
    const QColor c = image.pixelColor(x, y);
    n += std::abs(c.red() - 255) < 30 && std::abs(c.green() - 214) < 30 && c.blue() < 110;
  }
  return n;
}

double MedianOf(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

// The Verify tab after a run on samples/box_approach (which holds a gt.json): each frame's error
// against the ground truth, recomputed here from gt.json, in the table and the error plot; the
// summary's medians equal those of `aerograsp detect --ground-truth` on the same model and
// options; the plots mark the frame selected in the table, a click on a plot selects it in the
// table; the frame is the annotated image `detect --annotate` draws, at a readable size; the
// table's columns fit their contents.
void CheckVerifyAgainstGroundTruth(StudioWindow* w, const fs::path& model_file) {
  VerifyPanel* verify = w->verify_panel();
  ASSERT_TRUE(verify->has_ground_truth()) << verify->summary()->text().toStdString();
  const GroundTruth gt = ReadGroundTruth("samples/box_approach/gt.json");
  QTableWidget* table = verify->table();
  ASSERT_EQ(table->rowCount(), w->verify_frames());
  EXPECT_FALSE(table->isColumnHidden(VerifyPanel::kCentreErrorMm));
  const auto& errors = verify->error_plot()->series();
  ASSERT_EQ(errors.size(), 2u);
  std::vector<double> centre_mm, rotation_deg;
  for (int i = 0; i < w->verify_frames(); ++i) {
    const VerifyPanel::Frame& f = verify->frames()[i];
    const GroundTruth::Frame& truth = gt.frames.at(f.name);
    const QString centre_text = table->item(i, VerifyPanel::kCentreErrorMm)->text();
    if (!truth.present || !f.detection.found) {
      EXPECT_EQ(centre_text, "-") << f.name;
      EXPECT_FALSE(std::isfinite(errors[0].values[i])) << f.name;
      continue;
    }
    const Eigen::Vector4d centre = gt.centre_in_object.homogeneous();
    const double mm =
        1000 * ((f.detection.camera_from_object * centre) - (truth.left_from_object * centre))
                   .head<3>()
                   .norm();
    const double deg = RotationErrorDeg(truth.left_from_object.topLeftCorner<3, 3>(),
                                        f.detection.camera_from_object.topLeftCorner<3, 3>());
    EXPECT_NEAR(centre_text.toDouble(), mm, 0.0051) << f.name;
    EXPECT_NEAR(table->item(i, VerifyPanel::kRotationErrorDeg)->text().toDouble(), deg, 0.0051)
        << f.name;
    EXPECT_NEAR(errors[0].values[i], mm, 1e-9);
    EXPECT_NEAR(errors[1].values[i], deg, 1e-9);
    centre_mm.push_back(mm);
    rotation_deg.push_back(deg);
  }
  ASSERT_GE(centre_mm.size(), 10u);
  const double median_mm = MedianOf(centre_mm), median_deg = MedianOf(rotation_deg);
  std::printf(
      "verify vs gt.json: %zu poses scored, centre error median %.2f mm, max %.2f mm; "
      "rotation error median %.2f deg, max %.2f deg\n",
      centre_mm.size(), median_mm, *std::max_element(centre_mm.begin(), centre_mm.end()),
      median_deg, *std::max_element(rotation_deg.begin(), rotation_deg.end()));
  EXPECT_LT(median_mm, 10.0);  // The README's run: 2.2 mm.
  EXPECT_LT(median_deg, 3.0);
  EXPECT_NEAR(verify->scores().median_centre_mm, median_mm, 1e-9);
  EXPECT_NEAR(verify->scores().median_rotation_deg, median_deg, 1e-9);
  EXPECT_EQ(verify->scores().found_with_object, static_cast<int>(centre_mm.size()));
  const QString summary = verify->summary()->text();
  EXPECT_NE(summary.indexOf(QString("centre error median %1 mm").arg(median_mm, 0, 'f', 2)), -1)
      << summary.toStdString();
  EXPECT_NE(summary.indexOf(QString("rotation error median %1 deg").arg(median_deg, 0, 'f', 2)), -1)
      << summary.toStdString();
  EXPECT_NE(verify->error_plot()->left_label().indexOf("mm"), -1);
  EXPECT_NE(verify->error_plot()->right_label().indexOf("deg"), -1);
  EXPECT_NE(verify->pose_plot()->left_label().indexOf("mm"), -1);

  // The command line on the same model and options scores the same.
  const char* bin = std::getenv("AEROGRASP_BIN");
  if (bin && fs::exists(bin)) {
    const fs::path out = StudioTempDir("verify_cli") / "summary.json";
    const std::string command = std::string(bin) + " --json detect '" + model_file.string() +
                                "' samples/box_approach --ground-truth "
                                "samples/box_approach/gt.json --detect.match_ratio 0.85 "
                                "--detect.min_inliers 9 -o '" +
                                (out.parent_path() / "lines.jsonl").string() + "' > '" +
                                out.string() + "' 2>/dev/null";
    ASSERT_EQ(std::system(command.c_str()), 0) << command;
    std::ifstream in(out);
    const nlohmann::json cli = nlohmann::json::parse(in)["models"][0]["ground_truth"];
    const double cli_mm = cli["centre_error_mm"]["median"].get<double>();
    const double cli_deg = cli["rotation_error_deg"]["median"].get<double>();
    std::printf(
        "aerograsp detect --ground-truth: centre error median %.2f mm, rotation %.2f "
        "deg\n",
        cli_mm, cli_deg);
    EXPECT_NEAR(verify->scores().median_centre_mm, cli_mm, 0.05);
    EXPECT_NEAR(verify->scores().median_rotation_deg, cli_deg, 0.05);
    EXPECT_EQ(verify->scores().found_with_object, cli["found"].get<int>());
  }

  // The selected frame: marked in both plots, and the other way round.
  ClickRow(table, 7);
  EXPECT_EQ(table->currentRow(), 7);
  EXPECT_EQ(verify->pose_plot()->selected(), 7);
  EXPECT_EQ(verify->error_plot()->selected(), 7);
  FramePlot* plot = verify->error_plot();
  const int x7 = static_cast<int>(std::lround(plot->FrameX(7)));
  const int x20 = static_cast<int>(std::lround(plot->FrameX(20)));
  const int area_height = plot->height() - 70;  // Less the legend, the ticks and "frame".
  std::printf("error plot %d x %d px\n", plot->width(), plot->height());
  EXPECT_GT(MarkerPixels(plot, x7), area_height);
  EXPECT_LT(MarkerPixels(plot, x20), 5);
  QTest::mouseClick(plot, Qt::LeftButton, Qt::NoModifier, QPoint(x20, plot->height() / 2));
  EXPECT_EQ(table->currentRow(), 20);
  EXPECT_EQ(verify->pose_plot()->selected(), 20);
  EXPECT_GT(MarkerPixels(plot, x20), area_height);
  EXPECT_LT(MarkerPixels(plot, x7), 5);

  // The frame shown is `detect --annotate`'s drawing of it, at a readable size.
  const auto capture = Capture::Open("samples/box_approach");
  const RectifiedStereo rectified = RectifiedStereo::Compute(capture->calibration());
  cv::Mat annotated;
  rectified.RectifyLeft(capture->Read(20).left, &annotated);
  DrawDetection(verify->frames()[20].detection, w->model(), rectified, &annotated);
  DrawLegend(&annotated);
  EXPECT_TRUE(verify->image_view()->image() == ToQImage(annotated));
  const QRect shown = verify->image_view()->ImageRect();
  std::printf("verify frame shown at %d x %d px (image %d x %d)\n", shown.width(), shown.height(),
              annotated.cols, annotated.rows);
  EXPECT_GE(shown.width(), 560);

  // Every column as wide as its header and its cells; the rows scroll.
  for (int c = 0; c < table->columnCount(); ++c) {
    if (table->isColumnHidden(c)) continue;
    EXPECT_GE(table->columnWidth(c), table->horizontalHeader()->sectionSizeHint(c)) << c;
    for (int r = 0; r < table->rowCount(); ++r) {
      EXPECT_GE(table->columnWidth(c),
                table->fontMetrics().horizontalAdvance(table->item(r, c)->text()) + 6)
          << "column " << c << " row " << r;
    }
  }
  EXPECT_GT(table->verticalScrollBar()->maximum(), 0);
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
  // The build's quality report: in the panel, and as the coverage sphere when switched on.
  EXPECT_TRUE(w.scene()->has_coverage());
  EXPECT_TRUE(w.quality_panel()->isVisible());
  EXPECT_NE(w.quality_panel()->text().indexOf("verdict"), -1);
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
  const fs::path file = StudioTempDir("flow_save") / "box.agm";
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

  // Verify on the rendered approach, with two values changed in the Verify form.
  if (fs::exists("samples/box_approach/calibration.yaml")) {
    w.tabs()->setCurrentIndex(3);
    w.verify_form()->SetFieldText("detect.match_ratio", "0.85");
    w.verify_form()->SetFieldText("detect.min_inliers", "9");
    ASSERT_TRUE(w.StartVerify("samples/box_approach", &error)) << error.toStdString();
    ASSERT_TRUE(w.WaitForVerify(180000));
    EXPECT_EQ(w.verify_frames(), 30);
    std::printf("verify: %d of %d frames detected\n", w.verify_found(), w.verify_frames());
    EXPECT_GE(w.verify_found(), 10);
    EXPECT_DOUBLE_EQ(w.verify_detector_options().match_ratio, 0.85);
    EXPECT_EQ(w.verify_detector_options().min_inliers, 9);
    CheckVerifyAgainstGroundTruth(&w, file);
    Screenshot(&w, "studio_verify.png");
    // A bad value names the option and runs nothing; an impossible inlier count finds nothing.
    w.verify_form()->SetFieldText("detect.match_ratio", "often");
    EXPECT_FALSE(w.StartVerify("samples/box_approach", &error));
    EXPECT_NE(error.indexOf("detect.match_ratio"), -1) << error.toStdString();
    w.verify_form()->SetFieldText("detect.match_ratio", "0.85");
    w.verify_form()->SetFieldText("detect.min_inliers", "100000");
    ASSERT_TRUE(w.StartVerify("samples/box_approach", &error)) << error.toStdString();
    ASSERT_TRUE(w.WaitForVerify(180000));
    EXPECT_EQ(w.verify_frames(), 30);
    EXPECT_EQ(w.verify_found(), 0);
    EXPECT_EQ(w.verify_detector_options().min_inliers, 100000);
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

// Repeated builds in one window session, driven through the Build tab's buttons: build, build
// again, press Build in the very moment a build finishes, cancel a running build and build again.
// Each build must complete and replace the model; the stage bars are those of the last build
// only, and no progress object of an ended build is left behind. (The studio used to keep every
// build's progress object with a connection to buildFinished that touched that build's last stage
// bar, deleted by the next build: a use-after-free in libQt5Widgets on the second build.)
class BuildSession {
 public:
  explicit BuildSession(StudioWindow* w) : w_(w) {
    for (QPushButton* b : w->tabs()->widget(1)->findChildren<QPushButton*>()) {
      if (b->text() == "Build") build_ = b;
      if (b->text() == "Cancel") cancel_ = b;
    }
    QObject::connect(w, &StudioWindow::buildFinished, w, [this](bool ok, const QString& message) {
      results_.push_back({ok, message.toStdString()});
      if (build_on_finish_) {
        build_on_finish_ = false;
        Click(build_);  // Inside the finished signal, as early as a user could.
        started_on_finish_ = w_->building();
      }
    });
  }
  QPushButton* build() const { return build_; }
  QPushButton* cancel() const { return cancel_; }
  static void Click(QPushButton* button) {
    ASSERT_NE(button, nullptr);
    ASSERT_TRUE(button->isVisible());
    QTest::mouseClick(button, Qt::LeftButton);
  }
  // Processes events until `n` builds have finished in this session.
  bool WaitForFinished(size_t n, int timeout_ms) {
    return WaitUntil([&] { return results_.size() >= n; }, timeout_ms);
  }
  bool WaitUntil(const std::function<bool()>& done, int timeout_ms) {
    QElapsedTimer timer;
    timer.start();
    while (!done()) {
      if (timer.elapsed() > timeout_ms) return false;
      QApplication::processEvents(QEventLoop::AllEvents, 50);
      QThread::msleep(5);
    }
    QApplication::processEvents();
    QCoreApplication::sendPostedEvents(nullptr, QEvent::DeferredDelete);
    return true;
  }
  int StageBars() const {
    return static_cast<int>(w_->tabs()->widget(1)->findChildren<QProgressBar*>().size());
  }
  int ProgressObjects() const { return static_cast<int>(w_->findChildren<QtProgress*>().size()); }

  struct Result {
    bool ok;
    std::string message;
  };
  std::vector<Result> results_;
  bool build_on_finish_ = false;
  bool started_on_finish_ = false;

 private:
  StudioWindow* w_;
  QPushButton* build_ = nullptr;
  QPushButton* cancel_ = nullptr;
};

TEST(Studio, BuildTwiceAndThriceInOneSession) {
  App();
  if (!fs::exists("samples/box_orbit/calibration.yaml"))
    GTEST_SKIP() << "samples/box_orbit missing";
  StudioWindow w(TestSettings("rebuild"));
  Show(&w);
  QString error;
  ASSERT_TRUE(w.OpenCapture("samples/box_orbit", &error)) << error.toStdString();
  w.tabs()->setCurrentIndex(1);
  QApplication::processEvents();
  BuildSession session(&w);
  ASSERT_NE(session.build(), nullptr);
  ASSERT_NE(session.cancel(), nullptr);

  // First build.
  BuildSession::Click(session.build());
  ASSERT_TRUE(w.building());
  ASSERT_TRUE(session.WaitForFinished(1, 240000));
  ASSERT_TRUE(session.results_[0].ok) << session.results_[0].message;
  ASSERT_TRUE(w.has_model());
  const size_t built_points = w.model().num_points();
  EXPECT_GT(built_points, 200u);
  const int stage_bars = session.StageBars();
  EXPECT_GT(stage_bars, 1);
  EXPECT_LE(session.ProgressObjects(), 1);
  // Crop the model so that the next build visibly replaces it (and clears the undo stack).
  ASSERT_TRUE(w.CropEdit({-1, -1, 0.035}, {1, 1, 1}, &error)) << error.toStdString();
  const size_t cropped_points = w.model().num_points();
  ASSERT_LT(cropped_points, built_points);
  ASSERT_EQ(w.undo_stack()->count(), 1);

  // Second build; when it finishes, Build is pressed at once: the third build.
  session.build_on_finish_ = true;
  BuildSession::Click(session.build());
  ASSERT_TRUE(session.WaitForFinished(3, 480000));
  EXPECT_TRUE(session.started_on_finish_);
  for (size_t i = 1; i < 3; ++i) EXPECT_TRUE(session.results_[i].ok) << session.results_[i].message;
  EXPECT_FALSE(w.building());
  ASSERT_TRUE(w.has_model());
  EXPECT_GT(w.model().num_points(), cropped_points);
  EXPECT_EQ(w.scene()->num_points(), static_cast<int>(w.model().num_points()));
  EXPECT_EQ(w.undo_stack()->count(), 0);
  EXPECT_EQ(session.StageBars(), stage_bars);
  EXPECT_LE(session.ProgressObjects(), 1);
  EXPECT_TRUE(session.build()->isEnabled());
  EXPECT_FALSE(session.cancel()->isEnabled());
  w.RenderView();
  Screenshot(&w, "studio_rebuilt.png");
}

TEST(Studio, CancelThenBuildAgainInOneSession) {
  App();
  if (!fs::exists("samples/box_orbit/calibration.yaml"))
    GTEST_SKIP() << "samples/box_orbit missing";
  StudioWindow w(TestSettings("cancel_rebuild"));
  Show(&w);
  QString error;
  ASSERT_TRUE(w.OpenCapture("samples/box_orbit", &error)) << error.toStdString();
  w.tabs()->setCurrentIndex(1);
  QApplication::processEvents();
  BuildSession session(&w);

  // A build cancelled with the Cancel button once its first stage runs.
  BuildSession::Click(session.build());
  ASSERT_TRUE(session.WaitUntil([&] { return session.StageBars() > 0 || !w.building(); }, 60000));
  ASSERT_TRUE(session.cancel()->isEnabled());
  BuildSession::Click(session.cancel());
  ASSERT_TRUE(session.WaitForFinished(1, 120000));
  EXPECT_FALSE(session.results_[0].ok);
  EXPECT_EQ(session.results_[0].message, "build cancelled");
  ASSERT_NE(w.stage_bar(), nullptr);
  EXPECT_EQ(w.stage_bar()->text(), "cancelled");  // Not left at the percent it had reached.
  EXPECT_FALSE(w.has_model());
  EXPECT_LE(session.ProgressObjects(), 1);
  // Cancel where it sits, now disabled: nothing happens.
  EXPECT_FALSE(session.cancel()->isEnabled());
  BuildSession::Click(session.cancel());
  QApplication::processEvents();

  // Build again: it completes and its stage bars replace the cancelled build's.
  BuildSession::Click(session.build());
  ASSERT_TRUE(session.WaitForFinished(2, 240000));
  ASSERT_TRUE(session.results_[1].ok) << session.results_[1].message;
  ASSERT_TRUE(w.has_model());
  EXPECT_GT(w.model().num_points(), 200u);
  const int stage_bars = session.StageBars();
  EXPECT_GT(stage_bars, 1);
  EXPECT_LE(session.ProgressObjects(), 1);

  // Cancel a build of a window that has a model: the model stays; then a last build.
  BuildSession::Click(session.build());
  ASSERT_TRUE(w.building());
  BuildSession::Click(session.cancel());
  ASSERT_TRUE(session.WaitForFinished(3, 120000));
  EXPECT_EQ(session.results_[2].message, "build cancelled");
  EXPECT_TRUE(w.has_model());
  BuildSession::Click(session.build());
  ASSERT_TRUE(session.WaitForFinished(4, 240000));
  ASSERT_TRUE(session.results_[3].ok) << session.results_[3].message;
  EXPECT_EQ(session.StageBars(), stage_bars);
  EXPECT_LE(session.ProgressObjects(), 1);
  EXPECT_EQ(w.scene()->num_points(), static_cast<int>(w.model().num_points()));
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

// TrueBoxModel seen from a ring of 12 views at 35 deg elevation, each observing 60 points, with
// a quality report from AssessModel flagged partial with one problem.
Model TrueBoxWithQuality() {
  Model m = TrueBoxModel();
  m.camera = {640, 360, 400, 320, 180, 0.12};
  const Eigen::Vector3d centre = 0.5 * (m.bbox_min_in_object + m.bbox_max_in_object);
  for (int k = 0; k < 12; ++k) {
    const double az = (-165 + 30 * k) * M_PI / 180, el = 35 * M_PI / 180;
    const Eigen::Vector3d d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
    const Eigen::Vector3d camera = centre + 0.5 * d, z = -d;
    const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized(), y = z.cross(x);
    ModelingView v;
    v.name = "view" + std::to_string(k);
    v.left_rect_from_object.block<1, 3>(0, 0) = x.transpose();
    v.left_rect_from_object.block<1, 3>(1, 0) = y.transpose();
    v.left_rect_from_object.block<1, 3>(2, 0) = z.transpose();
    v.left_rect_from_object.block<3, 1>(0, 3) = -v.left_rect_from_object.block<3, 3>(0, 0) * camera;
    m.views.push_back(v);
    for (uint32_t p = 0; p < 60; ++p)
      m.observations.push_back({(40 * k + p) % uint32_t(m.num_points()), uint32_t(k), 0, 1, 1});
  }
  BuildQuality q = AssessModel(m, 0.6, {1.0, 1.002, 0.999}, "support plane", {});
  q.problems.push_back("a test problem: the frames disagree");
  q.partial = true;
  m.statistics["quality"] = q.ToJson();
  return m;
}

// The quality panel and the "Coverage sphere" switch: a partial model shows its flag and
// problem, the sphere appears when switched on; an older model without a report says so and
// draws none.
TEST(Studio, CoverageSphereAndQualityPanel) {
  App();
  const fs::path dir = StudioTempDir("coverage");
  WriteModel(TrueBoxWithQuality(), (dir / "with_report.agm").string());
  WriteModel(TrueBoxModel(), (dir / "old.agm").string());
  StudioWindow w(TestSettings("coverage"));
  Show(&w);
  EXPECT_FALSE(w.quality_panel()->isVisible());  // No model yet.
  QString error;
  ASSERT_TRUE(w.OpenModel(QString::fromStdString((dir / "with_report.agm").string()), &error))
      << error.toStdString();
  const QString text = w.quality_panel()->text();
  EXPECT_TRUE(w.quality_panel()->isVisible());
  EXPECT_NE(text.indexOf("PARTIAL"), -1) << text.toStdString();
  EXPECT_NE(text.indexOf("a test problem: the frames disagree"), -1) << text.toStdString();
  EXPECT_NE(text.indexOf("12 views"), -1) << text.toStdString();
  EXPECT_TRUE(w.scene()->has_coverage());
  EXPECT_FALSE(w.coverage_action()->isChecked());  // Off at start.
  EXPECT_FALSE(w.scene()->coverage_visible());

  w.coverage_action()->trigger();  // As a click on the toolbar button.
  EXPECT_TRUE(w.coverage_action()->isChecked());
  EXPECT_TRUE(w.scene()->coverage_visible());
  EXPECT_NE(w.quality_panel()->text().indexOf("sphere:"), -1);
  // The 12 views at 35 deg elevation lie in row 4 (30 to 60 deg), one per azimuth bin.
  const BuildQuality q = BuildQuality::FromJson(w.model().statistics["quality"]);
  for (int a = 0; a < BuildQuality::kAzimuthBins; ++a)
    EXPECT_EQ(q.views_per_cell[static_cast<size_t>(4 * BuildQuality::kAzimuthBins + a)], 1);
  w.RenderView();
  Screenshot(&w, "studio_coverage.png");

  // An older model: no sphere, and the panel says why; the switch stays on for the next model.
  ASSERT_TRUE(w.OpenModel(QString::fromStdString((dir / "old.agm").string()), &error))
      << error.toStdString();
  EXPECT_FALSE(w.scene()->has_coverage());
  EXPECT_FALSE(w.scene()->coverage_visible());
  EXPECT_NE(w.quality_panel()->text().indexOf("No quality report"), -1);
  EXPECT_TRUE(w.coverage_action()->isChecked());
  ASSERT_TRUE(w.OpenModel(QString::fromStdString((dir / "with_report.agm").string()), &error));
  EXPECT_TRUE(w.scene()->coverage_visible());
  w.SetShowCoverage(false);
  EXPECT_FALSE(w.coverage_action()->isChecked());
  EXPECT_FALSE(w.scene()->coverage_visible());
  // The toolbar's colouring (and --coloring): image, observation count, precision.
  w.SetColoring(2);
  EXPECT_EQ(w.scene()->coloring(), PointColoring::kPrecision);
  w.SetColoring(0);
  EXPECT_EQ(w.scene()->coloring(), PointColoring::kImage);
}

TEST(Studio, SuggestAndAcceptAGrasp) {
  App();
  const fs::path file = StudioTempDir("suggest") / "true_box.agm";
  WriteModel(TrueBoxModel(), file.string());
  StudioWindow w(TestSettings("suggest"));
  Show(&w);
  QString error;
  ASSERT_TRUE(w.OpenModel(QString::fromStdString(file.string()), &error)) << error.toStdString();
  w.tabs()->setCurrentIndex(2);
  ASSERT_TRUE(w.SuggestGraspsNow(&error)) << error.toStdString();
  ASSERT_FALSE(w.suggestions().empty());
  const GraspSuggestion top = w.suggestions()[0];  // A copy: accepting takes it off the list.
  EXPECT_NEAR(top.width_m, 0.10, 0.002);
  EXPECT_EQ(w.scene()->num_suggestion_actors(), static_cast<int>(w.suggestions().size()));
  ASSERT_TRUE(w.AcceptSuggestion(0, &error)) << error.toStdString();
  ASSERT_EQ(w.model().grasps.size(), 1u);
  EXPECT_EQ(w.model().grasps[0].name, "suggested-1");
  EXPECT_NEAR(w.model().grasps[0].quality, top.score.total, 1e-12);
  const std::string next = w.suggestions().at(0).grasp.name;  // The accepted one left the list.
  ASSERT_TRUE(w.AcceptSuggestion(0, &error));
  EXPECT_EQ(w.model().grasps[1].name, next);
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
  const fs::path file = StudioTempDir("handle") / "true_box.agm";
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

// Drags the top-face handle of the crop box down through the interactor, applies the crop and
// checks the model against the points inside the dragged box; undo brings every point back.
TEST(Studio, CropBoxDragReSegmentsTheModel) {
  App();
  const Model truth = TrueBoxModel();
  const fs::path file = StudioTempDir("crop") / "true_box.agm";
  WriteModel(truth, file.string());
  StudioWindow w(TestSettings("crop"));
  Show(&w);
  QString error;
  ASSERT_TRUE(w.OpenModel(QString::fromStdString(file.string()), &error)) << error.toStdString();
  w.ShowCropBox(true);
  ASSERT_NE(w.crop_widget(), nullptr);
  ASSERT_TRUE(w.crop_widget()->GetEnabled());
  w.RenderView();
  auto* rep = static_cast<vtkBoxRepresentation*>(w.crop_widget()->GetRepresentation());
  double b0[6];
  std::copy(rep->GetBounds(), rep->GetBounds() + 6, b0);
  const Eigen::Vector3d top((b0[0] + b0[1]) / 2, (b0[2] + b0[3]) / 2, b0[5]);
  std::vector<QPoint> path;
  for (int k = 0; k <= 6; ++k)
    path.push_back(WidgetPixelOf(&w, top - Eigen::Vector3d(0, 0, 0.005 * k)));
  DragOnView(&w, path);
  double b1[6];
  std::copy(rep->GetBounds(), rep->GetBounds() + 6, b1);
  std::printf("crop drag: top face %.1f -> %.1f mm\n", 1000 * b0[5], 1000 * b1[5]);
  EXPECT_LT(b1[5], b0[5] - 0.015);  // The face followed the 30 mm drag (seen at an angle).
  EXPECT_GT(b1[5], b0[5] - 0.045);
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(b1[i], b0[i], 1e-9) << "bound " << i;
  size_t inside = 0;
  for (const Eigen::Vector3f& p : truth.points_in_object) {
    inside += p.x() >= b1[0] && p.x() <= b1[1] && p.y() >= b1[2] && p.y() <= b1[3] &&
              p.z() >= b1[4] && p.z() <= b1[5];
  }
  ASSERT_LT(inside, truth.num_points());
  const int steps = w.undo_stack()->count();
  ASSERT_TRUE(w.ApplyCrop(&error)) << error.toStdString();
  EXPECT_EQ(w.undo_stack()->count(), steps + 1);
  EXPECT_EQ(w.model().num_points(), inside);
  EXPECT_EQ(w.scene()->num_points(), static_cast<int>(inside));
  EXPECT_LE(w.model().bbox_max_in_object.z(), b1[5]);
  EXPECT_FALSE(w.crop_widget()->GetEnabled());
  w.undo_stack()->undo();
  EXPECT_EQ(w.model().num_points(), truth.num_points());
  EXPECT_NEAR(w.model().bbox_max_in_object.z(), truth.bbox_max_in_object.z(), 1e-12);
}

// A window edits grasps and is destroyed without saving (a crash: no close, no save); the next
// window offers the autosave back, answered through the settings hook.
TEST(Studio, AutosaveIsOfferedBackAfterACrash) {
  App();
  const fs::path file = StudioTempDir("autosave") / "true_box.agm";
  WriteModel(TrueBoxModel(), file.string());
  const QString model_path = QString::fromStdString(file.string());
  StudioSettings settings = TestSettings("autosave");
  QString error;
  {
    auto w = std::make_unique<StudioWindow>(settings);
    ASSERT_TRUE(w->OpenModel(model_path, &error)) << error.toStdString();
    ASSERT_TRUE(
        w->AddGraspEdit(MakeGrasp("rim", {0.0, 0.05, 0.06}, {0, 0, -1}, {0, 1, 0}, 0.03), &error));
    ASSERT_TRUE(w->AddGraspEdit(MakeGrasp("side", {0.08, 0.0, 0.035}, {-1, 0, 0}, {0, 1, 0}, 0.11),
                                &error));
  }
  ASSERT_TRUE(fs::exists(settings.autosave_path.toStdString()));
  EXPECT_TRUE(ReadModel(file.string()).grasps.empty());  // The model file was never saved.

  settings.ask_restore_autosave = true;
  QString asked;
  settings.restore_autosave = [&](const QString& source) {
    asked = source;
    return true;
  };
  StudioWindow w2(settings);
  for (int i = 0; i < 5 && !w2.has_model(); ++i) QApplication::processEvents();
  EXPECT_EQ(asked, model_path);
  ASSERT_TRUE(w2.has_model());
  ASSERT_EQ(w2.model().grasps.size(), 2u);
  EXPECT_EQ(w2.model().grasps[0].name, "rim");
  EXPECT_EQ(w2.model().grasps[1].name, "side");
  EXPECT_EQ(w2.model().grasps[1].approach_in_object, Eigen::Vector3d(-1, 0, 0));
  EXPECT_TRUE(w2.windowTitle().endsWith("*")) << w2.windowTitle().toStdString();
  EXPECT_TRUE(w2.windowTitle().contains(model_path)) << w2.windowTitle().toStdString();
  EXPECT_FALSE(w2.recent_files().contains(settings.autosave_path));
  // Saving clears the autosave; a declined offer clears it too and opens nothing.
  ASSERT_TRUE(w2.SaveModel(model_path, &error)) << error.toStdString();
  EXPECT_FALSE(fs::exists(settings.autosave_path.toStdString()));
  EXPECT_EQ(ReadModel(file.string()).grasps.size(), 2u);
  WriteModel(TrueBoxModel(), settings.autosave_path.toStdString());
  settings.restore_autosave = [](const QString&) { return false; };
  StudioWindow w3(settings);
  for (int i = 0; i < 5; ++i) QApplication::processEvents();
  EXPECT_FALSE(w3.has_model());
  EXPECT_FALSE(fs::exists(settings.autosave_path.toStdString()));
}

TEST(Studio, RecentFilesMostRecentFirstAndReopen) {
  App();
  const fs::path dir = StudioTempDir("recent");
  Model a = TrueBoxModel(), b = TrueBoxModel();
  a.name = "box-a";
  b.name = "box-b";
  b.points_in_object.resize(100);
  b.colors.resize(100);
  b.observation_counts.resize(100);
  const QString path_a = QString::fromStdString((dir / "a.agm").string());
  const QString path_b = QString::fromStdString((dir / "b.agm").string());
  WriteModel(a, path_a.toStdString());
  WriteModel(b, path_b.toStdString());
  const StudioSettings settings = TestSettings("recent");
  QSettings(settings.settings_organization, settings.settings_application).clear();
  StudioWindow w(settings);
  QString error;
  EXPECT_TRUE(w.recent_files().isEmpty());
  ASSERT_TRUE(w.OpenModel(path_a, &error)) << error.toStdString();
  ASSERT_TRUE(w.OpenModel(path_b, &error)) << error.toStdString();
  EXPECT_EQ(w.recent_files(), QStringList({path_b, path_a}));
  const QList<QAction*> actions = w.recent_menu()->actions();
  ASSERT_EQ(actions.size(), 2);
  EXPECT_EQ(actions[0]->text(), path_b);
  EXPECT_EQ(actions[1]->text(), path_a);
  EXPECT_EQ(w.model().name, "box-b");
  actions[1]->trigger();  // Reopen a.agm from the menu.
  EXPECT_EQ(w.model().name, "box-a");
  EXPECT_EQ(w.model().num_points(), a.num_points());
  EXPECT_EQ(w.recent_files(), QStringList({path_a, path_b}));
  EXPECT_EQ(w.recent_menu()->actions().front()->text(), path_a);
  // A new window reads the same list; the user's own settings scope is not touched.
  StudioWindow w2(settings);
  EXPECT_EQ(w2.recent_files(), QStringList({path_a, path_b}));
  EXPECT_EQ(w2.recent_menu()->actions().size(), 2);
  StudioSettings user;
  EXPECT_FALSE(QSettings(user.settings_organization, user.settings_application)
                   .value("recent")
                   .toStringList()
                   .contains(path_a));
}

TEST(Studio, DroppingACaptureFolderOpensIt) {
  App();
  if (!fs::exists("samples/box_orbit/calibration.yaml"))
    GTEST_SKIP() << "samples/box_orbit missing";
  StudioWindow w(TestSettings("drop"));
  Show(&w);
  QMimeData text;
  text.setText("not a file");
  QDragEnterEvent refuse(QPoint(300, 300), Qt::CopyAction, &text, Qt::LeftButton, Qt::NoModifier);
  QApplication::sendEvent(&w, &refuse);
  EXPECT_FALSE(refuse.isAccepted());

  QMimeData mime;
  const QString folder = QString::fromStdString(fs::absolute("samples/box_orbit").string());
  mime.setUrls({QUrl::fromLocalFile(folder)});
  QDragEnterEvent enter(QPoint(300, 300), Qt::CopyAction, &mime, Qt::LeftButton, Qt::NoModifier);
  QApplication::sendEvent(&w, &enter);
  EXPECT_TRUE(enter.isAccepted());
  QDropEvent drop(QPointF(300, 300), Qt::CopyAction, &mime, Qt::LeftButton, Qt::NoModifier);
  QApplication::sendEvent(&w, &drop);
  EXPECT_EQ(w.frame_names().size(), 36u);
  EXPECT_TRUE(w.windowTitle().contains("box_orbit")) << w.windowTitle().toStdString();
  EXPECT_EQ(w.recent_files().value(0), folder);
}

// Unsaved edits are not thrown away: Build and Open ask "Save changes to X?"; Cancel keeps the
// edit and the model, Discard goes on, Save writes the model file first. Closing asks the same.
TEST(Studio, UnsavedEditsAskBeforeBuildOpenAndClose) {
  App();
  if (!fs::exists("samples/box_orbit/calibration.yaml"))
    GTEST_SKIP() << "samples/box_orbit missing";
  const fs::path dir = StudioTempDir("unsaved");
  const fs::path box = dir / "true_box.agm", other = dir / "other.agm";
  WriteModel(TrueBoxModel(), box.string());
  Model other_model = TrueBoxModel();
  other_model.name = "other";
  WriteModel(other_model, other.string());
  StudioSettings settings = TestSettings("unsaved");
  settings.ask_unsaved = true;
  int dialogs = 0;
  settings.choose_file = [&](const QString&, const QString&, const QString&) {
    ++dialogs;
    return QString();
  };
  StudioWindow w(settings);
  Show(&w);
  QString error;
  ASSERT_TRUE(w.OpenCapture("samples/box_orbit", &error)) << error.toStdString();
  ASSERT_TRUE(w.OpenModel(QString::fromStdString(box.string()), &error)) << error.toStdString();
  const Grasp g = MakeGrasp("top", {0.0, 0.0, 0.07}, {0, 0, -1}, {0, 1, 0}, 0.11);
  ASSERT_TRUE(w.AddGraspEdit(g, &error)) << error.toStdString();
  EXPECT_TRUE(w.windowTitle().endsWith("*"));
  w.tabs()->setCurrentIndex(1);
  QApplication::processEvents();
  QPushButton* build = ButtonNamed(w.tabs()->widget(1), "Build");
  ASSERT_NE(build, nullptr);

  // Build, Cancel: nothing starts, the edit and the model stay.
  auto answer = AnswerNextMessageBox(QMessageBox::Cancel);
  QTest::mouseClick(build, Qt::LeftButton);
  ASSERT_TRUE(answer->shown);
  EXPECT_EQ(answer->text, "Save changes to true_box.agm?");
  EXPECT_FALSE(w.building());
  ASSERT_EQ(w.model().grasps.size(), 1u);
  EXPECT_EQ(w.model().name, "true-box");
  EXPECT_TRUE(w.windowTitle().endsWith("*"));

  // Open another model, Cancel: false with no error; then Discard: it opens.
  answer = AnswerNextMessageBox(QMessageBox::Cancel);
  EXPECT_FALSE(w.OpenModel(QString::fromStdString(other.string()), &error));
  EXPECT_TRUE(answer->shown);
  EXPECT_TRUE(error.isEmpty()) << error.toStdString();
  EXPECT_EQ(w.model().name, "true-box");
  EXPECT_EQ(w.model().grasps.size(), 1u);
  answer = AnswerNextMessageBox(QMessageBox::Discard);
  ASSERT_TRUE(w.OpenModel(QString::fromStdString(other.string()), &error)) << error.toStdString();
  EXPECT_TRUE(answer->shown);
  EXPECT_EQ(w.model().name, "other");
  EXPECT_TRUE(ReadModel(box.string()).grasps.empty());  // Discarded, never written.

  // Open with Save: the edited model is written to its file, then the other one opens.
  ASSERT_TRUE(w.AddGraspEdit(g, &error)) << error.toStdString();
  answer = AnswerNextMessageBox(QMessageBox::Save);
  ASSERT_TRUE(w.OpenModel(QString::fromStdString(box.string()), &error)) << error.toStdString();
  EXPECT_TRUE(answer->shown);
  EXPECT_EQ(answer->text, "Save changes to other.agm?");
  EXPECT_EQ(ReadModel(other.string()).grasps.size(), 1u);
  EXPECT_EQ(w.model().name, "true-box");

  // Build with Save: written, then the build starts; with Discard: the build starts too.
  ASSERT_TRUE(w.AddGraspEdit(g, &error)) << error.toStdString();
  answer = AnswerNextMessageBox(QMessageBox::Save);
  QTest::mouseClick(build, Qt::LeftButton);
  EXPECT_TRUE(answer->shown);
  EXPECT_TRUE(w.building());
  EXPECT_EQ(ReadModel(box.string()).grasps.size(), 1u);
  w.CancelBuild();
  ASSERT_TRUE(w.WaitForBuild(60000));
  ASSERT_TRUE(
      w.AddGraspEdit(MakeGrasp("two", {0.0, 0.01, 0.07}, {0, 0, -1}, {0, 1, 0}, 0.11), &error))
      << error.toStdString();
  answer = AnswerNextMessageBox(QMessageBox::Discard);
  QTest::mouseClick(build, Qt::LeftButton);
  EXPECT_TRUE(answer->shown);
  EXPECT_TRUE(w.building());
  EXPECT_EQ(ReadModel(box.string()).grasps.size(), 1u);  // Not saved.
  w.CancelBuild();
  ASSERT_TRUE(w.WaitForBuild(60000));
  EXPECT_EQ(dialogs, 0);  // The model has its file: Save asked for no name.

  // Edited while a build runs: the end of the build asks; Cancel keeps the edited model.
  const size_t grasps = w.model().grasps.size();
  answer = AnswerNextMessageBox(QMessageBox::Discard);
  QTest::mouseClick(build, Qt::LeftButton);
  ASSERT_TRUE(w.building());
  ASSERT_TRUE(
      w.AddGraspEdit(MakeGrasp("three", {0.0, 0.02, 0.07}, {0, 0, -1}, {0, 1, 0}, 0.11), &error))
      << error.toStdString();
  QTest::qWait(50);  // The first question (Discard at the start) is answered by now.
  ASSERT_TRUE(answer->shown);
  answer = AnswerNextMessageBox(QMessageBox::Cancel);
  ASSERT_TRUE(w.WaitForBuild(240000));
  EXPECT_TRUE(answer->shown);
  EXPECT_EQ(w.model().name, "true-box");
  EXPECT_EQ(w.model().grasps.size(), grasps + 1);
  EXPECT_NE(w.last_build_message().indexOf("not loaded"), -1)
      << w.last_build_message().toStdString();

  // Close: Cancel keeps the window open, Discard closes it.
  answer = AnswerNextMessageBox(QMessageBox::Cancel);
  EXPECT_FALSE(w.close());
  EXPECT_TRUE(answer->shown);
  EXPECT_TRUE(w.isVisible());
  answer = AnswerNextMessageBox(QMessageBox::Discard);
  EXPECT_TRUE(w.close());
  EXPECT_TRUE(answer->shown);
  EXPECT_FALSE(w.isVisible());
}

// Save as / Export go through the file dialog seam: the extension is added when missing, the
// dialog proposes `<model name>.<ext>` beside the model, and with no model nothing is asked and
// the user is told why.
TEST(Studio, FileDialogsAddTheExtensionAndProposeAName) {
  App();
  const fs::path dir = StudioTempDir("dialogs");
  const fs::path file = dir / "true_box.agm";
  WriteModel(TrueBoxModel(), file.string());
  StudioSettings settings = TestSettings("dialogs");
  settings.show_dialogs = true;
  QString answer_name, proposed, kind;
  settings.choose_file = [&](const QString& k, const QString&, const QString& p) {
    kind = k;
    proposed = p;
    return answer_name.isEmpty() ? QString()
                                 : QString::fromStdString((dir / "").string()) + answer_name;
  };
  StudioWindow w(settings);
  Show(&w);

  // No model: Export says so (message box and status bar) and opens no dialog.
  answer_name = "nothing";
  auto box = AnswerNextMessageBox(QMessageBox::Ok);
  ActionNamed(&w, "export_ply")->trigger();
  EXPECT_TRUE(box->shown);
  EXPECT_TRUE(box->text.startsWith("No model open")) << box->text.toStdString();
  EXPECT_TRUE(w.statusBar()->currentMessage().startsWith("No model open"));
  EXPECT_TRUE(kind.isEmpty());
  EXPECT_FALSE(fs::exists(dir / "nothing.ply"));

  QString error;
  ASSERT_TRUE(w.OpenModel(QString::fromStdString(file.string()), &error)) << error.toStdString();
  answer_name = "box";
  ActionNamed(&w, "save_as")->trigger();
  EXPECT_EQ(kind, "save");
  EXPECT_EQ(proposed.toStdString(), (dir / "true-box.agm").string());
  EXPECT_TRUE(fs::exists(dir / "box.agm"));
  EXPECT_FALSE(fs::exists(dir / "box"));
  EXPECT_EQ(ReadModel((dir / "box.agm").string()).num_points(), TrueBoxModel().num_points());
  EXPECT_TRUE(w.windowTitle().contains("box.agm")) << w.windowTitle().toStdString();

  answer_name = "pts";
  ActionNamed(&w, "export_ply")->trigger();
  EXPECT_EQ(proposed.toStdString(), (dir / "true-box.ply").string());
  EXPECT_TRUE(fs::exists(dir / "pts.ply"));
  EXPECT_FALSE(fs::exists(dir / "pts"));
  answer_name = "kept.agm";  // An extension given is kept as it is.
  ActionNamed(&w, "save_as")->trigger();
  EXPECT_TRUE(fs::exists(dir / "kept.agm"));
  EXPECT_FALSE(fs::exists(dir / "kept.agm.agm"));

  // A new build's model is proposed beside its capture, named after it.
  if (fs::exists("samples/box_orbit/calibration.yaml")) {
    StudioWindow w2(TestSettings("dialogs2"));
    ASSERT_TRUE(w2.OpenCapture("samples/box_orbit", &error)) << error.toStdString();
    EXPECT_EQ(w2.ProposedPath("agm").toStdString(),
              (fs::absolute("samples") / "box_orbit.agm").string());
  }
}

// Grasp edits stay within the gripper, an edited pose drops the suggestion's score, and an
// accepted suggestion leaves the list (drawn once, as a grasp).
TEST(Studio, GraspEditsRespectTheGripperAndTheSuggestions) {
  App();
  const fs::path file = StudioTempDir("grasp_edits") / "true_box.agm";
  WriteModel(TrueBoxModel(), file.string());
  StudioWindow w(TestSettings("grasp_edits"));
  Show(&w);
  QString error;
  ASSERT_TRUE(w.OpenModel(QString::fromStdString(file.string()), &error)) << error.toStdString();
  w.tabs()->setCurrentIndex(2);
  EXPECT_NEAR(w.gripper_max_opening_m(), 0.12, 1e-9);

  // 200 mm with a 120 mm gripper: refused, by the API and in the table.
  EXPECT_FALSE(w.AddGraspEdit(MakeGrasp("wide", {0, 0, 0.07}, {0, 0, -1}, {0, 1, 0}, 0.2), &error));
  EXPECT_NE(error.indexOf("gripper"), -1) << error.toStdString();
  EXPECT_TRUE(w.model().grasps.empty());
  ASSERT_TRUE(w.AddGraspEdit(MakeGrasp("top", {0, 0, 0.07}, {0, 0, -1}, {0, 1, 0}, 0.08), &error));
  w.grasp_table()->item(0, 4)->setText("200");  // As typed into the opening cell.
  for (int i = 0; i < 5; ++i) QApplication::processEvents();
  EXPECT_DOUBLE_EQ(w.model().grasps[0].opening_width_m, 0.08);
  EXPECT_EQ(w.grasp_table()->item(0, 4)->text(), "80.0");
  EXPECT_NE(w.statusBar()->currentMessage().indexOf("wider than the gripper"), -1)
      << w.statusBar()->currentMessage().toStdString();
  w.grasp_table()->item(0, 4)->setText("100");
  for (int i = 0; i < 5; ++i) QApplication::processEvents();
  EXPECT_DOUBLE_EQ(w.model().grasps[0].opening_width_m, 0.1);
  ASSERT_TRUE(w.RemoveGraspEdit(0));

  // Accept: the suggestion leaves the list and the 3D view's suggestions.
  ASSERT_TRUE(w.SuggestGraspsNow(&error)) << error.toStdString();
  const size_t n = w.suggestions().size();
  ASSERT_GE(n, 2u);
  const Grasp accepted = w.suggestions()[0].grasp;
  ASSERT_TRUE(w.AcceptSuggestion(0, &error)) << error.toStdString();
  EXPECT_EQ(w.suggestions().size(), n - 1);
  EXPECT_EQ(w.scene()->num_suggestion_actors(), static_cast<int>(n - 1));
  for (const GraspSuggestion& s : w.suggestions())
    EXPECT_GT((s.grasp.position_in_object - accepted.position_in_object).norm() +
                  (s.grasp.closing_in_object - accepted.closing_in_object).norm(),
              1e-9);
  ASSERT_EQ(w.model().grasps.size(), 1u);
  EXPECT_GE(w.model().grasps[0].quality, 0);

  // Turned with the Grasps tab's button: scored again for the new axes (ScoreGrasp): 15 deg off
  // the faces' normals, inside the 21.8 deg friction cone, so it still holds, less well.
  // Selected as a user does: a click on its row.
  QTableWidget* table = w.grasp_table();
  QTest::mouseClick(table->viewport(), Qt::LeftButton, Qt::NoModifier,
                    table->visualItemRect(table->item(0, 0)).center());
  ASSERT_EQ(w.selected_grasp(), 0);
  QPushButton* turn = ButtonNamed(w.tabs()->widget(2), "Turn closing axis 15 deg");
  ASSERT_NE(turn, nullptr);
  QTest::mouseClick(turn, Qt::LeftButton);
  EXPECT_GT(AngleDeg(w.model().grasps[0].closing_in_object, accepted.closing_in_object), 14);
  const double accepted_quality = accepted.quality;
  EXPECT_GT(w.model().grasps[0].quality, 0.1);
  EXPECT_LT(w.model().grasps[0].quality, accepted_quality - 0.05);
  EXPECT_EQ(w.grasp_table()->item(0, 5)->text(),
            QString::number(w.model().grasps[0].quality, 'f', 2));
  w.undo_stack()->undo();
  EXPECT_NEAR(w.model().grasps[0].quality, accepted_quality, 1e-12);
  w.RenderView();
  Screenshot(&w, "studio_tab_grasps.png");
}

int VisibleProps(StudioWindow* w) {
  int n = 0;
  vtkPropCollection* props = w->scene()->renderer()->GetViewProps();
  props->InitTraversal();
  while (vtkProp* p = props->GetNextProp()) n += p->GetVisibility() ? 1 : 0;
  return n;
}

// The toolbar shows what is drawn: Cameras after reopening a model, Apply crop only while there
// is a box to apply; Verify without a model says so before asking for a folder.
TEST(Studio, ToolbarAndVerifyShowTheRealState) {
  App();
  const fs::path file = StudioTempDir("state") / "views.agm";
  WriteModel(TrueBoxWithQuality(), file.string());
  StudioSettings settings = TestSettings("state");
  settings.show_dialogs = true;
  int dialogs = 0;
  settings.choose_file = [&](const QString&, const QString&, const QString&) {
    ++dialogs;
    return QString();
  };
  StudioWindow w(settings);
  Show(&w);

  w.tabs()->setCurrentIndex(3);
  QPushButton* verify = ButtonNamed(w.tabs()->widget(3), "Run the detector on a test capture...");
  ASSERT_NE(verify, nullptr);
  auto box = AnswerNextMessageBox(QMessageBox::Ok);
  QTest::mouseClick(verify, Qt::LeftButton);
  EXPECT_TRUE(box->shown);
  EXPECT_TRUE(box->text.startsWith("No model open")) << box->text.toStdString();
  EXPECT_EQ(dialogs, 0);

  QString error;
  ASSERT_TRUE(w.OpenModel(QString::fromStdString(file.string()), &error)) << error.toStdString();
  ASSERT_GT(w.scene()->num_frustums(), 0);
  QAction* cameras = nullptr;
  QAction* apply = nullptr;
  QAction* crop = nullptr;
  for (QAction* a : w.findChild<QToolBar*>()->actions()) {
    if (a->text() == "Cameras") cameras = a;
    if (a->text() == "Apply crop") apply = a;
    if (a->text() == "Crop box") crop = a;
  }
  ASSERT_TRUE(cameras && apply && crop);
  const int with_cameras = VisibleProps(&w);
  cameras->trigger();
  EXPECT_FALSE(cameras->isChecked());
  EXPECT_EQ(VisibleProps(&w), with_cameras - 1);
  ASSERT_TRUE(w.OpenModel(QString::fromStdString(file.string()), &error)) << error.toStdString();
  EXPECT_FALSE(cameras->isChecked());
  EXPECT_EQ(VisibleProps(&w), with_cameras - 1);  // Still no frustums drawn.
  cameras->trigger();
  EXPECT_EQ(VisibleProps(&w), with_cameras);

  EXPECT_FALSE(apply->isEnabled());  // No box to apply yet.
  w.ShowCropBox(true);
  EXPECT_TRUE(apply->isEnabled());
  ASSERT_TRUE(w.ApplyCrop(&error)) << error.toStdString();
  EXPECT_FALSE(crop->isChecked());
  EXPECT_FALSE(apply->isEnabled());
}

// The Help menu, the shortcuts and a tooltip on every toolbar button.
TEST(Studio, HelpMenuShortcutsAndTooltips) {
  App();
  StudioWindow w(TestSettings("help"));
  Show(&w);
  ASSERT_NE(ActionNamed(&w, "open_model"), nullptr);
  EXPECT_EQ(ActionNamed(&w, "open_model")->shortcut(), QKeySequence("Ctrl+O"));
  EXPECT_EQ(ActionNamed(&w, "save")->shortcut(), QKeySequence("Ctrl+S"));
  EXPECT_EQ(ActionNamed(&w, "build")->shortcut(), QKeySequence("Ctrl+B"));
  EXPECT_EQ(ActionNamed(&w, "open_capture")->shortcut(), QKeySequence("Ctrl+Shift+O"));
  for (const char* name : {"help_about", "help_workflow", "help_shortcuts"})
    ASSERT_NE(ActionNamed(&w, name), nullptr) << name;
  auto box = AnswerNextMessageBox(QMessageBox::Ok);
  ActionNamed(&w, "help_about")->trigger();
  ASSERT_TRUE(box->shown);
  EXPECT_NE(box->text.indexOf(AEROGRASP_VERSION), -1) << box->text.toStdString();
  box = AnswerNextMessageBox(QMessageBox::Close);
  ActionNamed(&w, "help_workflow")->trigger();
  ASSERT_TRUE(box->shown);
  for (const char* step : {"Open a capture", "Build", "Add grasps", "Verify", "Save"})
    EXPECT_NE(box->text.indexOf(step), -1) << step;
  box = AnswerNextMessageBox(QMessageBox::Close);
  ActionNamed(&w, "help_shortcuts")->trigger();
  ASSERT_TRUE(box->shown);
  EXPECT_NE(box->text.indexOf("Ctrl+B"), -1);

  int buttons = 0;
  for (QAction* a : w.findChild<QToolBar*>()->actions()) {
    if (a->isSeparator()) continue;
    ++buttons;
    if (auto* widget_action = qobject_cast<QWidgetAction*>(a)) {
      EXPECT_FALSE(widget_action->defaultWidget()->toolTip().isEmpty());
      continue;
    }
    if (!a->text().isEmpty()) {
      EXPECT_NE(a->toolTip(), a->text()) << a->text().toStdString() << ": no tooltip";
    } else {
      QWidget* widget = w.findChild<QToolBar*>()->widgetForAction(a);
      ASSERT_NE(widget, nullptr);
      EXPECT_FALSE(widget->toolTip().isEmpty());
    }
  }
  EXPECT_GE(buttons, 10);
}

// The Build tab's buttons stay where they are while the stages come in; the log ends with the
// summary in words, not a JSON dump. Then a screenshot of each tab.
TEST(Studio, BuildButtonsStayPutAndTheLogReads) {
  App();
  if (!fs::exists("samples/box_orbit/calibration.yaml"))
    GTEST_SKIP() << "samples/box_orbit missing";
  StudioWindow w(TestSettings("panel"));
  Show(&w);
  QString error;
  ASSERT_TRUE(w.OpenCapture("samples/box_orbit", &error)) << error.toStdString();
  Screenshot(&w, "studio_tab_capture.png");
  w.tabs()->setCurrentIndex(1);
  QTest::qWait(200);  // The tab's first layout.
  BuildSession session(&w);
  const QPoint build_at = session.build()->mapToGlobal(QPoint(0, 0));
  const QPoint cancel_at = session.cancel()->mapToGlobal(QPoint(0, 0));
  BuildSession::Click(session.build());
  int moved = 0, checks = 0;
  ASSERT_TRUE(session.WaitUntil(
      [&] {
        ++checks;
        moved += session.build()->mapToGlobal(QPoint(0, 0)) != build_at ||
                 session.cancel()->mapToGlobal(QPoint(0, 0)) != cancel_at;
        return !session.results_.empty();
      },
      240000));
  ASSERT_TRUE(session.results_[0].ok) << session.results_[0].message;
  EXPECT_GT(session.StageBars(), 3);
  EXPECT_EQ(moved, 0) << "of " << checks << " checks";
  EXPECT_EQ(session.build()->mapToGlobal(QPoint(0, 0)), build_at);
  EXPECT_EQ(session.cancel()->mapToGlobal(QPoint(0, 0)), cancel_at);
  const QStringList lines = w.build_log()->toPlainText().split('\n');
  for (const QString& line : lines) EXPECT_FALSE(line.startsWith("{")) << line.toStdString();
  EXPECT_TRUE(lines.last().startsWith("built ")) << lines.last().toStdString();
  EXPECT_NE(w.build_log()->toPlainText().indexOf("\nframes "), -1);
  EXPECT_NE(w.build_log()->toPlainText().indexOf("\ntime "), -1);
  // The built model's views, frame by frame: its own numbers, drawn.
  const FramePlot* plot = w.build_panel()->view_plot();
  ASSERT_EQ(plot->series().size(), 2u);
  ASSERT_EQ(plot->num_frames(), static_cast<int>(w.model().views.size()));
  EXPECT_EQ(plot->num_frames(), 36);
  for (size_t i = 0; i < w.model().views.size(); ++i) {
    EXPECT_EQ(plot->series()[0].values[i], w.model().views[i].mean_reprojection_error_px);
    EXPECT_EQ(plot->series()[1].values[i], w.model().views[i].num_observations);
    EXPECT_GT(plot->series()[0].values[i], 0.05) << i;
    EXPECT_LT(plot->series()[0].values[i], 2.0) << i;
  }
  // Drawn: the error line's orange is on screen.
  const QImage drawn = const_cast<FramePlot*>(plot)->grab().toImage();
  int orange = 0;
  for (int y = 0; y < drawn.height(); ++y) {
    for (int x = 0; x < drawn.width(); ++x) {
      const QColor c = drawn.pixelColor(x, y);
      orange += std::abs(c.red() - 255) < 20 && std::abs(c.green() - 150) < 20 && c.blue() < 80;
    }
  }
  EXPECT_GT(orange, 100);
  Screenshot(&w, "studio_tab_build.png");
  w.tabs()->setCurrentIndex(2);
  QString suggest_error;
  w.SuggestGraspsNow(&suggest_error);
  if (!w.suggestions().empty()) w.AcceptSuggestion(0, &suggest_error);
  w.RenderView();
  Screenshot(&w, "studio_tab_grasps_built.png");
  w.tabs()->setCurrentIndex(3);
  QApplication::processEvents();
  if (fs::exists("samples/box_approach/calibration.yaml")) {
    ASSERT_TRUE(w.StartVerify("samples/box_approach", &error)) << error.toStdString();
    ASSERT_TRUE(w.WaitForVerify(180000));
    w.verify_panel()->SelectFrame(12);
    QApplication::processEvents();
  }
  Screenshot(&w, "studio_tab_verify.png");
}

// The Grasps tab's gripper and friction come from the registry of `aerograsp grasp suggest`
// (GraspSuggestOptions::Register): the same ranges (the length shown in mm), defaults and help;
// a value typed into them is what the gripper check and the suggestions use.
TEST(Studio, GraspSpinBoxesAreTheRegistrysOptions) {
  App();
  GraspSuggestOptions defaults;
  OptionRegistry registry;
  defaults.Register(&registry);
  StudioWindow w(TestSettings("grasp_registry"));
  Show(&w);
  w.tabs()->setCurrentIndex(StudioWindow::kGraspsTab);
  auto* width = w.tabs()->widget(2)->findChild<QDoubleSpinBox*>("gripper.max_opening_m");
  auto* friction = w.tabs()->widget(2)->findChild<QDoubleSpinBox*>("grasp.friction");
  ASSERT_NE(width, nullptr);
  ASSERT_NE(friction, nullptr);
  const OptionRegistry::Entry* width_entry = registry.Find("gripper.max_opening_m");
  const OptionRegistry::Entry* friction_entry = registry.Find("grasp.friction");
  EXPECT_DOUBLE_EQ(width->minimum(), 1000 * width_entry->min);
  EXPECT_DOUBLE_EQ(width->maximum(), 1000 * width_entry->max);
  EXPECT_DOUBLE_EQ(width->value(), 1000 * defaults.gripper.max_opening_m);
  EXPECT_EQ(width->suffix(), " mm");
  EXPECT_DOUBLE_EQ(friction->minimum(), friction_entry->min);
  EXPECT_DOUBLE_EQ(friction->maximum(), friction_entry->max);
  EXPECT_DOUBLE_EQ(friction->value(), defaults.friction);
  EXPECT_NE(width->toolTip().indexOf(QString::fromStdString(width_entry->help)), -1);
  EXPECT_NE(friction->toolTip().indexOf("--grasp.friction"), -1);
  std::printf("gripper %.1f-%.1f mm, friction %.2f-%.2f\n", width->minimum(), width->maximum(),
              friction->minimum(), friction->maximum());

  // Typed as a user types: 60 mm; then an 80 mm opening is wider than the gripper.
  width->selectAll();
  QTest::keyClicks(width, "60");
  QTest::keyClick(width, Qt::Key_Enter);
  EXPECT_DOUBLE_EQ(w.gripper_max_opening_m(), 0.06);
  const fs::path file = StudioTempDir("grasp_registry") / "true_box.agm";
  WriteModel(TrueBoxModel(), file.string());
  QString error;
  ASSERT_TRUE(w.OpenModel(QString::fromStdString(file.string()), &error)) << error.toStdString();
  EXPECT_FALSE(
      w.AddGraspEdit(MakeGrasp("wide", {0, 0, 0.07}, {0, 0, -1}, {0, 1, 0}, 0.08), &error));
  EXPECT_NE(error.indexOf("60.0 mm"), -1) << error.toStdString();
  // Friction 8 (above the old hand-made limit of 5) reaches the suggestions.
  friction->selectAll();
  QTest::keyClicks(friction, "8");
  QTest::keyClick(friction, Qt::Key_Enter);
  EXPECT_DOUBLE_EQ(friction->value(), 8.0);
  width->selectAll();
  QTest::keyClicks(width, "120");
  QTest::keyClick(width, Qt::Key_Enter);
  ASSERT_TRUE(w.SuggestGraspsNow(&error)) << error.toStdString();
  for (const GraspSuggestion& s : w.suggestions()) {
    EXPECT_LE(s.cone_angle_deg, std::atan(8.0) * 180 / M_PI + 1e-9);
  }
}

// One catch policy: a slot's exception is caught and shown, OpenCV's in words (not its source
// file), and the window goes on. A real cv::Exception (OpenCV refusing an empty image) through
// the helper every slot uses, then bad files through the slots that read them: a gt.json that is
// not one (the run goes on unscored) and an options file that is not JSON.
TEST(Studio, SlotExceptionsAreCaughtAndShown) {
  App();
  StudioWindow w(TestSettings("catch"));
  Show(&w);
  w.Guard("Convert", [] {
    cv::Mat empty, gray;
    cv::cvtColor(empty, gray, cv::COLOR_BGR2GRAY);
  });
  const QString shown = w.statusBar()->currentMessage();
  std::printf("shown: %s\n", shown.toStdString().c_str());
  EXPECT_TRUE(shown.startsWith("Convert: OpenCV: ")) << shown.toStdString();
  EXPECT_NE(shown.indexOf("cvtColor"), -1) << shown.toStdString();
  EXPECT_EQ(shown.indexOf(".cpp"), -1) << shown.toStdString();
  EXPECT_NE(w.build_log()->toPlainText().indexOf("Convert: OpenCV: "), -1);

  // A capture with a broken gt.json: the run goes on without scores and says why.
  if (fs::exists("samples/box_approach/calibration.yaml")) {
    const fs::path capture = StudioTempDir("catch_capture");
    fs::create_directories(capture / "left");
    fs::create_directories(capture / "right");
    fs::copy_file("samples/box_approach/calibration.yaml", capture / "calibration.yaml");
    for (const char* name : {"000010.jpg", "000011.jpg"}) {
      fs::copy_file(fs::path("samples/box_approach/left") / name, capture / "left" / name);
      fs::copy_file(fs::path("samples/box_approach/right") / name, capture / "right" / name);
    }
    std::ofstream(capture / "gt.json") << "{\"frames\": [";
    const fs::path model = StudioTempDir("catch_model") / "true_box.agm";
    WriteModel(TrueBoxModel(), model.string());
    QString error;
    ASSERT_TRUE(w.OpenModel(QString::fromStdString(model.string()), &error));
    ASSERT_TRUE(w.StartVerify(QString::fromStdString(capture.string()), &error))
        << error.toStdString();
    ASSERT_TRUE(w.WaitForVerify(60000));
    EXPECT_FALSE(w.verify_panel()->has_ground_truth());
    const QString summary = w.verify_panel()->summary()->text();
    std::printf("summary: %s\n", summary.toStdString().c_str());
    EXPECT_NE(summary.indexOf("gt.json not used: "), -1) << summary.toStdString();
    EXPECT_TRUE(w.verify_panel()->table()->isColumnHidden(VerifyPanel::kCentreErrorMm));
  }

  // Build > Load options with a file that is not JSON, through its button.
  const fs::path options = StudioTempDir("catch_options") / "options.json";
  std::ofstream(options) << "not json";
  StudioSettings settings = TestSettings("catch_options");
  settings.choose_file = [&](const QString&, const QString&, const QString&) {
    return QString::fromStdString(options.string());
  };
  StudioWindow w2(settings);
  Show(&w2);
  w2.tabs()->setCurrentIndex(StudioWindow::kBuildTab);
  QPushButton* load = ButtonNamed(w2.tabs()->widget(1), "Load options...");
  ASSERT_NE(load, nullptr);
  QTest::mouseClick(load, Qt::LeftButton);
  const QString message = w2.statusBar()->currentMessage();
  EXPECT_TRUE(message.startsWith("Cannot load the options: ")) << message.toStdString();
  EXPECT_NE(message.indexOf("not valid JSON"), -1) << message.toStdString();
  EXPECT_TRUE(w2.build_panel()->isEnabled());
}

}  // namespace
}  // namespace aerograsp
