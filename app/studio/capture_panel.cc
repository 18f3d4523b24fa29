#include "app/studio/capture_panel.h"

#include <iomanip>
#include <sstream>

#include <QLabel>
#include <QListWidget>
#include <QPlainTextEdit>
#include <QVBoxLayout>
#include <opencv2/imgproc.hpp>

#include "app/studio/build_panel.h"
#include "app/studio/studio_common.h"
#include "app/studio/studio_window.h"
#include "io/image_file.h"
#include "io/rectify.h"
#include "modeling/features/features.h"
#include "modeling/runtime/stereo_features.h"

namespace aerograsp {

CapturePanel::CapturePanel(StudioWindow* window, QWidget* parent)
    : QWidget(parent), window_(window) {
  auto* layout = new QVBoxLayout(this);
  thumbnails_ = new QListWidget(this);
  thumbnails_->setViewMode(QListView::IconMode);
  thumbnails_->setFlow(QListView::LeftToRight);
  thumbnails_->setWrapping(false);
  thumbnails_->setIconSize(QSize(120, 68));
  thumbnails_->setFixedHeight(110);
  connect(thumbnails_, &QListWidget::currentRowChanged, this,
          [this](int row) { window_->Guard("Capture", [&] { ShowFramePair(row); }); });
  layout->addWidget(thumbnails_);
  pair_view_ = new ImageView(this);
  pair_view_->setMinimumHeight(200);
  pair_view_->SetText("No capture");
  layout->addWidget(pair_view_, 2);
  pair_caption_ = new QLabel(this);
  pair_caption_->setWordWrap(true);
  layout->addWidget(pair_caption_);
  calibration_text_ = new QPlainTextEdit(this);
  calibration_text_->setReadOnly(true);
  calibration_text_->setFont(QFont("monospace", 8));
  layout->addWidget(calibration_text_, 1);
}

CapturePanel::~CapturePanel() = default;

bool CapturePanel::Open(const QString& path, QString* error) {
  std::unique_ptr<Capture> capture;
  if (!CatchInto(error, [&] { capture = Capture::Open(path.toStdString()); })) {
    pair_view_->SetText("Cannot open " + path + ":\n" + *error);
    pair_caption_->clear();
    calibration_text_->setPlainText(*error);
    thumbnails_->clear();
    return false;
  }
  capture_ = std::move(capture);
  frame_names_.clear();
  for (size_t i = 0; i < capture_->size(); ++i) frame_names_.push_back(capture_->frame_name(i));

  const StereoCalibration& c = capture_->calibration();
  const RectifiedStereo rect = RectifiedStereo::Compute(c);
  std::ostringstream s;
  s << std::fixed << std::setprecision(3);
  s << "capture      " << capture_->path() << "\nformat       " << capture_->format()
    << "\ncalibration  " << c.source << "\nframes       " << capture_->size() << "\nimage size   "
    << c.left.width << " x " << c.left.height << "\nleft         fx " << c.left.fx << "  fy "
    << c.left.fy << "  cx " << c.left.cx << "  cy " << c.left.cy << "\nright        fx "
    << c.right.fx << "  fy " << c.right.fy << "  cx " << c.right.cx << "  cy " << c.right.cy
    << "\nbaseline     " << std::setprecision(2) << 1000 * c.BaselineM() << " mm\nrectified    f "
    << std::setprecision(3) << rect.f << "  cx " << rect.cx << "  cy " << rect.cy << "\n";
  for (const std::string& w : capture_->warnings()) s << "warning: " << w << "\n";
  calibration_text_->setPlainText(QString::fromStdString(s.str()));

  thumbnails_->blockSignals(true);
  thumbnails_->clear();
  const size_t step = std::max<size_t>(1, capture_->size() / 48);
  for (size_t i = 0; i < capture_->size(); i += step) {
    QImage thumb;
    QString frame_error;
    if (!CatchInto(&frame_error, [&] {
          const StereoFrame frame = capture_->Read(i);
          cv::Mat small;
          cv::resize(frame.left, small,
                     cv::Size(120, std::max(1, 120 * frame.left.rows / frame.left.cols)));
          thumb = ToQImage(small);
        })) {
      window_->Log(QString("frame %1: %2").arg(i).arg(frame_error));
    }
    auto* item = new QListWidgetItem(QIcon(QPixmap::fromImage(thumb)),
                                     QString::fromStdString(capture_->frame_name(i)));
    item->setData(Qt::UserRole, static_cast<int>(i));
    thumbnails_->addItem(item);
  }
  thumbnails_->blockSignals(false);
  if (thumbnails_->count() > 0) thumbnails_->setCurrentRow(0);
  return true;
}

void CapturePanel::ShowFramePair(int row) {
  if (!capture_ || row < 0 || row >= thumbnails_->count()) return;
  const int index = thumbnails_->item(row)->data(Qt::UserRole).toInt();
  QString error;
  const bool ok = CatchInto(&error, [&] {
    const StereoFrame frame = capture_->Read(static_cast<size_t>(index));
    const RectifiedStereo rect = RectifiedStereo::Compute(capture_->calibration());
    cv::Mat left_rect, right_rect;
    rect.Rectify(frame.left, frame.right, &left_rect, &right_rect);
    const BuildOptions& options = window_->build_panel()->ApplyForm();
    const FeatureExtractor extractor(options.features);
    const StereoFeatures features =
        ComputeStereoFeatures(Gray(left_rect), Gray(right_rect), rect, extractor, options.stereo);
    cv::Mat l = left_rect, r = right_rect, pair;
    if (l.channels() == 1) cv::cvtColor(left_rect, l, cv::COLOR_GRAY2BGR);
    if (r.channels() == 1) cv::cvtColor(right_rect, r, cv::COLOR_GRAY2BGR);
    cv::hconcat(l, r, pair);
    for (int y = 40; y < pair.rows; y += 80) {
      cv::line(pair, {0, y}, {pair.cols, y}, cv::Scalar(90, 90, 90), 1);
    }
    for (const cv::KeyPoint& k : features.left_keypoints) {
      cv::circle(pair, k.pt, 2, cv::Scalar(200, 200, 200), 1, cv::LINE_AA);
    }
    for (size_t i = 0; i < features.size_pairs(); ++i) {
      const cv::Point2f right =
          features.right_px[i] + cv::Point2f(static_cast<float>(left_rect.cols), 0);
      cv::circle(pair, features.left_px[i], 4, cv::Scalar(60, 220, 60), 2, cv::LINE_AA);
      cv::circle(pair, right, 4, cv::Scalar(60, 220, 60), 2, cv::LINE_AA);
    }
    pair_view_->SetImage(ToQImage(pair));
    pair_caption_->setText(QString("%1: rectified pair, %2 stable stereo features (green) of %3 "
                                   "left keypoints (%4)")
                               .arg(QString::fromStdString(frame.name))
                               .arg(features.size_pairs())
                               .arg(features.num_left)
                               .arg(QString::fromStdString(options.features.type)));
  });
  if (!ok) pair_view_->SetText(QString("frame %1: %2").arg(index).arg(error));
}

}  // namespace aerograsp
