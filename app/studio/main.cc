// aerograsp-studio: the desktop authoring app (capture -> model -> grasps -> verify -> export).
//
//   aerograsp-studio [CAPTURE|MODEL]
//   aerograsp-studio --screenshot OUT.png [CAPTURE|MODEL]   renders the window to OUT.png and exits
// View flags (also for the screenshot):
//   --show-coverage   switch the quality report's coverage sphere on (off by default)
//   --coloring C      colour the points by image (default), observations or precision
//   --view-only       hide the tabs on the right: the 3D view and its quality panel fill the window
//   --size WxH        the window's size in pixels (default 1500x900)
//   --zoom F          after opening, magnify the 3D view's reset view by F (> 1 is closer)
#include <cstdio>

#include <QVTKOpenGLNativeWidget.h>
#include <vtkCamera.h>
#include <vtkRenderer.h>
#include <QApplication>
#include <QCommandLineParser>
#include <QSurfaceFormat>
#include <QTimer>

#include "app/studio/studio_window.h"
#include "viewer/scene.h"

int main(int argc, char** argv) {
  QSurfaceFormat::setDefaultFormat(QVTKOpenGLNativeWidget::defaultFormat());
  QApplication app(argc, argv);
  QApplication::setApplicationName("aerograsp-studio");
  QApplication::setOrganizationName("aerograsp");
  QApplication::setApplicationVersion(AEROGRASP_VERSION);

  QCommandLineParser parser;
  parser.setApplicationDescription("aerograsp studio: build grasp-annotated models of objects");
  parser.addHelpOption();
  parser.addVersionOption();
  QCommandLineOption screenshot("screenshot", "Render the window to FILE (PNG) and exit.", "FILE");
  parser.addOption(screenshot);
  QCommandLineOption show_coverage("show-coverage",
                                   "Show the quality report's coverage sphere around the model.");
  parser.addOption(show_coverage);
  QCommandLineOption coloring(
      "coloring", "Colour the points by image (default), observations or precision (sigma).", "C");
  parser.addOption(coloring);
  QCommandLineOption view_only("view-only", "Hide the tabs: the 3D view fills the window.");
  parser.addOption(view_only);
  QCommandLineOption size("size", "Window size in pixels (default 1500x900).", "WxH");
  parser.addOption(size);
  QCommandLineOption zoom("zoom", "Magnify the 3D view's reset view by F after opening.", "F");
  parser.addOption(zoom);
  parser.addPositionalArgument("path", "A capture folder or a model file (.agm) to open.");
  parser.process(app);

  const bool batch = parser.isSet(screenshot);
  aerograsp::StudioSettings settings;
  settings.ask_restore_autosave = !batch;
  settings.show_dialogs = !batch;
  settings.ask_unsaved = !batch;
  aerograsp::StudioWindow window(settings);
  if (parser.isSet(size)) {
    const QStringList wh = parser.value(size).split('x');
    bool ok_w = false, ok_h = false;
    const int w = wh.size() == 2 ? wh[0].toInt(&ok_w) : 0;
    const int h = wh.size() == 2 ? wh[1].toInt(&ok_h) : 0;
    if (!ok_w || !ok_h || w < 200 || h < 150) {
      std::fprintf(stderr, "error: --size wants WxH in pixels (at least 200x150), got '%s'\n",
                   parser.value(size).toLocal8Bit().constData());
      return 2;
    }
    window.resize(w, h);
  }
  if (parser.isSet(view_only)) window.tabs()->hide();
  if (parser.isSet(show_coverage)) window.SetShowCoverage(true);
  if (parser.isSet(coloring)) {
    const QStringList names = {"image", "observations", "precision"};
    const int index = static_cast<int>(names.indexOf(parser.value(coloring)));
    if (index < 0) {
      std::fprintf(stderr, "error: --coloring wants image, observations or precision, got '%s'\n",
                   parser.value(coloring).toLocal8Bit().constData());
      return 2;
    }
    window.SetColoring(index);
  }
  window.show();
  const QStringList args = parser.positionalArguments();
  if (!args.isEmpty()) {
    QString error;
    if (!window.OpenPath(args.first(), &error)) {
      std::fprintf(stderr, "error: %s\n", error.toLocal8Bit().constData());
      if (batch) return 1;
    }
  }
  if (parser.isSet(zoom)) {
    bool ok = false;
    const double f = parser.value(zoom).toDouble(&ok);
    if (!ok || f <= 0.05 || f > 20) {
      std::fprintf(stderr, "error: --zoom wants a factor between 0.05 and 20, got '%s'\n",
                   parser.value(zoom).toLocal8Bit().constData());
      return 2;
    }
    window.scene()->renderer()->GetActiveCamera()->Zoom(f);
  }
  if (batch) {
    // Let the window lay out and the 3D view render once before grabbing it.
    for (int i = 0; i < 20; ++i) {
      QApplication::processEvents();
      window.RenderView();
    }
    QString error;
    if (!window.SaveScreenshot(parser.value(screenshot), &error)) {
      std::fprintf(stderr, "error: %s\n", error.toLocal8Bit().constData());
      return 1;
    }
    std::printf("wrote %s\n", parser.value(screenshot).toLocal8Bit().constData());
    return 0;
  }
  return app.exec();
}
