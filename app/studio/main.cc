// aerograsp-studio: the desktop authoring app (capture -> model -> grasps -> verify -> export).
//
//   aerograsp-studio [CAPTURE|MODEL]
//   aerograsp-studio --screenshot OUT.png [CAPTURE|MODEL]   renders the window to OUT.png and exits
#include <cstdio>

#include <QVTKOpenGLNativeWidget.h>
#include <QApplication>
#include <QCommandLineParser>
#include <QSurfaceFormat>
#include <QTimer>

#include "app/studio/studio_window.h"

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
  parser.addPositionalArgument("path", "A capture folder or a model file (.agm) to open.");
  parser.process(app);

  const bool batch = parser.isSet(screenshot);
  aerograsp::StudioSettings settings;
  settings.ask_restore_autosave = !batch;
  settings.show_dialogs = !batch;
  aerograsp::StudioWindow window(settings);
  window.show();
  const QStringList args = parser.positionalArguments();
  if (!args.isEmpty()) {
    QString error;
    if (!window.OpenPath(args.first(), &error)) {
      std::fprintf(stderr, "error: %s\n", error.toLocal8Bit().constData());
      if (batch) return 1;
    }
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
