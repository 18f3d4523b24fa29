// ROS 2 bags as captures: the SQLite3 storage (topics + messages tables), a bounds-checked CDR
// reader for sensor_msgs Image / CompressedImage / CameraInfo, topic choice, stamp pairing and
// the CameraInfo <-> StereoCalibration conversion. See io/ros2_bag.h.
#include "io/ros2_bag.h"

#include <sqlite3.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "io/error.h"

namespace aerograsp {
namespace {

namespace fs = std::filesystem;

constexpr const char* kImageType = "sensor_msgs/msg/Image";
constexpr const char* kCompressedType = "sensor_msgs/msg/CompressedImage";
constexpr const char* kCameraInfoType = "sensor_msgs/msg/CameraInfo";

std::string SizeText(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

// ---------------------------------------------------------------------------------------------
// CDR (XCDR1 as rosbag2 stores it): a 4-byte encapsulation header (0x00 0x01 = little-endian,
// 0x00 0x00 = big-endian, then 2 option bytes), then the payload; primitives are aligned to their
// size relative to the payload start; strings are a uint32 length (including the NUL) and the
// bytes; sequences a uint32 count and the elements.

class CdrReader {
 public:
  CdrReader(const uint8_t* data, size_t size, std::string what)
      : data_(data), size_(size), what_(std::move(what)) {
    if (size_ < 4) Fail("shorter than the 4-byte CDR header (" + std::to_string(size_) + " bytes)");
    if (data_[0] != 0 || (data_[1] != 0 && data_[1] != 1)) {
      Fail("unknown CDR encapsulation " + std::to_string(data_[0]) + "," +
           std::to_string(data_[1]) + " (expected plain CDR, 0,1 or 0,0)");
    }
    little_ = data_[1] == 1;
    pos_ = 4;
  }

  uint8_t U8(const char* field) {
    Need(1, field);
    return data_[pos_++];
  }
  uint32_t U32(const char* field) {
    uint32_t v;
    Primitive(&v, field);
    return v;
  }
  int32_t I32(const char* field) {
    int32_t v;
    Primitive(&v, field);
    return v;
  }
  double F64(const char* field) {
    double v;
    Primitive(&v, field);
    return v;
  }
  std::string String(const char* field) {
    const uint32_t n = U32(field);
    if (n == 0) return "";  // Some writers store an empty string as length 0.
    Need(n, field);
    std::string s(reinterpret_cast<const char*>(data_ + pos_), n - 1);
    if (data_[pos_ + n - 1] != 0) Fail(std::string("string '") + field + "' lacks its NUL");
    pos_ += n;
    return s;
  }
  // A sequence<uint8>: pointer into the message and its length.
  std::pair<const uint8_t*, size_t> Bytes(const char* field) {
    const uint32_t n = U32(field);
    Need(n, field);
    const uint8_t* p = data_ + pos_;
    pos_ += n;
    return {p, n};
  }
  std::vector<double> F64Sequence(const char* field) {
    const uint32_t n = U32(field);
    if (n > (size_ - pos_) / 8 + 1) Fail(std::string("sequence '") + field + "' count too large");
    std::vector<double> v(n);
    for (double& x : v) x = F64(field);
    return v;
  }
  template <size_t N>
  void F64Array(std::array<double, N>* out, const char* field) {
    for (double& x : *out) x = F64(field);
  }

  [[noreturn]] void Fail(const std::string& what) const {
    throw Error(what_ + ": malformed message: " + what);
  }

 private:
  void Need(size_t n, const char* field) const {
    if (n > size_ - pos_) {
      Fail(std::string("truncated: field '") + field + "' needs " + std::to_string(n) +
           " bytes at offset " + std::to_string(pos_) + ", the message has " +
           std::to_string(size_) + " bytes");
    }
  }
  template <typename T>
  void Primitive(T* v, const char* field) {
    const size_t rel = pos_ - 4;
    pos_ = 4 + (rel + sizeof(T) - 1) / sizeof(T) * sizeof(T);
    if (pos_ > size_) pos_ = size_;
    Need(sizeof(T), field);
    uint8_t b[sizeof(T)];
    std::memcpy(b, data_ + pos_, sizeof(T));
    const uint16_t one = 1;
    const bool host_little = *reinterpret_cast<const uint8_t*>(&one) == 1;
    if (host_little != little_) std::reverse(b, b + sizeof(T));
    std::memcpy(v, b, sizeof(T));
    pos_ += sizeof(T);
  }

  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
  bool little_ = true;
  std::string what_;
};

// std_msgs/Header: the stamp in ns (frame_id is skipped).
int64_t ReadHeader(CdrReader* r) {
  const int32_t sec = r->I32("header.stamp.sec");
  const uint32_t nanosec = r->U32("header.stamp.nanosec");
  r->String("header.frame_id");
  return static_cast<int64_t>(sec) * 1000000000LL + nanosec;
}

RosCameraInfo ParseCameraInfo(CdrReader* r) {
  RosCameraInfo info;
  ReadHeader(r);
  info.height = static_cast<int>(r->U32("height"));
  info.width = static_cast<int>(r->U32("width"));
  info.distortion_model = r->String("distortion_model");
  info.d = r->F64Sequence("d");
  r->F64Array(&info.k, "k");
  r->F64Array(&info.r, "r");
  r->F64Array(&info.p, "p");
  const uint32_t bx = r->U32("binning_x"), by = r->U32("binning_y");
  const uint32_t rx = r->U32("roi.x_offset"), ry = r->U32("roi.y_offset");
  const uint32_t rh = r->U32("roi.height"), rw = r->U32("roi.width");
  r->U8("roi.do_rectify");
  if (bx > 1 || by > 1)
    r->Fail("binning " + std::to_string(bx) + "x" + std::to_string(by) +
            " is not supported (the images must be full resolution)");
  if (rx != 0 || ry != 0 ||
      (rw != 0 &&
       (rw != static_cast<uint32_t>(info.width) || rh != static_cast<uint32_t>(info.height)))) {
    r->Fail("a region of interest is set; only full images are supported");
  }
  return info;
}

// Decodes an Image or CompressedImage message to CV_8UC1 / BGR CV_8UC3; `stamp` receives the
// header stamp.
cv::Mat ParseImage(const uint8_t* data, size_t size, const std::string& type,
                   const std::string& what, int64_t* stamp) {
  CdrReader r(data, size, what);
  *stamp = ReadHeader(&r);
  if (type == kCompressedType) {
    const std::string format = r.String("format");
    const auto [bytes, n] = r.Bytes("data");
    if (n == 0) r.Fail("empty compressed image (format '" + format + "')");
    if (n > 0x7FFFFFFFu) r.Fail("compressed image over 2 GB");
    cv::Mat image;
    try {
      image = cv::imdecode(cv::Mat(1, static_cast<int>(n), CV_8UC1, const_cast<uint8_t*>(bytes)),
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
  const uint32_t height = r.U32("height"), width = r.U32("width");
  const std::string encoding = r.String("encoding");
  r.U8("is_bigendian");
  const uint32_t step = r.U32("step");
  const auto [bytes, n] = r.Bytes("data");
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
  if (width == 0 || height == 0 || width > 1u << 16 || height > 1u << 16)
    r.Fail("image size " + std::to_string(width) + "x" + std::to_string(height));
  if (step < static_cast<uint64_t>(width) * channels)
    r.Fail("step " + std::to_string(step) + " is less than width x " + std::to_string(channels));
  if (static_cast<uint64_t>(step) * height > n) {
    r.Fail("data holds " + std::to_string(n) + " bytes, step x height needs " +
           std::to_string(static_cast<uint64_t>(step) * height));
  }
  const cv::Mat view(static_cast<int>(height), static_cast<int>(width), CV_8UC(channels),
                     const_cast<uint8_t*>(bytes), step);
  cv::Mat image;
  if (code < 0) {
    image = view.clone();
  } else {
    cv::cvtColor(view, image, code);
  }
  return image;
}

// ---------------------------------------------------------------------------------------------
// SQLite3 storage.

class BagFile {
 public:
  explicit BagFile(std::string path) : path_(std::move(path)) {
    sqlite3* db = nullptr;
    const int rc = sqlite3_open_v2(path_.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
    if (rc != SQLITE_OK) {
      const std::string message = db ? sqlite3_errmsg(db) : "out of memory";
      sqlite3_close(db);
      throw Error(path_ + ": cannot open the bag file (SQLite: " + message + ")");
    }
    db_ = db;
  }
  ~BagFile() { sqlite3_close(db_); }
  BagFile(const BagFile&) = delete;
  BagFile& operator=(const BagFile&) = delete;

  const std::string& path() const { return path_; }

  struct Topic {
    int64_t id;
    std::string name, type, serialization;
  };
  std::vector<Topic> Topics() {
    std::vector<Topic> out;
    Statement s(this, "SELECT id, name, type, serialization_format FROM topics ORDER BY id");
    while (s.Step()) out.push_back({s.Int(0), s.Text(1), s.Text(2), s.Text(3)});
    return out;
  }

  struct Row {
    int64_t id, timestamp;
    std::vector<uint8_t> data;
  };
  // Messages of a topic in receive order, with the first `prefix_bytes` of their data
  // (0 = all of it).
  std::vector<Row> Messages(int64_t topic_id, int prefix_bytes) {
    std::vector<Row> out;
    const std::string data =
        prefix_bytes > 0 ? "substr(data, 1, " + std::to_string(prefix_bytes) + ")" : "data";
    Statement s(this, "SELECT id, timestamp, " + data +
                          " FROM messages WHERE topic_id = ? ORDER BY timestamp, id");
    s.Bind(1, topic_id);
    while (s.Step()) out.push_back({s.Int(0), s.Int(1), s.Blob(2)});
    return out;
  }
  // One message's data by row id. Thread-safe.
  std::vector<uint8_t> Data(int64_t id) {
    std::lock_guard<std::mutex> lock(mutex_);
    Statement s(this, "SELECT data FROM messages WHERE id = ?");
    s.Bind(1, id);
    if (!s.Step()) Fail("message id " + std::to_string(id) + " vanished");
    return s.Blob(0);
  }

  [[noreturn]] void Fail(const std::string& what) const {
    throw Error(path_ + ": " + what + " (SQLite: " + (db_ ? sqlite3_errmsg(db_) : "out of memory") +
                "; is it a complete rosbag2 .db3 file?)");
  }

 private:
  class Statement {
   public:
    Statement(BagFile* file, const std::string& sql) : file_(file) {
      if (sqlite3_prepare_v2(file->db_, sql.c_str(), -1, &stmt_, nullptr) != SQLITE_OK)
        file->Fail("cannot query the bag");
    }
    ~Statement() { sqlite3_finalize(stmt_); }
    void Bind(int i, int64_t v) { sqlite3_bind_int64(stmt_, i, v); }
    bool Step() {
      const int rc = sqlite3_step(stmt_);
      if (rc == SQLITE_ROW) return true;
      if (rc == SQLITE_DONE) return false;
      file_->Fail("cannot read the bag");
    }
    int64_t Int(int c) { return sqlite3_column_int64(stmt_, c); }
    std::string Text(int c) {
      const unsigned char* t = sqlite3_column_text(stmt_, c);
      return t ? reinterpret_cast<const char*>(t) : "";
    }
    std::vector<uint8_t> Blob(int c) {
      const auto* p = static_cast<const uint8_t*>(sqlite3_column_blob(stmt_, c));
      const int n = sqlite3_column_bytes(stmt_, c);
      return p ? std::vector<uint8_t>(p, p + n) : std::vector<uint8_t>();
    }

   private:
    BagFile* file_;
    sqlite3_stmt* stmt_ = nullptr;
  };

  std::string path_;
  sqlite3* db_ = nullptr;
  std::mutex mutex_;
};

// A message of one topic: where it is and its stamps.
struct MessageRef {
  size_t file;
  int64_t id;
  int64_t stamp;  // Header stamp (receive time when the header stamp is 0), ns.
  size_t index;   // Position in the topic, for messages.
};

// A topic's name, type and messages (over all files of the bag).
struct TopicInfo {
  std::string name, type;
  std::vector<std::pair<size_t, int64_t>> ids;  // (file, topic id in it)
  std::string not_cdr;  // "<file>: '<format>'" when a file serialises it otherwise.
};

// Refuses a topic that is not serialised as CDR (checked for the topics used only).
void RequireCdr(const TopicInfo& t) {
  if (!t.not_cdr.empty()) {
    throw Error(t.not_cdr.substr(0, t.not_cdr.find(": '")) + ": topic " + t.name +
                " is serialised as " + t.not_cdr.substr(t.not_cdr.find(": '") + 2) +
                " (only cdr is supported)");
  }
}

std::string MessageWhat(const BagFile& file, const std::string& topic, const MessageRef& m) {
  return file.path() + ": topic " + topic + " message " + std::to_string(m.index) + " (id " +
         std::to_string(m.id) + ")";
}

// Decodes one image message of `topic`.
cv::Mat DecodeImage(BagFile& file, const MessageRef& m, const std::string& topic,
                    const std::string& type) {
  const std::vector<uint8_t> data = file.Data(m.id);
  int64_t stamp = 0;
  return ParseImage(data.data(), data.size(), type, MessageWhat(file, topic, m), &stamp);
}

class Ros2BagCapture : public Capture {
 public:
  Ros2BagCapture(std::vector<std::unique_ptr<BagFile>> files, std::string left_topic,
                 std::string right_topic, std::string left_type, std::string right_type,
                 std::vector<MessageRef> left, std::vector<MessageRef> right)
      : files_(std::move(files)),
        left_topic_(std::move(left_topic)),
        right_topic_(std::move(right_topic)),
        left_type_(std::move(left_type)),
        right_type_(std::move(right_type)),
        left_(std::move(left)),
        right_(std::move(right)) {}

  void Set(const std::string& path, const std::string& calibration_format,
           StereoCalibration calibration, std::vector<std::string> names,
           std::vector<std::string> warnings) {
    path_ = path;
    layout_ = "ros2-bag";
    calibration_format_ = calibration_format;
    format_ = layout_ + (calibration_format == "camera-info" ? "" : "+" + calibration_format);
    calibration_ = std::move(calibration);
    frame_names_ = std::move(names);
    warnings_ = std::move(warnings);
  }

  std::string LeftImageName(size_t i) const override { return "left/" + frame_names_.at(i); }
  std::string RightImageName(size_t i) const override { return "right/" + frame_names_.at(i); }

  StereoFrame ReadImages(size_t i) const override {
    if (i >= size()) throw Error(path_ + ": frame " + std::to_string(i) + " out of range");
    StereoFrame frame;
    frame.name = frame_names_[i];
    frame.left = DecodeImage(*files_.at(left_[i].file), left_[i], left_topic_, left_type_);
    frame.right = DecodeImage(*files_.at(right_[i].file), right_[i], right_topic_, right_type_);
    CheckSize(frame.left, calibration_.left, left_[i], left_topic_);
    CheckSize(frame.right, calibration_.right, right_[i], right_topic_);
    return frame;
  }

 private:
  void CheckSize(const cv::Mat& image, const CameraIntrinsics& camera, const MessageRef& m,
                 const std::string& topic) const {
    if (image.cols != camera.width || image.rows != camera.height) {
      throw Error(MessageWhat(*files_.at(m.file), topic, m) + ": image is " +
                  SizeText(image.cols, image.rows) + " but the calibration (" +
                  calibration_.source + ") describes " + SizeText(camera.width, camera.height));
    }
  }

  std::vector<std::unique_ptr<BagFile>> files_;
  std::string left_topic_, right_topic_, left_type_, right_type_;
  std::vector<MessageRef> left_, right_;  // Paired: left_[i] with right_[i].
};

bool IsImageType(const std::string& type) { return type == kImageType || type == kCompressedType; }

std::string TopicList(const std::map<std::string, TopicInfo>& topics, bool images_only) {
  std::string s;
  for (const auto& [name, t] : topics) {
    if (images_only && !IsImageType(t.type)) continue;
    s += (s.empty() ? "" : ", ") + name + " (" + t.type + ")";
  }
  return s.empty() ? "none" : s;
}

// The image topic's camera_info topic: without "/compressed" and its last name.
std::string CameraInfoTopic(const std::string& image_topic) {
  std::string t = image_topic;
  const std::string compressed = "/compressed";
  if (t.size() > compressed.size() &&
      t.compare(t.size() - compressed.size(), compressed.size(), compressed) == 0)
    t.resize(t.size() - compressed.size());
  const size_t slash = t.rfind('/');
  return (slash == std::string::npos ? "" : t.substr(0, slash)) + "/camera_info";
}

bool EndsWith(const std::string& s, const std::string& end) {
  return s.size() >= end.size() && s.compare(s.size() - end.size(), end.size(), end) == 0;
}

}  // namespace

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

bool IsRos2Bag(const std::string& path) {
  const fs::path p(path);
  std::error_code ec;
  if (fs::is_regular_file(p, ec)) return p.extension() == ".db3";
  return fs::is_regular_file(p / "metadata.yaml", ec);
}

std::unique_ptr<Capture> OpenRos2Bag(const std::string& path, const CaptureOptions& options) {
  const fs::path p(path);
  const bool single_file = fs::is_regular_file(p);
  const fs::path root = single_file ? (p.has_parent_path() ? p.parent_path() : fs::path(".")) : p;
  std::vector<fs::path> db3;
  if (single_file) {
    db3.push_back(p);
  } else {
    std::vector<std::string> others;
    for (const auto& e : fs::directory_iterator(p)) {
      const std::string name = e.path().filename().string();
      if (e.path().extension() == ".db3") {
        db3.push_back(e.path());
      } else if (e.path().extension() == ".mcap" || EndsWith(name, ".db3.zstd")) {
        others.push_back(name);
      }
    }
    std::sort(db3.begin(), db3.end());
    if (db3.empty()) {
      throw Error(path + ": ROS 2 bag (metadata.yaml) without .db3 files" +
                  (others.empty() ? std::string()
                                  : " (" + others.front() +
                                        ": MCAP storage and compressed bags are not supported; "
                                        "convert with `ros2 bag convert` to sqlite3)"));
    }
  }
  const std::string bag = p.string();

  std::vector<std::unique_ptr<BagFile>> files;
  std::map<std::string, TopicInfo> topics;
  for (const fs::path& f : db3) {
    files.push_back(std::make_unique<BagFile>(f.string()));
    for (const BagFile::Topic& t : files.back()->Topics()) {
      TopicInfo& info = topics[t.name];
      if (!info.type.empty() && info.type != t.type) {
        throw Error(f.string() + ": topic " + t.name + " has type " + t.type + " here and " +
                    info.type + " in an earlier file");
      }
      if (t.serialization != "cdr") info.not_cdr = f.string() + ": '" + t.serialization + "'";
      info.name = t.name;
      info.type = t.type;
      info.ids.emplace_back(files.size() - 1, t.id);
    }
  }

  // Topic choice.
  auto is_image = [&](const std::string& name) {
    auto it = topics.find(name);
    return it != topics.end() && IsImageType(it->second.type);
  };
  std::string left_topic, right_topic;
  std::string tried;
  if (!options.left_topic.empty() || !options.right_topic.empty()) {
    if (options.left_topic.empty() || options.right_topic.empty())
      throw Error("capture.left_topic and capture.right_topic must be given together");
    for (const std::string& t : {options.left_topic, options.right_topic}) {
      auto it = topics.find(t);
      if (it == topics.end()) {
        throw Error(bag + ": topic " + t +
                    " is not in the bag; image topics present: " + TopicList(topics, true));
      }
      if (!IsImageType(it->second.type)) {
        throw Error(bag + ": topic " + t + " has type " + it->second.type + ", not " + kImageType +
                    " or " + kCompressedType);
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
  const TopicInfo& left_info = topics.at(left_topic);
  const TopicInfo& right_info = topics.at(right_topic);
  RequireCdr(left_info);
  RequireCdr(right_info);

  // Stamps of every image message (the header only).
  auto stamps = [&](const TopicInfo& t) {
    std::vector<MessageRef> out;
    for (const auto& [file, id] : t.ids) {
      // 4 (CDR header) + 8 (stamp) bytes suffice for the stamp; ParseImage stops after the
      // header's frame_id, which the prefix may cut, so only the stamp is read here.
      for (BagFile::Row& row : files[file]->Messages(id, 12)) {
        MessageRef m{file, row.id, 0, out.size()};
        CdrReader r(row.data.data(), row.data.size(), MessageWhat(*files[file], t.name, m));
        const int32_t sec = r.I32("header.stamp.sec");
        const uint32_t nanosec = r.U32("header.stamp.nanosec");
        m.stamp = static_cast<int64_t>(sec) * 1000000000LL + nanosec;
        if (m.stamp == 0) m.stamp = row.timestamp;
        out.push_back(m);
      }
    }
    std::stable_sort(out.begin(), out.end(),
                     [](const MessageRef& a, const MessageRef& b) { return a.stamp < b.stamp; });
    if (out.empty()) throw Error(bag + ": topic " + t.name + " has no messages");
    return out;
  };
  const std::vector<MessageRef> left_all = stamps(left_info);
  const std::vector<MessageRef> right_all = stamps(right_info);

  // Pairing: both lists sorted by stamp; a left and a right within the tolerance pair up.
  const int64_t tolerance = static_cast<int64_t>(std::llround(options.stamp_tolerance_ms * 1e6));
  std::vector<MessageRef> left, right;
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
  const cv::Mat first_left =
      DecodeImage(*files[left.front().file], left.front(), left_topic, left_info.type);
  const cv::Mat first_right =
      DecodeImage(*files[right.front().file], right.front(), right_topic, right_info.type);

  // Calibration.
  StereoCalibration calibration;
  std::string calibration_format;
  if (!options.calibration.empty()) {
    fs::path file = fs::path(options.calibration);
    if (file.is_relative() && fs::is_regular_file(root / file)) file = root / file;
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
      if (it == topics.end() || it->second.type != kCameraInfoType) {
        missing += (missing.empty() ? "" : "; ") + info_topics[k] +
                   (it == topics.end() ? " is absent" : " has type " + it->second.type);
        continue;
      }
      RequireCdr(it->second);
      bool found = false;
      for (const auto& [file, id] : it->second.ids) {
        const std::vector<BagFile::Row> rows = files[file]->Messages(id, 0);
        if (rows.empty()) continue;
        const MessageRef m{file, rows.front().id, 0, 0};
        CdrReader r(rows.front().data.data(), rows.front().data.size(),
                    MessageWhat(*files[file], info_topics[k], m));
        infos[k] = ParseCameraInfo(&r);
        found = true;
        break;
      }
      if (!found) missing += (missing.empty() ? "" : "; ") + info_topics[k] + " has no messages";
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
  auto check = [&](const cv::Mat& image, const CameraIntrinsics& camera, const MessageRef& m,
                   const std::string& topic) {
    if (image.cols != camera.width || image.rows != camera.height) {
      throw Error(MessageWhat(*files[m.file], topic, m) + ": image is " +
                  SizeText(image.cols, image.rows) + " but the calibration (" + calibration.source +
                  ") describes " + SizeText(camera.width, camera.height));
    }
  };
  check(first_left, calibration.left, left.front(), left_topic);
  check(first_right, calibration.right, right.front(), right_topic);
  AddCalibrationWarnings(calibration, calibration_format, &warnings);

  std::vector<std::string> names;
  for (const MessageRef& m : left) names.push_back(std::to_string(m.stamp) + ".png");
  auto capture = std::make_unique<Ros2BagCapture>(std::move(files), left_topic, right_topic,
                                                  left_info.type, right_info.type, left, right);
  capture->Set(root.string(), calibration_format, std::move(calibration), std::move(names),
               std::move(warnings));
  return capture;
}

}  // namespace aerograsp
