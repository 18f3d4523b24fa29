// Small pieces every panel of the studio uses: the one catch policy of the GUI thread, an image
// view that scales its picture to the space it has, cv::Mat -> QImage and the text of 3-vectors.
//
// Catch policy: code that Qt runs (a slot, a queued call, an event handler) never lets an
// exception reach the event loop. A slot's body runs inside GuardSlot, which catches
// std::exception (the project's Error and OpenCV's cv::Exception among them) and hands its
// ExceptionText to the report (StudioWindow::Guard reports with StudioWindow::Fail: the log, the
// status bar and, unless switched off, a message box). Panel functions that return false with a
// message run their library calls inside CatchInto, which catches the same set.
#pragma once

#include <exception>
#include <functional>

#include <Eigen/Core>
#include <QImage>
#include <QString>
#include <QWidget>
#include <opencv2/core.hpp>

namespace aerograsp {

// The message of `e` as the studio shows it: OpenCV's as "OpenCV: <what failed> (in <function>)"
// without the source file and line of its what(); every other exception's what().
QString ExceptionText(const std::exception& e);

// Runs `body`; a std::exception it throws is caught and its ExceptionText handed to `report`.
// False when one was caught.
bool GuardSlot(const std::function<void()>& body,
               const std::function<void(const QString&)>& report);

// Runs `body`; a std::exception it throws is caught and its ExceptionText written to *error.
// False when one was caught.
bool CatchInto(QString* error, const std::function<void()>& body);

// A picture drawn as large as the widget allows, aspect kept and centred on a dark background;
// without one, a line of text.
class ImageView : public QWidget {
 public:
  explicit ImageView(QWidget* parent = nullptr);
  void SetImage(const QImage& image);
  void SetText(const QString& text);
  const QImage& image() const { return image_; }
  const QString& text() const { return text_; }
  // Where the picture is drawn now, widget pixels.
  QRect ImageRect() const;

 protected:
  void paintEvent(QPaintEvent* event) override;

 private:
  QImage image_;
  QString text_;
};

// A deep copy of a grey or BGR image.
QImage ToQImage(const cv::Mat& image);

// "x, y, z" of `scale` * v with `precision` decimals (scale 1000: metres shown in mm).
QString Vec3Text(const Eigen::Vector3d& v, double scale, int precision);
// Reads "x, y, z" (divided by `scale`); false unless three finite numbers.
bool ParseVec3(const QString& text, double scale, Eigen::Vector3d* out);

}  // namespace aerograsp
