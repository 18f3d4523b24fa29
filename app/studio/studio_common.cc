#include "app/studio/studio_common.h"

#include <cmath>

#include <QPainter>
#include <QStringList>
#include <opencv2/imgproc.hpp>

namespace aerograsp {

QString ExceptionText(const std::exception& e) {
  if (const auto* cv_error = dynamic_cast<const cv::Exception*>(&e)) {
    QString text = "OpenCV: " + QString::fromStdString(cv_error->err);
    if (!cv_error->func.empty()) text += " (in " + QString::fromStdString(cv_error->func) + ")";
    return text;
  }
  return QString::fromUtf8(e.what());
}

bool GuardSlot(const std::function<void()>& body,
               const std::function<void(const QString&)>& report) {
  try {
    body();
    return true;
  } catch (const std::exception& e) {
    report(ExceptionText(e));
    return false;
  }
}

bool CatchInto(QString* error, const std::function<void()>& body) {
  return GuardSlot(body, [error](const QString& message) { *error = message; });
}

ImageView::ImageView(QWidget* parent) : QWidget(parent) {
  setSizePolicy(QSizePolicy::Expanding, QSizePolicy::Expanding);
}

void ImageView::SetImage(const QImage& image) {
  image_ = image;
  text_.clear();
  update();
}

void ImageView::SetText(const QString& text) {
  image_ = QImage();
  text_ = text;
  update();
}

QRect ImageView::ImageRect() const {
  if (image_.isNull()) return QRect();
  const QSize size = image_.size().scaled(this->size(), Qt::KeepAspectRatio);
  return QRect(QPoint((width() - size.width()) / 2, (height() - size.height()) / 2), size);
}

void ImageView::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.fillRect(rect(), QColor(32, 32, 36));
  if (image_.isNull()) {
    p.setPen(QColor(220, 220, 220));
    p.drawText(rect().adjusted(8, 8, -8, -8), Qt::AlignCenter | Qt::TextWordWrap, text_);
    return;
  }
  p.setRenderHint(QPainter::SmoothPixmapTransform);
  p.drawImage(ImageRect(), image_);
}

QImage ToQImage(const cv::Mat& image) {
  cv::Mat bgr;
  if (image.channels() == 1) {
    cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR);
  } else {
    bgr = image;
  }
  return QImage(bgr.data, bgr.cols, bgr.rows, static_cast<int>(bgr.step), QImage::Format_BGR888)
      .copy();
}

QString Vec3Text(const Eigen::Vector3d& v, double scale, int precision) {
  return QString("%1, %2, %3")
      .arg(scale * v.x(), 0, 'f', precision)
      .arg(scale * v.y(), 0, 'f', precision)
      .arg(scale * v.z(), 0, 'f', precision);
}

bool ParseVec3(const QString& text, double scale, Eigen::Vector3d* out) {
  const QStringList parts = text.split(',', Qt::SkipEmptyParts);
  if (parts.size() != 3) return false;
  for (int i = 0; i < 3; ++i) {
    bool ok = false;
    (*out)[i] = parts[i].trimmed().toDouble(&ok) / scale;
    if (!ok || !std::isfinite((*out)[i])) return false;
  }
  return true;
}

}  // namespace aerograsp
