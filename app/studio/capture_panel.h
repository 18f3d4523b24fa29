// The Capture tab: the open capture (Capture::Open), a thumbnail per frame (at most about 48,
// evenly spaced), the rectified pair of the selected frame with its grid of rows and the stable
// stereo features the build would use (modeling/runtime/stereo_features.h with the Build form's
// feature and stereo options: grey circles the left keypoints, green the stable pairs) and the
// calibration summary (intrinsics, baseline in mm, the rectified camera, the capture's
// warnings). A capture that cannot be opened shows Capture::Open's message, the command line's.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <QString>
#include <QWidget>

#include "io/capture.h"

class QLabel;
class QListWidget;
class QPlainTextEdit;

namespace aerograsp {

class ImageView;
class StudioWindow;

class CapturePanel : public QWidget {
 public:
  CapturePanel(StudioWindow* window, QWidget* parent);
  ~CapturePanel() override;

  // Opens a capture folder (or side-by-side video) in place of the open one. On failure returns
  // false with Capture::Open's message in *error (also shown in the tab); the open one stays.
  bool Open(const QString& path, QString* error);
  const Capture* capture() const { return capture_.get(); }
  const std::vector<std::string>& frame_names() const { return frame_names_; }

 private:
  void ShowFramePair(int row);

  StudioWindow* window_;
  std::unique_ptr<Capture> capture_;
  std::vector<std::string> frame_names_;
  QListWidget* thumbnails_ = nullptr;
  ImageView* pair_view_ = nullptr;
  QLabel* pair_caption_ = nullptr;
  QPlainTextEdit* calibration_text_ = nullptr;
};

}  // namespace aerograsp
