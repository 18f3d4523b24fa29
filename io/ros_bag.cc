// ROS bags of either format as captures: topic choice, stamp pairing, calibration, image decoding
// and the CameraInfo <-> StereoCalibration conversion. See io/ros_bag.h.
#include "io/ros_bag.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <set>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "io/error.h"

namespace aerograsp {
namespace {

namespace fs = std::filesystem;

std::string SizeText(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

bool EndsWith(const std::string& s, const std::string& end) {
  return s.size() >= end.size() && s.compare(s.size() - end.size(), end.size(), end) == 0;
}

bool IsImageKind(RosMessageKind k) {
  return k == RosMessageKind::kImage || k == RosMessageKind::kCompressedImage;
}

std::string TopicList(const std::map<std::string, BagStorage::Topic>& topics, bool images_only) {
  std::string s;
  for (const auto& [name, t] : topics) {
    if (images_only && !IsImageKind(t.kind)) continue;
    s += (s.empty() ? "" : ", ") + name + " (" + t.type + ")";
  }
  return s.empty() ? "none" : s;
}

// The image topic's camera_info topic: without "/compressed" and its last name.
std::string CameraInfoTopic(const std::string& image_topic) {
  std::string t = image_topic;
  if (t.size() > std::strlen("/compressed") && EndsWith(t, "/compressed"))
    t.resize(t.size() - std::strlen("/compressed"));
  const size_t slash = t.rfind('/');
  return (slash == std::string::npos ? "" : t.substr(0, slash)) + "/camera_info";
}

// Throws Error naming the message unless `image` has the size `camera` describes.
void CheckImageSize(const BagStorage& storage, const StereoCalibration& calibration,
                    const cv::Mat& image, const CameraIntrinsics& camera, const BagMessageRef& m,
                    const std::string& topic) {
  if (image.cols != camera.width || image.rows != camera.height) {
    throw Error(storage.MessageWhat(topic, m) + ": image is " + SizeText(image.cols, image.rows) +
                " but the calibration (" + calibration.source + ") describes " +
                SizeText(camera.width, camera.height));
  }
}

class BagCapture : public Capture {
 public:
  BagCapture(std::unique_ptr<BagStorage> storage, std::string left_topic, std::string right_topic,
             std::vector<BagMessageRef> left, std::vector<BagMessageRef> right)
      : storage_(std::move(storage)),
        left_topic_(std::move(left_topic)),
        right_topic_(std::move(right_topic)),
        left_(std::move(left)),
        right_(std::move(right)) {}

  void Set(const std::string& path, const std::string& layout,
           const std::string& calibration_format, StereoCalibration calibration,
           std::vector<std::string> warnings, std::string frame_id) {
    path_ = path;
    layout_ = layout;
    calibration_format_ = calibration_format;
    format_ = layout_ + (calibration_format == "camera-info" ? "" : "+" + calibration_format);
    calibration_ = std::move(calibration);
    for (const BagMessageRef& m : left_) {
      frame_names_.push_back(std::to_string(m.stamp) + ".png");
      frame_stamps_ns_.push_back(m.stamp);
    }
    warnings_ = std::move(warnings);
    camera_frame_id_ = std::move(frame_id);
  }

  std::string LeftImageName(size_t i) const override { return "left/" + frame_names_.at(i); }
  std::string RightImageName(size_t i) const override { return "right/" + frame_names_.at(i); }

  StereoFrame ReadImages(size_t i) const override {
    if (i >= size()) throw Error(path_ + ": frame " + std::to_string(i) + " out of range");
    StereoFrame frame;
    frame.name = frame_names_[i];
    frame.left = storage_->ReadImage(left_topic_, left_[i], nullptr);
    frame.right = storage_->ReadImage(right_topic_, right_[i], nullptr);
    CheckImageSize(*storage_, calibration_, frame.left, calibration_.left, left_[i], left_topic_);
    CheckImageSize(*storage_, calibration_, frame.right, calibration_.right, right_[i],
                   right_topic_);
    return frame;
  }

 private:
  std::unique_ptr<BagStorage> storage_;
  std::string left_topic_, right_topic_;
  std::vector<BagMessageRef> left_, right_;  // Paired: left_[i] with right_[i].
};

}  // namespace

cv::Mat DecodeRosCompressedImage(const std::string& format, const uint8_t* data, size_t n,
                                 const std::string& what) {
  if (n == 0) throw Error(what + ": empty compressed image (format '" + format + "')");
  if (n > 0x7FFFFFFFu) throw Error(what + ": compressed image over 2 GB");
  cv::Mat image;
  try {
    image = cv::imdecode(cv::Mat(1, static_cast<int>(n), CV_8UC1, const_cast<uint8_t*>(data)),
                         cv::IMREAD_ANYCOLOR);
  } catch (const cv::Exception& e) {
    throw Error(what + ": cannot decode the compressed image (format '" + format + "': " + e.err +
                ")");
  }
  if (image.empty()) {
    throw Error(what + ": cannot decode the compressed image (format '" + format +
                "'; JPEG and PNG are supported)");
  }
  if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
    throw Error(what + ": compressed image decodes to an unsupported pixel type (format '" +
                format + "'; 8-bit grey or colour is supported)");
  }
  return image;
}

cv::Mat DecodeRosImage(uint32_t width, uint32_t height, const std::string& encoding, uint32_t step,
                       const uint8_t* data, size_t n, const std::string& what) {
  int channels = 0, code = -1;
  if (encoding == "mono8") {
    channels = 1;
  } else if (encoding == "bgr8") {
    channels = 3;
  } else if (encoding == "rgb8") {
    channels = 3;
    code = cv::COLOR_RGB2BGR;
  } else if (encoding == "bgra8") {
    channels = 4;
    code = cv::COLOR_BGRA2BGR;
  } else if (encoding == "rgba8") {
    channels = 4;
    code = cv::COLOR_RGBA2BGR;
  } else {
    throw Error(what + ": image encoding '" + encoding +
                "' is not supported (mono8, bgr8, rgb8, bgra8, rgba8)");
  }
  const std::string bad = what + ": malformed message: ";
  if (width == 0 || height == 0 || width > 1u << 16 || height > 1u << 16)
    throw Error(bad + "image size " + std::to_string(width) + "x" + std::to_string(height));
  if (step < static_cast<uint64_t>(width) * channels) {
    throw Error(bad + "step " + std::to_string(step) + " is less than width x " +
                std::to_string(channels));
  }
  if (static_cast<uint64_t>(step) * height > n) {
    throw Error(bad + "data holds " + std::to_string(n) + " bytes, step x height needs " +
                std::to_string(static_cast<uint64_t>(step) * height));
  }
  const cv::Mat view(static_cast<int>(height), static_cast<int>(width), CV_8UC(channels),
                     const_cast<uint8_t*>(data), step);
  cv::Mat image;
  if (code < 0) {
    image = view.clone();
  } else {
    cv::cvtColor(view, image, code);
  }
  return image;
}

StereoCalibration CalibrationFromCameraInfos(const RosCameraInfo& left, const RosCameraInfo& right,
                                             const std::string& source) {
  StereoCalibration c;
  c.source = source;
  cv::Matx33d rect_r[2];
  cv::Vec3d rect_t[2];
  const RosCameraInfo* infos[2] = {&left, &right};
  CameraIntrinsics* cams[2] = {&c.left, &c.right};
  for (int i = 0; i < 2; ++i) {
    const RosCameraInfo& in = *infos[i];
    const std::string what = source + ": " + (i == 0 ? "left" : "right") + " CameraInfo";
    if (in.binning_x > 1 || in.binning_y > 1) {
      throw Error(what + ": binning " + std::to_string(in.binning_x) + "x" +
                  std::to_string(in.binning_y) +
                  " is not supported (the images must be full resolution)");
    }
    if (in.roi_x_offset != 0 || in.roi_y_offset != 0 ||
        (in.roi_width != 0 && (in.roi_width != static_cast<uint32_t>(in.width) ||
                               in.roi_height != static_cast<uint32_t>(in.height)))) {
      throw Error(what + ": a region of interest is set; only full images are supported");
    }
    CameraIntrinsics& cam = *cams[i];
    cam.width = in.width;
    cam.height = in.height;
    cam.fx = in.k[0];
    cam.fy = in.k[4];
    cam.cx = in.k[2];
    cam.cy = in.k[5];
    if (!(cam.fx > 0 && cam.fy > 0))
      throw Error(what + ": K has no focal length (the camera is not calibrated)");
    if (in.k[1] != 0 || in.k[3] != 0 || in.k[6] != 0 || in.k[7] != 0 || in.k[8] != 1)
      throw Error(what + ": K is not [fx 0 cx; 0 fy cy; 0 0 1]");
    if (in.d.empty()) {
      cam.distortion.clear();
    } else if (in.distortion_model == "plumb_bob" || in.distortion_model == "rational_polynomial") {
      const size_t expected = in.distortion_model == "plumb_bob" ? 5 : 8;
      if (in.d.size() != expected && !(in.distortion_model == "plumb_bob" && in.d.size() == 4)) {
        throw Error(what + ": D has " + std::to_string(in.d.size()) + " coefficients, " +
                    in.distortion_model + " has " + std::to_string(expected));
      }
      cam.distortion = in.d;
    } else {
      throw Error(what + ": distortion model '" + in.distortion_model +
                  "' is not supported (plumb_bob, rational_polynomial)");
    }
    rect_r[i] = cv::Matx33d(in.r.data());
    if (cv::norm(rect_r[i]) == 0) rect_r[i] = cv::Matx33d::eye();  // Unset: not rectified.
    const auto& p = in.p;
    if (!(p[0] > 0 && p[5] > 0)) throw Error(what + ": P has no focal length (fx', fy')");
    rect_t[i] = {(p[3] - p[2] * p[11]) / p[0], (p[7] - p[6] * p[11]) / p[5], p[11]};
  }
  c.right_from_left_R = rect_r[1].t() * rect_r[0];
  c.right_from_left_t = rect_r[1].t() * (rect_t[1] - rect_t[0]);
  // Re-orthonormalise (the matrices hold 9 rounded doubles).
  cv::SVD svd(cv::Mat(c.right_from_left_R), cv::SVD::FULL_UV);
  cv::Mat r = svd.u * svd.vt;
  if (cv::determinant(r) > 0) c.right_from_left_R = cv::Matx33d(r);
  c.Validate();
  return c;
}

void CameraInfosFromCalibration(const StereoCalibration& calibration, RosCameraInfo* left,
                                RosCameraInfo* right) {
  cv::Mat r1, r2, p1, p2, q;
  cv::stereoRectify(calibration.left.K(), calibration.left.DistortionMat(), calibration.right.K(),
                    calibration.right.DistortionMat(),
                    cv::Size(calibration.left.width, calibration.left.height),
                    calibration.right_from_left_R, calibration.right_from_left_t, r1, r2, p1, p2, q,
                    cv::CALIB_ZERO_DISPARITY, 0.0);
  const CameraIntrinsics* cams[2] = {&calibration.left, &calibration.right};
  RosCameraInfo* outs[2] = {left, right};
  const cv::Mat* rs[2] = {&r1, &r2};
  const cv::Mat* ps[2] = {&p1, &p2};
  for (int i = 0; i < 2; ++i) {
    const CameraIntrinsics& cam = *cams[i];
    RosCameraInfo& out = *outs[i];
    out = RosCameraInfo();
    out.width = cam.width;
    out.height = cam.height;
    out.d = cam.distortion;
    if (out.d.size() <= 5) {
      out.distortion_model = "plumb_bob";
      out.d.resize(5, 0.0);
    } else if (out.d.size() == 8) {
      out.distortion_model = "rational_polynomial";
    } else {
      throw Error(calibration.source + ": " + std::to_string(out.d.size()) +
                  " distortion coefficients have no CameraInfo model (plumb_bob 5, "
                  "rational_polynomial 8)");
    }
    const cv::Matx33d k = cam.K();
    for (int j = 0; j < 9; ++j) out.k[j] = k.val[j];
    for (int j = 0; j < 9; ++j) out.r[j] = rs[i]->at<double>(j / 3, j % 3);
    for (int j = 0; j < 12; ++j) out.p[j] = ps[i]->at<double>(j / 4, j % 4);
  }
}

std::unique_ptr<Capture> OpenBagCapture(std::unique_ptr<BagStorage> storage, const std::string& bag,
                                        const std::string& root, const std::string& layout,
                                        const CaptureOptions& options) {
  const std::map<std::string, BagStorage::Topic>& topics = storage->topics();

  // Topic choice.
  auto is_image = [&](const std::string& name) {
    auto it = topics.find(name);
    return it != topics.end() && IsImageKind(it->second.kind);
  };
  std::string left_topic, right_topic;
  if (!options.left_topic.empty() || !options.right_topic.empty()) {
    if (options.left_topic.empty() || options.right_topic.empty())
      throw Error("capture.left_topic and capture.right_topic must be given together");
    for (const std::string& t : {options.left_topic, options.right_topic}) {
      auto it = topics.find(t);
      if (it == topics.end()) {
        throw Error(bag + ": topic " + t +
                    " is not in the bag; image topics present: " + TopicList(topics, true));
      }
      if (!IsImageKind(it->second.kind)) {
        throw Error(bag + ": topic " + t + " has type " + it->second.type +
                    ", not a sensor_msgs Image or CompressedImage");
      }
    }
    left_topic = options.left_topic;
    right_topic = options.right_topic;
  } else {
    std::vector<std::pair<std::string, std::string>> bases = {
        {"/zed/zed_node/left/image_rect_color", "/zed/zed_node/right/image_rect_color"},
        {"/zed2/zed_node/left/image_rect_color", "/zed2/zed_node/right/image_rect_color"},
        {"/camera/infra1/image_rect_raw", "/camera/infra2/image_rect_raw"},
        {"/cam0/image_raw", "/cam1/image_raw"}};
    std::set<std::string> prefixes;  // of <prefix>/left/image_raw[/compressed]
    for (const auto& [name, t] : topics) {
      std::string base = name;
      if (EndsWith(base, "/compressed")) base.resize(base.size() - std::strlen("/compressed"));
      if (EndsWith(base, "/left/image_raw"))
        prefixes.insert(base.substr(0, base.size() - std::strlen("/left/image_raw")));
    }
    for (const std::string& prefix : prefixes)
      bases.emplace_back(prefix + "/left/image_raw", prefix + "/right/image_raw");
    std::string tried;
    for (const auto& [l, r] : bases) {
      for (const std::string suffix : {"", "/compressed"}) {
        tried += (tried.empty() ? "" : ", ") + l + suffix + " + " + r + suffix;
        if (left_topic.empty() && is_image(l + suffix) && is_image(r + suffix)) {
          left_topic = l + suffix;
          right_topic = r + suffix;
        }
      }
    }
    if (left_topic.empty()) {
      throw Error(bag + ": no stereo image topics found (tried " + tried +
                  "); image topics present: " + TopicList(topics, true) +
                  "; choose them with --capture.left_topic and --capture.right_topic");
    }
  }
  storage->CheckTopic(left_topic);
  storage->CheckTopic(right_topic);

  auto stamps = [&](const std::string& topic) {
    std::vector<BagMessageRef> out = storage->Stamps(topic);
    std::stable_sort(out.begin(), out.end(), [](const BagMessageRef& a, const BagMessageRef& b) {
      return a.stamp < b.stamp;
    });
    if (out.empty()) throw Error(bag + ": topic " + topic + " has no messages");
    return out;
  };
  const std::vector<BagMessageRef> left_all = stamps(left_topic);
  const std::vector<BagMessageRef> right_all = stamps(right_topic);

  // Pairing: both lists sorted by stamp; a left and a right within the tolerance pair up.
  const int64_t tolerance = static_cast<int64_t>(std::llround(options.stamp_tolerance_ms * 1e6));
  std::vector<BagMessageRef> left, right;
  size_t left_unpaired = 0, right_unpaired = 0;
  for (size_t i = 0, j = 0; i < left_all.size() || j < right_all.size();) {
    if (i == left_all.size()) {
      ++right_unpaired, ++j;
    } else if (j == right_all.size()) {
      ++left_unpaired, ++i;
    } else {
      const int64_t a = left_all[i].stamp, b = right_all[j].stamp;
      const bool duplicate = !left.empty() && a == left.back().stamp;
      if (duplicate) {
        ++left_unpaired, ++i;
      } else if (a < b && b - a > tolerance) {
        ++left_unpaired, ++i;
      } else if (b < a && a - b > tolerance) {
        ++right_unpaired, ++j;
      } else {
        left.push_back(left_all[i++]);
        right.push_back(right_all[j++]);
      }
    }
  }
  std::vector<std::string> warnings;
  if (left_unpaired + right_unpaired > 0) {
    warnings.push_back(
        bag + ": " + std::to_string(left_unpaired) + " " + left_topic + " and " +
        std::to_string(right_unpaired) + " " + right_topic + " messages have no partner within " +
        std::to_string(options.stamp_tolerance_ms) + " ms (capture.stamp_tolerance_ms); ignored");
  }
  if (left.empty()) {
    throw Error(bag + ": no stereo pairs: no " + left_topic + " and " + right_topic +
                " header stamps within " + std::to_string(options.stamp_tolerance_ms) +
                " ms (capture.stamp_tolerance_ms)");
  }

  // The first pair, decoded: its size picks a ZED .conf's section and is checked below.
  std::string frame_id;
  const cv::Mat first_left = storage->ReadImage(left_topic, left.front(), &frame_id);
  const cv::Mat first_right = storage->ReadImage(right_topic, right.front(), nullptr);

  // Calibration.
  StereoCalibration calibration;
  std::string calibration_format;
  if (!options.calibration.empty()) {
    fs::path file = fs::path(options.calibration);
    if (file.is_relative() && fs::is_regular_file(fs::path(root) / file))
      file = fs::path(root) / file;
    if (!fs::is_regular_file(file))
      throw Error("capture.calibration: " + options.calibration + ": no such file");
    const std::string name = file.filename().string();
    if (file.extension() == ".conf") {
      calibration = ReadZedConf(file.string(), first_left.cols, first_left.rows);
      calibration_format = "zed-conf";
    } else if (name.find("camchain") != std::string::npos) {
      calibration = ReadKalibrCamchain(file.string(), &warnings);
      calibration_format = "kalibr-camchain";
    } else {
      calibration = ReadCalibrationYaml(file.string());
      calibration_format = "calibration.yaml";
    }
  } else {
    const std::string info_topics[2] = {CameraInfoTopic(left_topic), CameraInfoTopic(right_topic)};
    RosCameraInfo infos[2];
    std::string missing;
    for (int k = 0; k < 2; ++k) {
      auto it = topics.find(info_topics[k]);
      if (it == topics.end() || it->second.kind != RosMessageKind::kCameraInfo) {
        missing += (missing.empty() ? "" : "; ") + info_topics[k] +
                   (it == topics.end() ? " is absent" : " has type " + it->second.type);
        continue;
      }
      storage->CheckTopic(info_topics[k]);
      if (!storage->FirstCameraInfo(info_topics[k], &infos[k]))
        missing += (missing.empty() ? "" : "; ") + info_topics[k] + " has no messages";
    }
    if (!missing.empty()) {
      throw Error(bag + ": no calibration: " + missing + " (the CameraInfo topics of " +
                  left_topic + " and " + right_topic +
                  "); give a calibration file with --capture.calibration FILE");
    }
    calibration = CalibrationFromCameraInfos(
        infos[0], infos[1], bag + " (" + info_topics[0] + " + " + info_topics[1] + ")");
    calibration_format = "camera-info";
  }
  CheckImageSize(*storage, calibration, first_left, calibration.left, left.front(), left_topic);
  CheckImageSize(*storage, calibration, first_right, calibration.right, right.front(), right_topic);
  AddCalibrationWarnings(calibration, calibration_format, &warnings);

  auto capture = std::make_unique<BagCapture>(std::move(storage), left_topic, right_topic,
                                              std::move(left), std::move(right));
  capture->Set(root, layout, calibration_format, std::move(calibration), std::move(warnings),
               frame_id);
  return capture;
}

}  // namespace aerograsp
