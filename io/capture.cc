#include "io/capture.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <set>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "io/error.h"
#include "io/image_file.h"
#include "io/options.h"
#include "io/ros1_bag.h"
#include "io/ros2_bag.h"
#include "io/ros_bag.h"
#include "io/text.h"

namespace aerograsp {
namespace {

namespace fs = std::filesystem;

bool HasExtension(const fs::path& p, std::initializer_list<const char*> extensions) {
  const std::string ext = Lower(p.extension().string());
  for (const char* e : extensions) {
    if (ext == e) return true;
  }
  return false;
}

bool IsImageFile(const fs::path& p) {
  return fs::is_regular_file(p) &&
         HasExtension(p, {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm"});
}

bool IsVideoFile(const fs::path& p) {
  return fs::is_regular_file(p) && HasExtension(p, {".mp4", ".avi", ".mov", ".mkv"});
}

// Image file names in `dir`, sorted.
std::vector<std::string> ListImages(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (IsImageFile(e.path())) names.push_back(e.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::vector<fs::path> ListFiles(const fs::path& dir, bool (*keep)(const fs::path&)) {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (keep(e.path())) out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::string SizeText(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

cv::Mat ReadImage(const fs::path& path) {
  return ReadImageFile(path.string(), cv::IMREAD_ANYCOLOR, "image");
}

void CheckImageSize(const cv::Mat& image, const CameraIntrinsics& camera, const std::string& what,
                    const std::string& calibration_source) {
  if (image.cols != camera.width || image.rows != camera.height) {
    throw Error(what + ": image is " + SizeText(image.cols, image.rows) + " but the calibration (" +
                calibration_source + ") describes " + SizeText(camera.width, camera.height));
  }
}

// A mask file as CV_8UC1 (colour converted), checked against the size of its image.
cv::Mat ReadMask(const fs::path& file, const cv::Size& image_size, const std::string& image_name) {
  const cv::Mat mask = ReadImageFile(file.string(), cv::IMREAD_GRAYSCALE, "mask");
  if (mask.size() != image_size) {
    throw Error(file.string() + ": mask is " + SizeText(mask.cols, mask.rows) + " but its image " +
                image_name + " is " + SizeText(image_size.width, image_size.height));
  }
  return mask;
}

// The mask of the image named `image_name` (relative to the capture folder) in `dir`: COLMAP's
// name (image name + ".png") first, then the image's own name. "" when neither exists.
std::string FindMaskFile(const fs::path& dir, const std::string& image_name) {
  for (const fs::path& candidate : {dir / (image_name + ".png"), dir / image_name}) {
    if (fs::is_regular_file(candidate)) return candidate.string();
  }
  return "";
}

// Splits a side-by-side image (left half = left camera).
StereoFrame SplitSideBySide(const cv::Mat& image, const std::string& name,
                            const StereoCalibration& calibration, const std::string& what) {
  if (image.cols != 2 * calibration.left.width || image.rows != calibration.left.height) {
    throw Error(what + ": side-by-side image is " + SizeText(image.cols, image.rows) +
                " but the calibration (" + calibration.source + ") describes two " +
                SizeText(calibration.left.width, calibration.left.height) + " images");
  }
  StereoFrame frame;
  frame.name = name;
  const int w = calibration.left.width;
  frame.left = image(cv::Rect(0, 0, w, image.rows)).clone();
  frame.right = image(cv::Rect(w, 0, w, image.rows)).clone();
  return frame;
}

// What Open() found, handed to the concrete capture.
struct CaptureInfo {
  std::string path, layout, calibration_format;
  StereoCalibration calibration;
  std::vector<std::string> frame_names, warnings;
};

class CaptureBase : public Capture {
 public:
  explicit CaptureBase(CaptureInfo info) {
    path_ = info.path;
    layout_ = info.layout;
    calibration_format_ = info.calibration_format;
    format_ = layout_ + (calibration_format_ == "calibration.yaml" ||
                                 (layout_ == "euroc" && calibration_format_ == "euroc-sensor-yaml")
                             ? ""
                             : "+" + calibration_format_);
    calibration_ = std::move(info.calibration);
    frame_names_ = std::move(info.frame_names);
    warnings_ = std::move(info.warnings);
  }
};

// Separate left and right image files (folders, flat-pairs, euroc). Read() only touches
// immutable members, so it is safe to call from several threads.
class PairedFilesCapture : public CaptureBase {
 public:
  PairedFilesCapture(CaptureInfo info, std::vector<std::string> left,
                     std::vector<std::string> right)
      : CaptureBase(std::move(info)), left_(std::move(left)), right_(std::move(right)) {}

  std::string LeftImageName(size_t i) const override { return left_.at(i); }
  std::string RightImageName(size_t i) const override { return right_.at(i); }

  StereoFrame ReadImages(size_t i) const override {
    if (i >= size()) throw Error(path_ + ": frame " + std::to_string(i) + " out of range");
    StereoFrame frame;
    frame.name = frame_names_[i];
    const fs::path root(path_);
    frame.left = ReadImage(root / left_[i]);
    frame.right = ReadImage(root / right_[i]);
    CheckImageSize(frame.left, calibration_.left, (root / left_[i]).string(), calibration_.source);
    CheckImageSize(frame.right, calibration_.right, (root / right_[i]).string(),
                   calibration_.source);
    return frame;
  }

 private:
  std::vector<std::string> left_, right_;  // Relative to path_.
};

// frames/ with side-by-side images. Thread-safe like PairedFilesCapture.
class SideBySideFilesCapture : public CaptureBase {
 public:
  SideBySideFilesCapture(CaptureInfo info, std::vector<std::string> files)
      : CaptureBase(std::move(info)), files_(std::move(files)) {}

  std::string LeftImageName(size_t i) const override { return "left/" + frame_names_.at(i); }
  std::string RightImageName(size_t i) const override { return "right/" + frame_names_.at(i); }

  StereoFrame ReadImages(size_t i) const override {
    if (i >= size()) throw Error(path_ + ": frame " + std::to_string(i) + " out of range");
    const fs::path file = fs::path(path_) / files_[i];
    return SplitSideBySide(ReadImage(file), frame_names_[i], calibration_, file.string());
  }

 private:
  std::vector<std::string> files_;  // Relative to path_.
};

// Frames of one video file, decoded exactly: frame i is the i-th frame the decoder returns from
// the start (container seeks are inexact for some codecs). Frames asked for in order, or out of
// order within the last `kCache` decoded ones (what two workers reading neighbouring frames do),
// cost one decode; an earlier frame reopens the file and decodes forward. Thread-safe (a mutex).
class ExactVideoReader {
 public:
  explicit ExactVideoReader(std::string path) : path_(std::move(path)) {}

  const std::string& path() const { return path_; }

  cv::Mat Get(size_t i) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& [index, image] : cache_) {
      if (index == i) return image;
    }
    if (!video_.isOpened() || i < next_) Reopen();
    while (next_ <= i) {
      cv::Mat image;
      bool ok = false;
      try {
        ok = video_.read(image) && !image.empty();
      } catch (const cv::Exception& e) {
        throw Error(path_ + ": cannot decode frame " + std::to_string(next_) + " (" + e.err + ")");
      }
      if (!ok) {
        video_.release();
        throw Error(path_ + ": cannot read frame " + std::to_string(next_) +
                    " (the video ends or is damaged there)");
      }
      cache_.emplace_back(next_++, image);
      if (cache_.size() > kCache) cache_.erase(cache_.begin());
    }
    return cache_.back().second;
  }

 private:
  static constexpr size_t kCache = 8;

  void Reopen() {
    video_.release();
    bool ok = false;
    try {
      ok = video_.open(path_);
    } catch (const cv::Exception& e) {
      throw Error(path_ + ": cannot open the video (" + e.err + ")");
    }
    if (!ok) throw Error(path_ + ": cannot open the video");
    next_ = 0;
    cache_.clear();
  }

  std::string path_;
  std::mutex mutex_;
  cv::VideoCapture video_;
  size_t next_ = 0;
  std::vector<std::pair<size_t, cv::Mat>> cache_;
};

// A side-by-side video.
class SideBySideVideoCapture : public CaptureBase {
 public:
  SideBySideVideoCapture(CaptureInfo info, const std::string& video_path)
      : CaptureBase(std::move(info)), video_(std::make_unique<ExactVideoReader>(video_path)) {}

  std::string LeftImageName(size_t i) const override { return "left/" + frame_names_.at(i); }
  std::string RightImageName(size_t i) const override { return "right/" + frame_names_.at(i); }

  StereoFrame ReadImages(size_t i) const override {
    if (i >= size()) throw Error(video_->path() + ": frame " + std::to_string(i) + " out of range");
    return SplitSideBySide(video_->Get(i), frame_names_[i], calibration_,
                           video_->path() + " frame " + std::to_string(i));
  }

 private:
  std::unique_ptr<ExactVideoReader> video_;
};

// Two video files, frame i of the left one paired with frame i of the right one.
class TwoVideoCapture : public CaptureBase {
 public:
  TwoVideoCapture(CaptureInfo info, const std::string& left, const std::string& right)
      : CaptureBase(std::move(info)),
        left_(std::make_unique<ExactVideoReader>(left)),
        right_(std::make_unique<ExactVideoReader>(right)) {}

  std::string LeftImageName(size_t i) const override { return "left/" + frame_names_.at(i); }
  std::string RightImageName(size_t i) const override { return "right/" + frame_names_.at(i); }

  StereoFrame ReadImages(size_t i) const override {
    if (i >= size()) throw Error(path_ + ": frame " + std::to_string(i) + " out of range");
    StereoFrame frame;
    frame.name = frame_names_[i];
    frame.left = left_->Get(i).clone();
    frame.right = right_->Get(i).clone();
    CheckImageSize(frame.left, calibration_.left, left_->path() + " frame " + std::to_string(i),
                   calibration_.source);
    CheckImageSize(frame.right, calibration_.right, right_->path() + " frame " + std::to_string(i),
                   calibration_.source);
    return frame;
  }

 private:
  std::unique_ptr<ExactVideoReader> left_, right_;
};

std::string FrameNumberName(size_t i) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%06zu.png", i);
  return buf;
}

// ---------------------------------------------------------------------------------------------
// Calibration lookup in a folder.

struct FoundCalibration {
  StereoCalibration calibration;
  std::string format;
};

// Reads the calibration in `dir` for one camera image of `width` x `height`. Throws when none.
FoundCalibration ReadFolderCalibration(const fs::path& dir, int width, int height,
                                       const CaptureOptions& options,
                                       std::vector<std::string>* warnings) {
  std::vector<std::pair<std::string, fs::path>> found;  // format, file
  for (const char* name : {"calibration.yaml", "calibration.yml"}) {
    if (fs::is_regular_file(dir / name)) found.emplace_back("calibration.yaml", dir / name);
  }
  const bool has_intrinsics = fs::is_regular_file(dir / "intrinsics.yml");
  const bool has_extrinsics = fs::is_regular_file(dir / "extrinsics.yml");
  if (has_intrinsics || has_extrinsics)
    found.emplace_back("opencv-stereo-calib", dir / "intrinsics.yml");
  for (const fs::path& p : ListFiles(dir, [](const fs::path& f) {
         return fs::is_regular_file(f) && HasExtension(f, {".conf"}) &&
                f.filename().string().rfind("SN", 0) == 0;
       })) {
    found.emplace_back("zed-conf", p);
  }
  if (found.empty()) {
    throw Error(dir.string() +
                ": no calibration found (looked for calibration.yaml, intrinsics.yml + "
                "extrinsics.yml, a ZED SN*.conf)");
  }
  if (found.size() > 1) {
    std::string all;
    for (const auto& f : found) all += (all.empty() ? "" : ", ") + f.second.filename().string();
    warnings->push_back(dir.string() + ": several calibrations (" + all + "); using " +
                        found.front().second.filename().string());
  }
  FoundCalibration out;
  out.format = found.front().first;
  const fs::path& file = found.front().second;
  if (out.format == "calibration.yaml") {
    out.calibration = ReadCalibrationYaml(file.string());
  } else if (out.format == "opencv-stereo-calib") {
    if (!has_intrinsics)
      throw Error((dir / "intrinsics.yml").string() + ": missing (extrinsics.yml needs it)");
    if (!has_extrinsics)
      throw Error((dir / "extrinsics.yml").string() + ": missing (intrinsics.yml needs it)");
    out.calibration = ReadOpenCvStereoCalib((dir / "intrinsics.yml").string(),
                                            (dir / "extrinsics.yml").string(), options.calib_unit);
    if (out.calibration.left.width == 0) {
      out.calibration.left.width = out.calibration.right.width = width;
      out.calibration.left.height = out.calibration.right.height = height;
    }
    out.calibration.Validate();
  } else {
    out.calibration = ReadZedConf(file.string(), width, height);
  }
  return out;
}

}  // namespace

// Warnings every capture gets from its calibration (declared in io/ros_bag.h, which uses it too).
void AddCalibrationWarnings(const StereoCalibration& c, const std::string& calibration_format,
                            std::vector<std::string>* warnings) {
  const double b = c.BaselineM();
  if (b < 0.01 || b > 2.0) {
    std::ostringstream s;
    s << c.source << ": baseline " << b << " m looks implausible (expected 1 cm .. 2 m)";
    if (calibration_format == "opencv-stereo-calib") {
      s << "; T is in the chessboard's unit: set --capture.calib_unit to metres per unit (e.g. "
           "0.001 for mm, 0.025 for 25 mm squares)";
    } else {
      s << "; check the unit of T";
    }
    warnings->push_back(s.str());
  }
  const cv::Vec3d right_centre_in_left = -(c.right_from_left_R.t() * c.right_from_left_t);
  if (right_centre_in_left[0] < 0 &&
      std::abs(right_centre_in_left[0]) > std::abs(right_centre_in_left[1])) {
    warnings->push_back(c.source +
                        ": the right camera sits left of the left camera (T_x > 0): the images "
                        "labelled left and right look swapped; disparities will be negative");
  }
}

namespace {

// ---------------------------------------------------------------------------------------------
// Layouts.

std::string Unpaired(const std::vector<std::string>& names) {
  std::string s = std::to_string(names.size()) + " (e.g. " + names.front();
  if (names.size() > 1) s += ", " + names[1];
  return s + ")";
}

void CheckPairs(const fs::path& root, const std::string& left_where, const std::string& right_where,
                const std::vector<std::string>& left_only,
                const std::vector<std::string>& right_only) {
  if (left_only.empty() && right_only.empty()) return;
  std::string msg = root.string() + ": unpaired images:";
  if (!left_only.empty())
    msg += " " + Unpaired(left_only) + " in " + left_where + " without a partner in " +
           right_where + ";";
  if (!right_only.empty())
    msg += " " + Unpaired(right_only) + " in " + right_where + " without a partner in " +
           left_where + ";";
  msg.pop_back();
  throw Error(msg);
}

// Checks the first pair against the calibration (the rest are checked by Read()).
void CheckFirstPair(const fs::path& root, const std::string& left, const std::string& right,
                    const StereoCalibration& c) {
  CheckImageSize(ReadImage(root / left), c.left, (root / left).string(), c.source);
  CheckImageSize(ReadImage(root / right), c.right, (root / right).string(), c.source);
}

std::unique_ptr<Capture> OpenFolders(const fs::path& root, const CaptureOptions& options) {
  const std::vector<std::string> left = ListImages(root / "left");
  const std::vector<std::string> right = ListImages(root / "right");
  const std::set<std::string> right_set(right.begin(), right.end());
  const std::set<std::string> left_set(left.begin(), left.end());
  std::vector<std::string> left_only, right_only, names;
  for (const auto& n : left) (right_set.count(n) ? names : left_only).push_back(n);
  for (const auto& n : right) {
    if (!left_set.count(n)) right_only.push_back(n);
  }
  CheckPairs(root, "left/", "right/", left_only, right_only);
  if (names.empty()) throw Error(root.string() + ": left/ and right/ hold no images (png, jpg)");
  const cv::Mat first = ReadImage(root / "left" / names.front());
  CaptureInfo info;
  info.path = root.string();
  info.layout = "folders";
  FoundCalibration cal =
      ReadFolderCalibration(root, first.cols, first.rows, options, &info.warnings);
  info.calibration = cal.calibration;
  info.calibration_format = cal.format;
  std::vector<std::string> left_rel, right_rel;
  for (const auto& n : names) {
    left_rel.push_back("left/" + n);
    right_rel.push_back("right/" + n);
  }
  CheckFirstPair(root, left_rel.front(), right_rel.front(), info.calibration);
  AddCalibrationWarnings(info.calibration, info.calibration_format, &info.warnings);
  info.frame_names = names;
  return std::make_unique<PairedFilesCapture>(std::move(info), left_rel, right_rel);
}

// leftNN.ext + rightNN.ext in one folder (OpenCV's stereo_calib sample layout).
std::unique_ptr<Capture> OpenFlatPairs(const fs::path& root, const CaptureOptions& options) {
  std::map<std::string, std::string> left, right;  // key (name without the prefix) -> file
  for (const std::string& n : ListImages(root)) {
    const std::string l = Lower(n);
    if (l.rfind("left", 0) == 0) left[l.substr(4)] = n;
    if (l.rfind("right", 0) == 0) right[l.substr(5)] = n;
  }
  std::vector<std::string> left_only, right_only, left_rel, right_rel;
  for (const auto& [key, file] : left) {
    auto r = right.find(key);
    if (r == right.end()) {
      left_only.push_back(file);
    } else {
      left_rel.push_back(file);
      right_rel.push_back(r->second);
    }
  }
  for (const auto& [key, file] : right) {
    if (!left.count(key)) right_only.push_back(file);
  }
  CheckPairs(root, "left*", "right*", left_only, right_only);
  const cv::Mat first = ReadImage(root / left_rel.front());
  CaptureInfo info;
  info.path = root.string();
  info.layout = "flat-pairs";
  FoundCalibration cal =
      ReadFolderCalibration(root, first.cols, first.rows, options, &info.warnings);
  info.calibration = cal.calibration;
  info.calibration_format = cal.format;
  CheckFirstPair(root, left_rel.front(), right_rel.front(), info.calibration);
  AddCalibrationWarnings(info.calibration, info.calibration_format, &info.warnings);
  info.frame_names = left_rel;
  return std::make_unique<PairedFilesCapture>(std::move(info), left_rel, right_rel);
}

std::unique_ptr<Capture> OpenSideBySideFrames(const fs::path& root, const CaptureOptions& options) {
  const std::vector<std::string> names = ListImages(root / "frames");
  if (names.empty()) throw Error((root / "frames").string() + ": holds no images (png, jpg)");
  const fs::path first_path = root / "frames" / names.front();
  const cv::Mat first = ReadImage(first_path);
  if (first.cols % 2 != 0) {
    throw Error(first_path.string() + ": side-by-side image width " + std::to_string(first.cols) +
                " is odd");
  }
  CaptureInfo info;
  info.path = root.string();
  info.layout = "side-by-side";
  FoundCalibration cal =
      ReadFolderCalibration(root, first.cols / 2, first.rows, options, &info.warnings);
  info.calibration = cal.calibration;
  info.calibration_format = cal.format;
  SplitSideBySide(first, names.front(), info.calibration, first_path.string());
  AddCalibrationWarnings(info.calibration, info.calibration_format, &info.warnings);
  info.frame_names = names;
  std::vector<std::string> files;
  for (const auto& n : names) files.push_back("frames/" + n);
  return std::make_unique<SideBySideFilesCapture>(std::move(info), files);
}

// Opens a video and returns its first frame and its frame count (counted by decoding: the
// container's count can be missing or wrong).
cv::Mat FirstFrameAndCount(const fs::path& video, size_t* count) {
  cv::VideoCapture cap;
  try {
    cap.open(video.string());
  } catch (const cv::Exception& e) {
    throw Error(video.string() + ": cannot open the video (" + e.err + ")");
  }
  if (!cap.isOpened()) throw Error(video.string() + ": cannot open the video");
  cv::Mat first;
  if (!cap.read(first) || first.empty())
    throw Error(video.string() + ": cannot read the first frame");
  *count = 1;
  while (cap.grab()) ++*count;
  return first;
}

std::unique_ptr<Capture> OpenVideo(const fs::path& video, const fs::path& calibration_dir,
                                   const CaptureOptions& options) {
  size_t count = 0;
  const cv::Mat first = FirstFrameAndCount(video, &count);
  if (first.cols % 2 != 0) {
    throw Error(video.string() + ": side-by-side frame width " + std::to_string(first.cols) +
                " is odd");
  }
  CaptureInfo info;
  info.path = calibration_dir.string();
  info.layout = "side-by-side-video";
  FoundCalibration cal =
      ReadFolderCalibration(calibration_dir, first.cols / 2, first.rows, options, &info.warnings);
  info.calibration = cal.calibration;
  info.calibration_format = cal.format;
  SplitSideBySide(first, FrameNumberName(0), info.calibration, video.string() + " frame 0");
  AddCalibrationWarnings(info.calibration, info.calibration_format, &info.warnings);
  for (size_t i = 0; i < count; ++i) info.frame_names.push_back(FrameNumberName(i));
  return std::make_unique<SideBySideVideoCapture>(std::move(info), video.string());
}

// Two videos, left and right, frame i with frame i. Unequal lengths: the common frames are used
// and a warning says how many were left out.
std::unique_ptr<Capture> OpenTwoVideos(const fs::path& left, const fs::path& right,
                                       const fs::path& calibration_dir,
                                       const CaptureOptions& options) {
  size_t n_left = 0, n_right = 0;
  const cv::Mat first_left = FirstFrameAndCount(left, &n_left);
  const cv::Mat first_right = FirstFrameAndCount(right, &n_right);
  CaptureInfo info;
  info.path = calibration_dir.string();
  info.layout = "two-videos";
  FoundCalibration cal = ReadFolderCalibration(calibration_dir, first_left.cols, first_left.rows,
                                               options, &info.warnings);
  info.calibration = cal.calibration;
  info.calibration_format = cal.format;
  CheckImageSize(first_left, info.calibration.left, left.string() + " frame 0",
                 info.calibration.source);
  CheckImageSize(first_right, info.calibration.right, right.string() + " frame 0",
                 info.calibration.source);
  if (n_left != n_right) {
    info.warnings.push_back(calibration_dir.string() + ": " + left.filename().string() + " has " +
                            std::to_string(n_left) + " frames and " + right.filename().string() +
                            " " + std::to_string(n_right) + "; using the first " +
                            std::to_string(std::min(n_left, n_right)) + " of each");
  }
  AddCalibrationWarnings(info.calibration, info.calibration_format, &info.warnings);
  for (size_t i = 0; i < std::min(n_left, n_right); ++i)
    info.frame_names.push_back(FrameNumberName(i));
  return std::make_unique<TwoVideoCapture>(std::move(info), left.string(), right.string());
}

// The videos named left.* and right.* (case-insensitive) among `videos`, if both are there.
bool FindLeftRightVideos(const std::vector<fs::path>& videos, fs::path* left, fs::path* right) {
  *left = *right = fs::path();
  for (const fs::path& v : videos) {
    const std::string stem = Lower(v.stem().string());
    if (stem == "left") *left = v;
    if (stem == "right") *right = v;
  }
  return !left->empty() && !right->empty();
}

// One EuRoC camera: (timestamp ns, file relative to the capture root), from data.csv or the file
// names in data/.
std::vector<std::pair<int64_t, std::string>> EurocStamps(const fs::path& root,
                                                         const fs::path& cam) {
  const fs::path data = cam / "data";
  if (!fs::is_directory(data)) throw Error(data.string() + ": missing image folder");
  const std::string rel = fs::relative(data, root).generic_string() + "/";
  std::vector<std::pair<int64_t, std::string>> out;
  const fs::path csv = cam / "data.csv";
  if (fs::is_regular_file(csv)) {
    std::ifstream in(csv);
    std::string line;
    int line_no = 0;
    while (std::getline(in, line)) {
      ++line_no;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.empty() || line[0] == '#') continue;
      const size_t comma = line.find(',');
      std::string file = comma == std::string::npos ? "" : line.substr(comma + 1);
      file.erase(0, file.find_first_not_of(' '));
      char* end = nullptr;
      const long long stamp = std::strtoll(line.c_str(), &end, 10);
      if (comma == std::string::npos || end != line.c_str() + comma || file.empty()) {
        throw Error(csv.string() + ":" + std::to_string(line_no) +
                    ": expected 'timestamp_ns,filename', got '" + line + "'");
      }
      out.emplace_back(stamp, rel + file);
    }
  } else {
    for (const std::string& n : ListImages(data)) {
      const std::string stem = fs::path(n).stem().string();
      char* end = nullptr;
      const long long stamp = std::strtoll(stem.c_str(), &end, 10);
      if (stem.empty() || *end != '\0') {
        throw Error((data / n).string() + ": file name is not a timestamp (and " + csv.string() +
                    " is missing)");
      }
      out.emplace_back(stamp, rel + n);
    }
  }
  if (out.empty()) throw Error(cam.string() + ": no images");
  std::sort(out.begin(), out.end());
  return out;
}

std::unique_ptr<Capture> OpenEuroc(const fs::path& root, const fs::path& mav0) {
  CaptureInfo info;
  info.path = root.string();
  info.layout = "euroc";
  // A Kalibr camchain next to the data wins over the sensor.yaml files.
  std::vector<fs::path> camchains;
  for (const fs::path& dir : {root, mav0}) {
    for (const fs::path& p : ListFiles(dir, [](const fs::path& f) {
           return fs::is_regular_file(f) && HasExtension(f, {".yaml", ".yml"}) &&
                  f.filename().string().find("camchain") != std::string::npos;
         })) {
      camchains.push_back(p);
    }
  }
  if (!camchains.empty()) {
    info.calibration = ReadKalibrCamchain(camchains.front().string(), &info.warnings);
    info.calibration_format = "kalibr-camchain";
  } else {
    info.calibration = ReadEurocSensors((mav0 / "cam0" / "sensor.yaml").string(),
                                        (mav0 / "cam1" / "sensor.yaml").string());
    info.calibration_format = "euroc-sensor-yaml";
  }
  // Pair by timestamp (1 ms tolerance; the two cameras are triggered together).
  const auto cam0 = EurocStamps(root, mav0 / "cam0");
  const auto cam1 = EurocStamps(root, mav0 / "cam1");
  const int64_t tolerance_ns = 1000000;
  std::map<int64_t, std::string> cam1_by_stamp(cam1.begin(), cam1.end());
  std::set<int64_t> cam1_used;
  std::vector<std::string> left, right, left_only, right_only, names;
  size_t dropped = 0;
  constexpr int64_t kMinStamp = std::numeric_limits<int64_t>::min();
  constexpr int64_t kMaxStamp = std::numeric_limits<int64_t>::max();
  for (const auto& [stamp, file] : cam0) {
    // The window saturates at int64's limits (a stamp there must not overflow).
    const int64_t lo = stamp < kMinStamp + tolerance_ns ? kMinStamp : stamp - tolerance_ns;
    const int64_t hi = stamp > kMaxStamp - tolerance_ns ? kMaxStamp : stamp + tolerance_ns;
    auto it = cam1_by_stamp.lower_bound(lo);
    const bool paired = it != cam1_by_stamp.end() && it->first <= hi && !cam1_used.count(it->first);
    const bool exists = fs::is_regular_file(root / file);
    if (!paired) {
      if (exists) {
        left_only.push_back(file);
      } else {
        ++dropped;
      }
      continue;
    }
    cam1_used.insert(it->first);
    const bool partner_exists = fs::is_regular_file(root / it->second);
    if (exists != partner_exists) {
      throw Error((root / (exists ? it->second : file)).string() +
                  ": image listed in data.csv is missing (its partner " +
                  (exists ? file : it->second) + " exists)");
    }
    if (!exists) {
      ++dropped;
      continue;
    }
    left.push_back(file);
    right.push_back(it->second);
    names.push_back(fs::path(file).filename().string());
  }
  for (const auto& [stamp, file] : cam1) {
    if (cam1_used.count(stamp)) continue;
    if (fs::is_regular_file(root / file)) {
      right_only.push_back(file);
    } else {
      ++dropped;
    }
  }
  CheckPairs(root, "mav0/cam0", "mav0/cam1", left_only, right_only);
  if (dropped > 0) {
    info.warnings.push_back(root.string() + ": " + std::to_string(dropped) +
                            " data.csv rows point to absent images without a partner; ignored");
  }
  if (left.empty()) throw Error(root.string() + ": no stereo pairs in mav0/cam0 + mav0/cam1");
  CheckFirstPair(root, left.front(), right.front(), info.calibration);
  AddCalibrationWarnings(info.calibration, info.calibration_format, &info.warnings);
  info.frame_names = names;
  return std::make_unique<PairedFilesCapture>(std::move(info), left, right);
}

bool IsEurocMav0(const fs::path& dir) {
  return fs::is_directory(dir / "cam0") && fs::is_directory(dir / "cam1");
}

}  // namespace

bool CaptureOptions::Check(std::string* error) const {
  if (!CheckRegistered(*this, error)) return false;
  if (left_topic.empty() != right_topic.empty()) {
    if (error) *error = "capture.left_topic and capture.right_topic must be given together";
    return false;
  }
  return true;
}

void CaptureOptions::Register(OptionRegistry* registry) {
  registry
      ->Add("capture.calib_unit", &calib_unit,
            "Metres per unit of the calibration's T (stereo_calib: one chessboard square)")
      .Range(1e-9, 1e9);
  registry->Add("capture.left_video", &left_video,
                "Left camera's video file of a two-video capture (relative to the capture folder)");
  registry->Add(
      "capture.right_video", &right_video,
      "Right camera's video file of a two-video capture (relative to the capture folder)");
  registry->Add("capture.masks", &masks,
                "Folder of per-image masks, COLMAP's names (left/000012.png.png; black = ignore), "
                "relative to the capture folder; default: masks/ when present");
  registry->Add(
      "capture.left_topic", &left_topic,
      "ROS bag: the left image topic (Image or CompressedImage); default: the first "
      "known stereo pair present (ZED, RealSense infra1/2, EuRoC cam0/1, .../left|right)");
  registry->Add("capture.right_topic", &right_topic,
                "ROS bag: the right image topic (with --capture.left_topic)");
  registry
      ->Add("capture.stamp_tolerance_ms", &stamp_tolerance_ms,
            "ROS bag: largest difference of a left and a right header stamp in one pair, ms")
      .Min(0);
  registry->Add("capture.calibration", &calibration,
                "ROS bag: calibration file used instead of the CameraInfo topics "
                "(calibration.yaml, Kalibr camchain*.yaml, ZED SN*.conf)");
}

StereoFrame Capture::Read(size_t i) const {
  StereoFrame frame = ReadImages(i);
  if (!left_mask_files_.empty()) {
    if (!left_mask_files_.at(i).empty())
      frame.left_mask = ReadMask(left_mask_files_[i], frame.left.size(), LeftImageName(i));
    if (!right_mask_files_.at(i).empty())
      frame.right_mask = ReadMask(right_mask_files_[i], frame.right.size(), RightImageName(i));
  }
  return frame;
}

void Capture::FindMasks(const CaptureOptions& options) {
  fs::path dir;
  if (!options.masks.empty()) {
    dir = fs::path(options.masks).is_absolute() ? fs::path(options.masks)
                                                : fs::path(path_) / options.masks;
    if (!fs::is_directory(dir)) throw Error("capture.masks: " + dir.string() + ": no such folder");
  } else if (fs::is_directory(fs::path(path_) / "masks")) {
    dir = fs::path(path_) / "masks";
  } else {
    return;
  }
  dir = dir.lexically_normal();
  masks_dir_ = dir.string();
  const size_t n = size();
  left_mask_files_.assign(n, "");
  right_mask_files_.assign(n, "");
  size_t n_left = 0, n_right = 0, n_both = 0;
  std::string first_missing;
  for (size_t i = 0; i < n; ++i) {
    left_mask_files_[i] = FindMaskFile(dir, LeftImageName(i));
    right_mask_files_[i] = FindMaskFile(dir, RightImageName(i));
    const bool has_left = !left_mask_files_[i].empty(), has_right = !right_mask_files_[i].empty();
    n_left += has_left;
    n_right += has_right;
    n_both += has_left && has_right;
    if (first_missing.empty() && !(has_left && has_right)) {
      const std::string name = has_left ? RightImageName(i) : LeftImageName(i);
      first_missing = (dir / (name + ".png")).string() + " (or " + (dir / name).string() + ")";
    }
  }
  has_masks_ = n_left + n_right > 0;
  // The first mask is checked now, like the first image pair; Read() checks the others.
  for (size_t i = 0; i < n && has_masks_; ++i) {
    if (!left_mask_files_[i].empty()) {
      ReadMask(left_mask_files_[i], {calibration_.left.width, calibration_.left.height},
               LeftImageName(i));
      break;
    }
    if (!right_mask_files_[i].empty()) {
      ReadMask(right_mask_files_[i], {calibration_.right.width, calibration_.right.height},
               RightImageName(i));
      break;
    }
  }
  if (n_both < n) {
    const std::string total = std::to_string(n);
    warnings_.push_back(masks_dir_ + ": masks for " + std::to_string(n_both) + " of " + total +
                        " frames (left images " + std::to_string(n_left) + " of " + total +
                        ", right images " + std::to_string(n_right) + " of " + total +
                        "); images without a mask are used whole; first missing: " + first_missing);
  }
}

namespace {

// Detects the layout of `p` and opens it (without masks).
std::unique_ptr<Capture> OpenLayout(const fs::path& p, const CaptureOptions& options) {
  const std::string path = p.string();
  if (IsRos2Bag(path)) return OpenRos2Bag(path, options);
  if (IsRos1Bag(path)) return OpenRos1Bag(path, options);
  if (!options.calibration.empty()) {
    throw Error("capture.calibration is used for ROS bags only; " + path +
                " is not one (other layouts read the calibration in the capture folder)");
  }
  if (fs::is_regular_file(p)) {
    if (!IsVideoFile(p)) {
      throw Error(path + ": not a capture folder or a side-by-side video (.mp4, .avi)");
    }
    const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
    return OpenVideo(p, dir, options);
  }
  if (IsEurocMav0(p / "mav0")) return OpenEuroc(p, p / "mav0");
  if (p.filename() == "mav0" && IsEurocMav0(p)) return OpenEuroc(p, p);
  if (fs::is_directory(p / "left") && fs::is_directory(p / "right")) return OpenFolders(p, options);
  if (fs::is_directory(p / "left") || fs::is_directory(p / "right")) {
    throw Error(path + ": has " +
                (fs::is_directory(p / "left") ? "left/ but no right/" : "right/ but no left/") +
                " folder");
  }
  if (!options.left_video.empty() || !options.right_video.empty()) {
    if (options.left_video.empty() || options.right_video.empty())
      throw Error("capture.left_video and capture.right_video must be given together");
    auto resolve = [&](const std::string& name) {
      const fs::path v = fs::path(name).is_absolute() ? fs::path(name) : p / name;
      if (!fs::is_regular_file(v)) throw Error(v.string() + ": no such video file");
      return v;
    };
    return OpenTwoVideos(resolve(options.left_video), resolve(options.right_video), p, options);
  }
  if (fs::is_directory(p / "frames")) return OpenSideBySideFrames(p, options);
  const std::vector<fs::path> videos = ListFiles(p, IsVideoFile);
  fs::path left_video, right_video;
  if (FindLeftRightVideos(videos, &left_video, &right_video))
    return OpenTwoVideos(left_video, right_video, p, options);
  if (videos.size() > 1) {
    throw Error(path + ": holds " + std::to_string(videos.size()) +
                " videos and none named left.* + right.*; pass the side-by-side one as the "
                "capture path, or name the two with --capture.left_video and "
                "--capture.right_video");
  }
  if (videos.size() == 1) return OpenVideo(videos.front(), p, options);
  for (const std::string& n : ListImages(p)) {
    const std::string l = Lower(n);
    if (l.rfind("left", 0) == 0 || l.rfind("right", 0) == 0) return OpenFlatPairs(p, options);
  }
  throw Error(
      path +
      ": no stereo images found (looked for left/ + right/, frames/, mav0/cam0 + "
      "mav0/cam1, left.mp4 + right.mp4, a side-by-side .mp4/.avi, leftNN/rightNN image pairs)");
}

}  // namespace

std::unique_ptr<Capture> Capture::Open(const std::string& path, const CaptureOptions& options) {
  std::string error;
  if (!options.Check(&error)) throw Error(error);
  std::error_code ec;
  if (!fs::exists(fs::path(path), ec)) throw Error(path + ": no such file or folder");
  try {
    std::unique_ptr<Capture> capture = OpenLayout(fs::path(path), options);
    capture->FindMasks(options);
    return capture;
  } catch (const fs::filesystem_error& e) {
    throw Error(path + ": " + e.what());
  }
}

}  // namespace aerograsp
