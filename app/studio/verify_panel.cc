#include "app/studio/verify_panel.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <QApplication>
#include <QFileInfo>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QMouseEvent>
#include <QPainter>
#include <QPushButton>
#include <QScrollArea>
#include <QScrollBar>
#include <QSplitter>
#include <QTabWidget>
#include <QTableWidget>
#include <QThread>
#include <QVBoxLayout>

#include "app/studio/options_form.h"
#include "app/studio/studio_common.h"
#include "app/studio/studio_window.h"
#include "modeling/runtime/annotate.h"

namespace aerograsp {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Ticks at 1, 2 or 5 times a power of ten, about `count` of them over [lo, hi].
std::vector<double> NiceTicks(double lo, double hi, int count) {
  std::vector<double> ticks;
  if (!(hi > lo)) return ticks;
  const double raw = (hi - lo) / std::max(1, count);
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  double step = power;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    step = m * power;
    if (step >= raw) break;
  }
  for (double t = std::ceil(lo / step) * step; t <= hi + 1e-9 * step; t += step) {
    ticks.push_back(std::abs(t) < 1e-12 * step ? 0.0 : t);
  }
  return ticks;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];  // As `detect --ground-truth` takes it.
}

}  // namespace

FramePlot::FramePlot(QWidget* parent) : QWidget(parent) {
  setMinimumHeight(130);
  setSizePolicy(QSizePolicy::Expanding, QSizePolicy::Expanding);
}

void FramePlot::SetData(std::vector<Series> series, const QString& left_label,
                        const QString& right_label) {
  series_ = std::move(series);
  left_label_ = left_label;
  right_label_ = right_label;
  if (selected_ >= num_frames()) selected_ = -1;
  update();
}

void FramePlot::SetSelected(int frame) {
  selected_ = frame >= 0 && frame < num_frames() ? frame : -1;
  update();
}

int FramePlot::num_frames() const {
  size_t n = 0;
  for (const Series& s : series_) n = std::max(n, s.values.size());
  return static_cast<int>(n);
}

QRectF FramePlot::PlotArea() const {
  const double right = right_label_.isEmpty() ? 16 : 64;
  return QRectF(64, 26, std::max(10.0, width() - 64 - right),
                std::max(10.0, height() - 26.0 - 40.0));
}

double FramePlot::FrameX(int i) const {
  const QRectF area = PlotArea();
  const int n = num_frames();
  return n <= 1 ? area.center().x() : area.left() + area.width() * i / (n - 1);
}

int FramePlot::FrameAt(double x) const {
  const int n = num_frames();
  if (n == 0) return -1;
  if (n == 1) return 0;
  const QRectF area = PlotArea();
  const int i = static_cast<int>(std::lround((x - area.left()) / area.width() * (n - 1)));
  return std::clamp(i, 0, n - 1);
}

void FramePlot::mousePressEvent(QMouseEvent* event) {
  const int frame = FrameAt(event->pos().x());
  if (frame >= 0 && on_select) on_select(frame);
}

namespace {

// The plot's colours: text and grid lines.
const QColor kPlotText(215, 215, 215), kPlotGrid(70, 70, 78);

// Axis labels: "frame" below, the y labels rotated along each side (the right one if given).
void DrawAxisLabels(QPainter& p, const FramePlot& plot, const QRectF& area) {
  const QFontMetrics fm = p.fontMetrics();
  p.setPen(kPlotText);
  p.drawText(QRectF(area.left(), plot.height() - fm.height() - 2, area.width(), fm.height()),
             Qt::AlignCenter, "frame");
  auto vertical_label = [&](const QString& label, double x, double angle) {
    p.save();
    p.translate(x, area.center().y());
    p.rotate(angle);
    p.drawText(QRectF(-area.height() / 2, -fm.height() / 2.0, area.height(), fm.height()),
               Qt::AlignCenter,
               fm.elidedText(label, Qt::ElideRight, static_cast<int>(area.height())));
    p.restore();
  };
  vertical_label(plot.left_label(), fm.height() / 2.0 + 2, -90);
  if (!plot.right_label().isEmpty()) {
    vertical_label(plot.right_label(), plot.width() - fm.height() / 2.0 - 2, 90);
  }
}

// x ticks at frame indices, below the plot area.
void DrawFrameTicks(QPainter& p, const FramePlot& plot, const QRectF& area, int n) {
  const QFontMetrics fm = p.fontMetrics();
  for (double t : NiceTicks(0, n - 1, std::max(2, static_cast<int>(area.width() / 70)))) {
    const double x = plot.FrameX(static_cast<int>(std::lround(t)));
    p.setPen(kPlotGrid);
    p.drawLine(QPointF(x, area.bottom()), QPointF(x, area.bottom() + 4));
    p.setPen(kPlotText);
    p.drawText(QRectF(x - 30, area.bottom() + 5, 60, fm.height()), Qt::AlignHCenter,
               QString::number(static_cast<int>(std::lround(t))));
  }
}

// The two y axes (0 left, 1 right): each one's padded range over its series and its ticks; an
// axis without finite values has lo > hi.
struct ValueAxes {
  double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
  std::vector<double> ticks[2];
  // The y pixel of value `v` on axis `a`.
  double Y(const QRectF& area, int a, double v) const {
    return area.bottom() - area.height() * (v - lo[a]) / (hi[a] - lo[a]);
  }
};

// Each axis's range over its series, padded, with ticks for the area's height.
ValueAxes AxesOf(const std::vector<FramePlot::Series>& series, const QRectF& area) {
  ValueAxes axes;
  for (const FramePlot::Series& s : series) {
    for (double v : s.values) {
      if (!std::isfinite(v)) continue;
      axes.lo[s.right_axis] = std::min(axes.lo[s.right_axis], v);
      axes.hi[s.right_axis] = std::max(axes.hi[s.right_axis], v);
    }
  }
  for (int a = 0; a < 2; ++a) {
    if (axes.lo[a] > axes.hi[a]) continue;
    const double pad = std::max(0.05 * (axes.hi[a] - axes.lo[a]), 0.5);
    axes.lo[a] -= pad;
    axes.hi[a] += pad;
    axes.ticks[a] =
        NiceTicks(axes.lo[a], axes.hi[a], std::max(2, static_cast<int>(area.height() / 35)));
  }
  return axes;
}

// y grid lines across the area (solid left axis, dotted right), their values beside it.
void DrawValueTicks(QPainter& p, const QRectF& area, const ValueAxes& axes) {
  const QFontMetrics fm = p.fontMetrics();
  for (int a = 0; a < 2; ++a) {
    for (double t : axes.ticks[a]) {
      const double y = axes.Y(area, a, t);
      p.setPen(QPen(kPlotGrid, 1, a == 0 ? Qt::SolidLine : Qt::DotLine));
      p.drawLine(QPointF(area.left(), y), QPointF(area.right(), y));
      p.setPen(kPlotText);
      const QString label = QString::number(t, 'g', 5);
      if (a == 0) {
        p.drawText(QRectF(fm.height() + 4, y - fm.height() / 2.0, area.left() - fm.height() - 8,
                          fm.height()),
                   Qt::AlignRight | Qt::AlignVCenter, label);
      } else {
        p.drawText(QRectF(area.right() + 4, y - fm.height() / 2.0, 40, fm.height()),
                   Qt::AlignLeft | Qt::AlignVCenter, label);
      }
    }
  }
}

// The series as dots joined by lines, with gaps where there is no value.
void DrawSeries(QPainter& p, const FramePlot& plot, const QRectF& area, const ValueAxes& axes) {
  for (const FramePlot::Series& s : plot.series()) {
    const int a = s.right_axis;
    if (axes.lo[a] > axes.hi[a]) continue;
    p.setPen(QPen(s.color, 2));
    p.setBrush(s.color);
    QPointF last;
    bool have_last = false;
    for (size_t i = 0; i < s.values.size(); ++i) {
      if (!std::isfinite(s.values[i])) {
        have_last = false;
        continue;
      }
      const QPointF q(plot.FrameX(static_cast<int>(i)), axes.Y(area, a, s.values[i]));
      if (have_last) p.drawLine(last, q);
      p.drawEllipse(q, 2, 2);
      last = q;
      have_last = true;
    }
  }
}

// The selected frame (if any) as a line, and the legend above the area: the frame and each
// series' name with its value there.
void DrawSelectionAndLegend(QPainter& p, const FramePlot& plot, const QRectF& area) {
  const QFontMetrics fm = p.fontMetrics();
  const int selected = plot.selected();
  if (selected >= 0) {
    const double x = std::round(plot.FrameX(selected));  // Whole pixels: a crisp line.
    p.setPen(QPen(QColor(255, 214, 64), 2));
    p.drawLine(QPointF(x, area.top()), QPointF(x, area.bottom()));
  }
  double x = area.left();
  const double legend_y = 4;
  if (selected >= 0) {
    p.setPen(QColor(255, 214, 64));
    const QString label = QString("frame %1").arg(selected);
    p.drawText(QPointF(x, legend_y + fm.ascent()), label);
    x += fm.horizontalAdvance(label) + 14;
  }
  for (const FramePlot::Series& s : plot.series()) {
    QString label = s.name;
    if (selected >= 0) {
      const double v = selected < static_cast<int>(s.values.size()) ? s.values[selected] : kNaN;
      label += std::isfinite(v) ? QString(" %1").arg(v, 0, 'f', std::abs(v) < 10 ? 2 : 1)
                                : QString(" -");
    }
    p.setPen(QPen(s.color, 3));
    p.drawLine(QPointF(x, legend_y + fm.height() / 2.0),
               QPointF(x + 14, legend_y + fm.height() / 2.0));
    p.setPen(kPlotText);
    p.drawText(QPointF(x + 18, legend_y + fm.ascent()), label);
    x += 18 + fm.horizontalAdvance(label) + 14;
  }
}

}  // namespace

// The background and frame, the axis labels, then (with data) the ticks, series, selection and
// legend.
void FramePlot::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.setRenderHint(QPainter::Antialiasing);
  p.fillRect(rect(), QColor(30, 30, 36));
  const QRectF area = PlotArea();
  p.setPen(kPlotGrid);
  p.drawRect(area);
  DrawAxisLabels(p, *this, area);

  const int n = num_frames();
  if (n == 0) {
    p.drawText(area, Qt::AlignCenter, "no run yet");
    return;
  }
  DrawFrameTicks(p, *this, area, n);
  const ValueAxes axes = AxesOf(series_, area);
  DrawValueTicks(p, area, axes);
  DrawSeries(p, *this, area, axes);
  DrawSelectionAndLegend(p, *this, area);
}

struct VerifyPanel::Worker {
  QThread* thread = nullptr;
  std::vector<Frame> frames;
  DetectorOptions detector_options;
  std::string error;
};

VerifyPanel::VerifyPanel(StudioWindow* window, QWidget* parent) : QWidget(parent), window_(window) {
  capture_options_.Register(&registry_);
  detect_options_.Register(&registry_);

  auto* layout = new QVBoxLayout(this);
  auto* buttons = new QHBoxLayout;
  auto* run = new QPushButton("Run the detector on a test capture...", this);
  run->setToolTip(
      "Detect the open model in every frame of a capture folder; a gt.json in it (aerograsp "
      "synth) scores the poses");
  connect(run, &QPushButton::clicked, this, [this] {
    window_->Guard("Cannot verify", [&] {
      if (!window_->has_model()) return window_->SayNoModel("verify");
      const QString dir =
          window_->ChooseFile("folder", "Test capture", window_->ProposedDir(), QString());
      QString error;
      if (!dir.isEmpty() && !Start(dir, &error)) window_->Fail("Cannot verify", error);
    });
  });
  auto* show_options = new QPushButton("Detector options", this);
  show_options->setCheckable(true);
  show_options->setToolTip("Show the options of `aerograsp detect` the next run uses");
  buttons->addWidget(run);
  buttons->addWidget(show_options);
  buttons->addStretch(1);
  layout->addLayout(buttons);
  form_area_ = new QScrollArea(this);
  form_ = new OptionsForm(&registry_, form_area_);
  form_area_->setWidget(form_);
  form_area_->setWidgetResizable(true);
  form_area_->setToolTip("The options of `aerograsp detect`, used by the next run");
  form_area_->hide();
  connect(show_options, &QPushButton::toggled, form_area_, &QWidget::setVisible);
  layout->addWidget(form_area_, 2);
  summary_ = new QLabel("No test capture", this);
  summary_->setWordWrap(true);
  summary_->setTextInteractionFlags(Qt::TextSelectableByMouse);
  layout->addWidget(summary_);

  // The frame on top, as large as the tab allows; under it the table beside the plots.
  auto* splitter = new QSplitter(Qt::Vertical, this);
  splitter->setChildrenCollapsible(false);
  image_view_ = new ImageView(splitter);
  image_view_->setMinimumHeight(200);
  image_view_->SetText(
      "Run the detector to see each frame as `aerograsp detect --annotate` draws it");
  auto* bottom = bottom_ = new QSplitter(Qt::Horizontal, splitter);
  bottom->setChildrenCollapsible(false);
  table_ = new QTableWidget(0, kColumns, bottom);
  table_->setHorizontalHeaderLabels(
      {"frame", "result", "inliers", "time\nms", "centre\nerror mm", "rotation\nerror deg"});
  // Every column as wide as its header and cells; a narrow tab scrolls sideways.
  table_->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
  table_->verticalHeader()->hide();
  table_->verticalHeader()->setDefaultSectionSize(table_->fontMetrics().height() + 6);
  table_->setSelectionBehavior(QAbstractItemView::SelectRows);
  table_->setSelectionMode(QAbstractItemView::SingleSelection);
  table_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  table_->setHorizontalScrollBarPolicy(Qt::ScrollBarAsNeeded);
  table_->setVerticalScrollBarPolicy(Qt::ScrollBarAsNeeded);
  table_->setMinimumSize(260, 120);
  table_->setColumnHidden(kCentreErrorMm, true);  // Until a run with ground truth.
  table_->setColumnHidden(kRotationErrorDeg, true);
  connect(table_, &QTableWidget::currentCellChanged, this, [this](int row, int, int, int) {
    window_->Guard("Verify", [&] {
      pose_plot_->SetSelected(row);
      error_plot_->SetSelected(row);
      ShowFrame(row);
    });
  });
  // The plots share the space beside the table, one tab each (the errors first when there is a
  // gt.json).
  plots_ = new QTabWidget(bottom);
  plots_->setMinimumWidth(320);
  error_plot_ = new FramePlot(plots_);
  pose_plot_ = new FramePlot(plots_);
  plots_->addTab(error_plot_, "error vs gt.json");
  plots_->addTab(pose_plot_, "position in the left camera");
  plots_->setTabVisible(0, false);  // Until a run with ground truth.
  for (FramePlot* plot : {pose_plot_, error_plot_}) {
    plot->on_select = [this](int frame) { SelectFrame(frame); };
  }
  pose_plot_->SetData({}, "position, mm");
  bottom->addWidget(table_);
  bottom->addWidget(plots_);
  bottom->setStretchFactor(0, 1);
  bottom->setStretchFactor(1, 1);
  bottom->setSizes({450, 450});
  splitter->addWidget(image_view_);
  splitter->addWidget(bottom);
  splitter->setStretchFactor(0, 3);
  splitter->setStretchFactor(1, 2);
  layout->addWidget(splitter, 5);
}

VerifyPanel::~VerifyPanel() {
  if (worker_ && worker_->thread) worker_->thread->wait();
}

bool VerifyPanel::running() const { return worker_ != nullptr; }

bool VerifyPanel::Start(const QString& path, QString* error) {
  if (!window_->has_model()) {
    *error = "no model open: open or build a model first";
    return false;
  }
  if (worker_) {
    *error = "a verification is running";
    return false;
  }
  std::string message;
  if (!form_->Apply(&message) || !capture_options_.Check(&message) ||
      !detect_options_.Check(&message)) {
    *error = QString::fromStdString(message);
    return false;
  }
  std::unique_ptr<Capture> capture;
  std::unique_ptr<RectifiedStereo> rectified;
  if (!CatchInto(error, [&] {
        capture = Capture::Open(path.toStdString(), capture_options_);
        rectified =
            std::make_unique<RectifiedStereo>(RectifiedStereo::Compute(capture->calibration()));
      })) {
    return false;
  }
  capture_ = std::move(capture);
  rectified_ = std::move(rectified);
  // A rendered capture's ground truth, as `detect --ground-truth CAPTURE/gt.json` reads it.
  has_truth_ = false;
  truth_problem_.clear();
  truth_ = GroundTruth();
  const QString truth_path = QFileInfo(path).isDir() ? path + "/gt.json" : QString();
  if (!truth_path.isEmpty() && QFileInfo::exists(truth_path)) {
    has_truth_ =
        CatchInto(&truth_problem_, [&] { truth_ = ReadGroundTruth(truth_path.toStdString()); });
  }
  model_ = window_->model();
  worker_ = std::make_unique<Worker>();
  Worker* worker = worker_.get();
  const Capture* run_capture = capture_.get();
  const Model model = model_;
  const DetectOptions detect_options = detect_options_;
  worker->thread = QThread::create([worker, run_capture, model, detect_options] {
    try {
      Detector detector({model}, run_capture->calibration(), detect_options);
      worker->detector_options = detector.options();
      for (size_t i = 0; i < run_capture->size(); ++i) {
        const StereoFrame frame = run_capture->Read(i);
        FrameDetections d = detector.Process(frame);
        Frame f;
        f.name = frame.name;
        f.detection = d.detections.at(0);
        f.total_ms = d.total_ms;
        worker->frames.push_back(std::move(f));
      }
    } catch (const std::exception& e) {
      worker->error = ExceptionText(e).toStdString();
    }
  });
  connect(worker->thread, &QThread::finished, this,
          [this] { window_->Guard("Verify", [&] { OnDone(); }); });
  summary_->setText("running the detector on " + path + " ...");
  worker->thread->start();
  return true;
}

bool VerifyPanel::Wait(int timeout_ms) {
  return window_->ProcessEventsWhile([this] { return running(); }, timeout_ms);
}

int VerifyPanel::found() const {
  int n = 0;
  for (const Frame& f : frames_) n += f.detection.found;
  return n;
}

VerifyPanel::Scores VerifyPanel::ComputeScores() const {
  Scores s;
  std::vector<double> centre_mm, rotation_deg;
  for (const Frame& f : frames_) {
    if (!f.truth) continue;
    if (!f.truth->present) {
      ++s.without_object;
      s.false_detections += f.detection.found;
      continue;
    }
    ++s.with_object;
    if (!f.error) continue;
    ++s.found_with_object;
    centre_mm.push_back(1000 * f.error->centre_m);
    rotation_deg.push_back(f.error->rotation_deg);
    s.gross += centre_mm.back() > 20 || rotation_deg.back() > 5;
  }
  s.median_centre_mm = Median(centre_mm);
  s.median_rotation_deg = Median(rotation_deg);
  s.max_centre_mm = centre_mm.empty() ? 0 : *std::max_element(centre_mm.begin(), centre_mm.end());
  s.max_rotation_deg =
      rotation_deg.empty() ? 0 : *std::max_element(rotation_deg.begin(), rotation_deg.end());
  return s;
}

void VerifyPanel::OnDone() {
  std::unique_ptr<Worker> worker = std::move(worker_);
  worker->thread->wait();
  worker->thread->deleteLater();
  frames_ = std::move(worker->frames);
  used_options_ = worker->detector_options;
  int missing_truth = 0;
  for (Frame& f : frames_) {
    if (!has_truth_) break;
    const auto it = truth_.frames.find(f.name);
    if (it == truth_.frames.end()) {
      ++missing_truth;
      continue;
    }
    f.truth = it->second;
    if (it->second.present && f.detection.found) {
      f.error = ScorePose(truth_, it->second, f.detection.camera_from_object);
    }
  }
  scores_ = ComputeScores();
  double total_ms = 0;
  for (const Frame& f : frames_) total_ms += f.total_ms;
  const int n = static_cast<int>(frames_.size());
  QString text = QString("%1 of %2 frames detected (%3%), mean %4 ms per frame")
                     .arg(found())
                     .arg(n)
                     .arg(n ? 100.0 * found() / n : 0.0, 0, 'f', 1)
                     .arg(n ? total_ms / n : 0.0, 0, 'f', 1);
  if (has_truth_) {
    const Scores& s = scores_;
    text += QString(
                "\nagainst gt.json: found in %1 of %2 frames with the object, %3 false "
                "detection(s) in %4 without; centre error median %5 mm, max %6 mm; rotation "
                "error median %7 deg, max %8 deg; %9 pose(s) over 20 mm or 5 deg")
                .arg(s.found_with_object)
                .arg(s.with_object)
                .arg(s.false_detections)
                .arg(s.without_object)
                .arg(s.median_centre_mm, 0, 'f', 2)
                .arg(s.max_centre_mm, 0, 'f', 2)
                .arg(s.median_rotation_deg, 0, 'f', 2)
                .arg(s.max_rotation_deg, 0, 'f', 2)
                .arg(s.gross);
    if (missing_truth > 0) text += QString("; %1 frame(s) not in gt.json").arg(missing_truth);
  } else if (!truth_problem_.isEmpty()) {
    text += "\ngt.json not used: " + truth_problem_;
  } else {
    text += "\nno gt.json in the capture: no pose errors";
  }
  if (!worker->error.empty()) text += "\nerror: " + QString::fromStdString(worker->error);
  summary_->setText(text);
  window_->Log("verify: " + text);
  FillTable();
  FillPlots();
  if (n > 0) SelectFrame(0);
}

void VerifyPanel::FillTable() {
  table_->setRowCount(static_cast<int>(frames_.size()));
  table_->setColumnHidden(kCentreErrorMm, !has_truth_);
  table_->setColumnHidden(kRotationErrorDeg, !has_truth_);
  auto cell = [&](int row, int column, const QString& text, bool number) {
    auto* item = new QTableWidgetItem(text);
    if (number) item->setTextAlignment(Qt::AlignRight | Qt::AlignVCenter);
    table_->setItem(row, column, item);
    return item;
  };
  const QColor bad(230, 90, 80);
  for (size_t i = 0; i < frames_.size(); ++i) {
    const Frame& f = frames_[i];
    const int r = static_cast<int>(i);
    QString result = f.detection.found ? "found" : "lost";
    if (f.truth && !f.truth->present) result = f.detection.found ? "found, no object" : "no object";
    if (f.truth && f.truth->present && f.truth->occluded) result += " (occluded)";
    cell(r, kFrame, QString::fromStdString(f.name), false);
    QTableWidgetItem* result_item = cell(r, kResult, result, false);
    if (f.truth && (f.truth->present != f.detection.found)) result_item->setForeground(bad);
    cell(r, kInliers, QString::number(f.detection.inliers), true);
    cell(r, kTimeMs, QString::number(f.total_ms, 'f', 1), true);
    if (f.error) {
      const double mm = 1000 * f.error->centre_m, deg = f.error->rotation_deg;
      QTableWidgetItem* centre = cell(r, kCentreErrorMm, QString::number(mm, 'f', 2), true);
      QTableWidgetItem* rotation = cell(r, kRotationErrorDeg, QString::number(deg, 'f', 2), true);
      if (mm > 20) centre->setForeground(bad);
      if (deg > 5) rotation->setForeground(bad);
    } else {
      cell(r, kCentreErrorMm, "-", true);
      cell(r, kRotationErrorDeg, "-", true);
    }
  }
  table_->resizeColumnsToContents();
  // The table as wide as its columns (when the tab has room), the plots the rest.
  const int table_width = table_->horizontalHeader()->length() + table_->frameWidth() * 2 +
                          table_->verticalScrollBar()->sizeHint().width();
  const QList<int> sizes = bottom_->sizes();
  const int total = sizes.value(0) + sizes.value(1);
  if (total > table_width + plots_->minimumWidth())
    bottom_->setSizes({table_width, total - table_width});
}

void VerifyPanel::FillPlots() {
  const size_t n = frames_.size();
  std::vector<FramePlot::Series> position = {{"x mm", QColor(240, 90, 90), {}, false},
                                             {"y mm", QColor(90, 220, 90), {}, false},
                                             {"z mm", QColor(100, 150, 255), {}, false}};
  for (auto& s : position) s.values.assign(n, kNaN);
  for (size_t i = 0; i < n; ++i) {
    const Detection& d = frames_[i].detection;
    if (!d.found) continue;
    for (int a = 0; a < 3; ++a) position[a].values[i] = 1000 * d.camera_from_object(a, 3);
  }
  pose_plot_->SetData(std::move(position), "position, mm");
  if (!has_truth_) {
    error_plot_->SetData({}, QString());
    plots_->setTabVisible(0, false);
    plots_->setCurrentWidget(pose_plot_);
    return;
  }
  std::vector<FramePlot::Series> errors = {
      {"centre mm", QColor(255, 150, 60), std::vector<double>(n, kNaN), false},
      {"rotation deg", QColor(200, 120, 255), std::vector<double>(n, kNaN), true}};
  for (size_t i = 0; i < n; ++i) {
    if (!frames_[i].error) continue;
    errors[0].values[i] = 1000 * frames_[i].error->centre_m;
    errors[1].values[i] = frames_[i].error->rotation_deg;
  }
  error_plot_->SetData(std::move(errors), "centre error, mm", "rotation error, deg");
  plots_->setTabVisible(0, true);
  plots_->setCurrentWidget(error_plot_);
}

void VerifyPanel::SelectFrame(int index) {
  if (index < 0 || index >= table_->rowCount()) return;
  if (table_->currentRow() == index) {
    pose_plot_->SetSelected(index);
    error_plot_->SetSelected(index);
    ShowFrame(index);
    return;
  }
  table_->setCurrentCell(index, kFrame);  // Its currentCellChanged marks the plots and shows it.
  table_->scrollToItem(table_->item(index, kFrame));
}

int VerifyPanel::selected_frame() const { return table_->currentRow(); }

void VerifyPanel::ShowFrame(int index) {
  if (index < 0 || index >= static_cast<int>(frames_.size()) || !capture_) return;
  QString error;
  const bool ok = CatchInto(&error, [&] {
    const StereoFrame frame = capture_->Read(static_cast<size_t>(index));
    cv::Mat left_rect;
    rectified_->RectifyLeft(frame.left, &left_rect);
    DrawDetection(frames_[index].detection, model_, *rectified_, &left_rect);
    DrawLegend(&left_rect);
    image_view_->SetImage(ToQImage(left_rect));
  });
  if (!ok) image_view_->SetText(QString::fromStdString(frames_[index].name) + ": " + error);
}

}  // namespace aerograsp
