// ROS 2 bags as captures: the SQLite3 storage (topics + messages tables) and a bounds-checked CDR
// reader for sensor_msgs Image / CompressedImage / CameraInfo; the rest is io/ros_bag.h's.
#include "io/ros2_bag.h"

#include <sqlite3.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>

#include "io/error.h"

namespace aerograsp {
namespace {

namespace fs = std::filesystem;

constexpr const char* kImageType = "sensor_msgs/msg/Image";
constexpr const char* kCompressedType = "sensor_msgs/msg/CompressedImage";
constexpr const char* kCameraInfoType = "sensor_msgs/msg/CameraInfo";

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

// std_msgs/Header: the stamp in ns; `frame_id` (when not null) receives header.frame_id.
int64_t ReadHeader(CdrReader* r, std::string* frame_id = nullptr) {
  const int32_t sec = r->I32("header.stamp.sec");
  const uint32_t nanosec = r->U32("header.stamp.nanosec");
  std::string id = r->String("header.frame_id");
  if (frame_id) *frame_id = std::move(id);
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
  info.binning_x = r->U32("binning_x");
  info.binning_y = r->U32("binning_y");
  info.roi_x_offset = r->U32("roi.x_offset");
  info.roi_y_offset = r->U32("roi.y_offset");
  info.roi_height = r->U32("roi.height");
  info.roi_width = r->U32("roi.width");
  r->U8("roi.do_rectify");
  return info;
}

// Decodes an Image or CompressedImage message to CV_8UC1 / BGR CV_8UC3; `frame_id` (when not
// null) receives header.frame_id.
cv::Mat ParseImage(const uint8_t* data, size_t size, RosMessageKind kind, const std::string& what,
                   std::string* frame_id) {
  CdrReader r(data, size, what);
  ReadHeader(&r, frame_id);
  if (kind == RosMessageKind::kCompressedImage) {
    const std::string format = r.String("format");
    const auto [bytes, n] = r.Bytes("data");
    return DecodeRosCompressedImage(format, bytes, n, what);
  }
  const uint32_t height = r.U32("height"), width = r.U32("width");
  const std::string encoding = r.String("encoding");
  r.U8("is_bigendian");
  const uint32_t step = r.U32("step");
  const auto [bytes, n] = r.Bytes("data");
  return DecodeRosImage(width, height, encoding, step, bytes, n, what);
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

RosMessageKind KindOf(const std::string& type) {
  if (type == kImageType) return RosMessageKind::kImage;
  if (type == kCompressedType) return RosMessageKind::kCompressedImage;
  if (type == kCameraInfoType) return RosMessageKind::kCameraInfo;
  return RosMessageKind::kOther;
}

bool EndsWith(const std::string& s, const std::string& end) {
  return s.size() >= end.size() && s.compare(s.size() - end.size(), end.size(), end) == 0;
}

// The .db3 files of a bag, seen as one BagStorage.
class Ros2Storage : public BagStorage {
 public:
  explicit Ros2Storage(const std::vector<fs::path>& db3) {
    for (const fs::path& f : db3) {
      files_.push_back(std::make_unique<BagFile>(f.string()));
      for (const BagFile::Topic& t : files_.back()->Topics()) {
        Entry& e = entries_[t.name];
        if (!e.type.empty() && e.type != t.type) {
          throw Error(f.string() + ": topic " + t.name + " has type " + t.type + " here and " +
                      e.type + " in an earlier file");
        }
        if (t.serialization != "cdr") e.not_cdr = {f.string(), t.serialization};
        e.type = t.type;
        e.ids.emplace_back(files_.size() - 1, t.id);
        topics_[t.name] = {t.type, KindOf(t.type)};
      }
    }
  }

  const std::map<std::string, Topic>& topics() const override { return topics_; }

  void CheckTopic(const std::string& topic) const override {
    const Entry& e = entries_.at(topic);
    if (!e.not_cdr.first.empty()) {
      throw Error(e.not_cdr.first + ": topic " + topic + " is serialised as '" + e.not_cdr.second +
                  "' (only cdr is supported)");
    }
  }

  std::vector<BagMessageRef> Stamps(const std::string& topic) override {
    std::vector<BagMessageRef> out;
    for (const auto& [file, id] : entries_.at(topic).ids) {
      // 4 (CDR header) + 8 (stamp) bytes suffice for the stamp.
      for (BagFile::Row& row : files_[file]->Messages(id, 12)) {
        BagMessageRef m{file, row.id, 0, out.size()};
        CdrReader r(row.data.data(), row.data.size(), MessageWhat(topic, m));
        const int32_t sec = r.I32("header.stamp.sec");
        const uint32_t nanosec = r.U32("header.stamp.nanosec");
        m.stamp = static_cast<int64_t>(sec) * 1000000000LL + nanosec;
        if (m.stamp == 0) m.stamp = row.timestamp;
        out.push_back(m);
      }
    }
    return out;
  }

  cv::Mat ReadImage(const std::string& topic, const BagMessageRef& m,
                    std::string* frame_id) const override {
    const std::vector<uint8_t> data = files_.at(m.file)->Data(m.id);
    return ParseImage(data.data(), data.size(), topics_.at(topic).kind, MessageWhat(topic, m),
                      frame_id);
  }

  bool FirstCameraInfo(const std::string& topic, RosCameraInfo* info) override {
    for (const auto& [file, id] : entries_.at(topic).ids) {
      const std::vector<BagFile::Row> rows = files_[file]->Messages(id, 0);
      if (rows.empty()) continue;
      const BagMessageRef m{file, rows.front().id, 0, 0};
      CdrReader r(rows.front().data.data(), rows.front().data.size(), MessageWhat(topic, m));
      *info = ParseCameraInfo(&r);
      return true;
    }
    return false;
  }

  std::string MessageWhat(const std::string& topic, const BagMessageRef& m) const override {
    return files_.at(m.file)->path() + ": topic " + topic + " message " + std::to_string(m.index) +
           " (id " + std::to_string(m.id) + ")";
  }

 private:
  struct Entry {
    std::string type;
    std::vector<std::pair<size_t, int64_t>> ids;  // (file, topic id in it)
    std::pair<std::string, std::string> not_cdr;  // (file, format) when not CDR somewhere.
  };
  std::vector<std::unique_ptr<BagFile>> files_;
  std::map<std::string, Entry> entries_;
  std::map<std::string, Topic> topics_;
};

}  // namespace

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
  return OpenBagCapture(std::make_unique<Ros2Storage>(db3), bag, root.string(), "ros2-bag",
                        options);
}

}  // namespace aerograsp
