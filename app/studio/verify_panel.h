// The Verify tab: the open model run through the online detector (modeling/runtime/detector.h)
// on a test capture, in a worker thread, with the form of every `aerograsp detect` option
// (Capture/Detector/StereoMatch/ArmOptions::Register, the command's own registration; hidden
// under "Detector options" until asked for).
//
// After a run: a summary line (detection rate, mean time per frame and, when the capture holds a
// gt.json, the scores `detect --ground-truth` prints: detection rate of the frames with the
// object, median and largest centre and rotation error, poses over 20 mm or 5 deg); the selected
// frame as `detect --annotate` draws it (annotate.h: inliers, search window, axes, model box,
// grasps, caption band and legend) scaled to the space the tab has; a table of every frame
// (result, inliers, time and, with a gt.json, the centre error in mm and the rotation error in
// deg) beside the plots over the frames, one tab each: with a gt.json the two errors (mm on the
// left axis, deg on the right), and the detected position in the left camera (x, y, z, mm). The
// plots mark the selected frame with a line; selecting a row or clicking a plot selects the frame
// everywhere. Ground truth is read as the command line reads it (app/ground_truth.h) and scored
// with ScorePose; an unreadable gt.json is reported in the summary and the run goes on unscored.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <QColor>
#include <QString>
#include <QWidget>

#include "app/ground_truth.h"
#include "io/capture.h"
#include "io/options.h"
#include "io/rectify.h"
#include "modeling/runtime/detector.h"

class QLabel;
class QPushButton;
class QScrollArea;
class QSplitter;
class QTabWidget;
class QTableWidget;

namespace aerograsp {

class ImageView;
class OptionsForm;
class StudioWindow;

// Values over the frames of a run, drawn as lines with gaps (NaN = no value), against the frame
// index on the x axis, with a left and an optional right y axis, each labelled with its unit,
// and a vertical line at the selected frame with the values there.
class FramePlot : public QWidget {
 public:
  struct Series {
    QString name;
    QColor color;
    std::vector<double> values;  // One per frame; NaN where there is none.
    bool right_axis = false;
  };
  explicit FramePlot(QWidget* parent = nullptr);
  void SetData(std::vector<Series> series, const QString& left_label,
               const QString& right_label = QString());
  // The marked frame (-1 = none).
  void SetSelected(int frame);
  int selected() const { return selected_; }
  int num_frames() const;
  const std::vector<Series>& series() const { return series_; }
  const QString& left_label() const { return left_label_; }
  const QString& right_label() const { return right_label_; }
  // The x pixel of frame `i` and the frame nearest x pixel `x` (-1 without data).
  double FrameX(int i) const;
  int FrameAt(double x) const;
  // Called with the frame clicked.
  std::function<void(int)> on_select;

 protected:
  void paintEvent(QPaintEvent* event) override;
  void mousePressEvent(QMouseEvent* event) override;

 private:
  QRectF PlotArea() const;
  std::vector<Series> series_;
  QString left_label_, right_label_;
  int selected_ = -1;
};

class VerifyPanel : public QWidget {
 public:
  struct Frame {
    std::string name;
    Detection detection;
    double total_ms = 0;
    // With a gt.json: its frame, and the errors of a found pose where the object is.
    std::optional<GroundTruth::Frame> truth;
    std::optional<PoseError> error;
  };
  // Scores over the frames with ground truth, as `detect --ground-truth` prints them.
  struct Scores {
    int with_object = 0, found_with_object = 0, without_object = 0, false_detections = 0;
    double median_centre_mm = 0, max_centre_mm = 0, median_rotation_deg = 0, max_rotation_deg = 0;
    int gross = 0;  // Poses more than 20 mm or 5 deg off.
  };

  VerifyPanel(StudioWindow* window, QWidget* parent);
  ~VerifyPanel() override;  // Waits for a running verification.

  // Runs the detector on a test capture (worker thread) / waits for it.
  bool Start(const QString& capture_path, QString* error);
  bool Wait(int timeout_ms);
  bool running() const;

  const std::vector<Frame>& frames() const { return frames_; }
  int found() const;
  bool has_ground_truth() const { return has_truth_; }
  const Scores& scores() const { return scores_; }
  // The frame shown, in the table and marked in the plots (-1 = none).
  void SelectFrame(int index);
  int selected_frame() const;

  OptionsForm* form() const { return form_; }
  const DetectorOptions& used_detector_options() const { return used_options_; }
  QTableWidget* table() const { return table_; }
  FramePlot* pose_plot() const { return pose_plot_; }
  FramePlot* error_plot() const { return error_plot_; }
  ImageView* image_view() const { return image_view_; }
  QLabel* summary() const { return summary_; }

  // Table columns.
  enum Column { kFrame, kResult, kInliers, kTimeMs, kCentreErrorMm, kRotationErrorDeg, kColumns };

 private:
  struct Worker;
  void OnDone();
  void ShowFrame(int index);
  void FillTable();
  void FillPlots();
  Scores ComputeScores() const;

  StudioWindow* window_;
  CaptureOptions capture_options_;
  DetectOptions detect_options_;
  OptionRegistry registry_;
  OptionsForm* form_ = nullptr;
  QScrollArea* form_area_ = nullptr;
  QLabel* summary_ = nullptr;
  ImageView* image_view_ = nullptr;
  QTableWidget* table_ = nullptr;
  FramePlot* pose_plot_ = nullptr;
  FramePlot* error_plot_ = nullptr;
  QTabWidget* plots_ = nullptr;
  QSplitter* bottom_ = nullptr;  // The table | the plots.

  std::unique_ptr<Worker> worker_;
  std::unique_ptr<Capture> capture_;
  std::unique_ptr<RectifiedStereo> rectified_;
  std::vector<Frame> frames_;
  GroundTruth truth_;
  bool has_truth_ = false;
  QString truth_problem_;  // Why a gt.json present was not used.
  Scores scores_;
  DetectorOptions used_options_;
  Model model_;  // The model the last run detected (drawn in its frames).
};

}  // namespace aerograsp
