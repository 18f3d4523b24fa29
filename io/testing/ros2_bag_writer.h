// Test-only writer of ROS 2 bags (header-only; tests link SQLite::SQLite3): the rosbag2 SQLite3
// schema (topics, messages) plus metadata.yaml, and CDR serialisation of sensor_msgs Image,
// CompressedImage and CameraInfo, so that io tests can build bags from the bundled captures.
#pragma once

#include <sqlite3.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "io/ros2_bag.h"

namespace aerograsp {
namespace testing_util {

// CDR with the 4-byte encapsulation header (little-endian unless asked); alignment relative to
// the payload.
class CdrWriter {
 public:
  explicit CdrWriter(bool big_endian = false)
      : bytes_{0, static_cast<uint8_t>(big_endian ? 0 : 1), 0, 0}, big_endian_(big_endian) {}
  const std::vector<uint8_t>& bytes() const { return bytes_; }

  void U8(uint8_t v) { bytes_.push_back(v); }
  void U32(uint32_t v) { Put(v); }
  void I32(int32_t v) { Put(v); }
  void F64(double v) { Put(v); }
  void String(const std::string& s) {
    U32(static_cast<uint32_t>(s.size() + 1));
    bytes_.insert(bytes_.end(), s.begin(), s.end());
    bytes_.push_back(0);
  }
  void Bytes(const uint8_t* p, size_t n) {
    U32(static_cast<uint32_t>(n));
    bytes_.insert(bytes_.end(), p, p + n);
  }
  void Header(int64_t stamp_ns, const std::string& frame_id) {
    I32(static_cast<int32_t>(stamp_ns / 1000000000LL));
    U32(static_cast<uint32_t>(stamp_ns % 1000000000LL));
    String(frame_id);
  }

 private:
  template <typename T>
  void Put(T v) {
    while ((bytes_.size() - 4) % sizeof(T) != 0) bytes_.push_back(0);
    uint8_t b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));  // The test hosts are little-endian.
    if (big_endian_) std::reverse(b, b + sizeof(T));
    bytes_.insert(bytes_.end(), b, b + sizeof(T));
  }
  std::vector<uint8_t> bytes_;
  bool big_endian_ = false;
};

// sensor_msgs/msg/Image of a CV_8UC1 (mono8) or CV_8UC3 (bgr8) image.
inline std::vector<uint8_t> ImageMessage(int64_t stamp_ns, const cv::Mat& image,
                                         const std::string& encoding = "") {
  CdrWriter w;
  w.Header(stamp_ns, "camera");
  w.U32(static_cast<uint32_t>(image.rows));
  w.U32(static_cast<uint32_t>(image.cols));
  w.String(!encoding.empty() ? encoding : image.channels() == 1 ? "mono8" : "bgr8");
  w.U8(0);
  const size_t step = image.cols * image.elemSize();
  w.U32(static_cast<uint32_t>(step));
  const cv::Mat c = image.isContinuous() ? image : image.clone();
  w.Bytes(c.data, step * image.rows);
  return w.bytes();
}

// sensor_msgs/msg/CompressedImage holding `encoded` (the file's bytes) as they are.
inline std::vector<uint8_t> CompressedImageMessage(int64_t stamp_ns, const std::string& format,
                                                   const std::string& encoded,
                                                   bool big_endian = false) {
  CdrWriter w(big_endian);
  w.Header(stamp_ns, "camera");
  w.String(format);
  w.Bytes(reinterpret_cast<const uint8_t*>(encoded.data()), encoded.size());
  return w.bytes();
}

inline std::vector<uint8_t> CameraInfoMessage(int64_t stamp_ns, const RosCameraInfo& info,
                                              bool big_endian = false) {
  CdrWriter w(big_endian);
  w.Header(stamp_ns, "camera");
  w.U32(static_cast<uint32_t>(info.height));
  w.U32(static_cast<uint32_t>(info.width));
  w.String(info.distortion_model);
  w.U32(static_cast<uint32_t>(info.d.size()));
  for (double x : info.d) w.F64(x);
  for (double x : info.k) w.F64(x);
  for (double x : info.r) w.F64(x);
  for (double x : info.p) w.F64(x);
  w.U32(0);                              // binning_x
  w.U32(0);                              // binning_y
  for (int i = 0; i < 4; ++i) w.U32(0);  // roi x_offset y_offset height width
  w.U8(0);                               // roi.do_rectify
  return w.bytes();
}

// A bag folder `dir` with one file `<name>_0.db3` and metadata.yaml, as rosbag2 writes them.
class Ros2BagWriter {
 public:
  explicit Ros2BagWriter(const std::filesystem::path& dir, const std::string& name = "bag")
      : dir_(dir), db3_(name + "_0.db3") {
    std::filesystem::create_directories(dir_);
    if (sqlite3_open((dir_ / db3_).string().c_str(), &db_) != SQLITE_OK)
      throw std::runtime_error("cannot create " + (dir_ / db3_).string());
    Exec(
        "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);"
        "INSERT INTO schema VALUES (3, 'humble');"
        "CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, "
        "metadata TEXT NOT NULL);"
        "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, "
        "serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);"
        "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, "
        "timestamp INTEGER NOT NULL, data BLOB NOT NULL);"
        "CREATE INDEX timestamp_idx ON messages (timestamp ASC);"
        "BEGIN;");
  }
  ~Ros2BagWriter() { Close(); }

  // Registers a topic; returns its id.
  int AddTopic(const std::string& name, const std::string& type) {
    const int id = static_cast<int>(topics_.size()) + 1;
    topics_[id] = {name, type};
    Exec("INSERT INTO topics VALUES (" + std::to_string(id) + ", '" + name + "', '" + type +
         "', 'cdr', '')");
    return id;
  }
  void Write(int topic, int64_t timestamp_ns, const std::vector<uint8_t>& data) {
    sqlite3_stmt* s = nullptr;
    sqlite3_prepare_v2(db_, "INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)", -1,
                       &s, nullptr);
    sqlite3_bind_int(s, 1, topic);
    sqlite3_bind_int64(s, 2, timestamp_ns);
    sqlite3_bind_blob(s, 3, data.data(), static_cast<int>(data.size()), SQLITE_TRANSIENT);
    const int rc = sqlite3_step(s);
    sqlite3_finalize(s);
    if (rc != SQLITE_DONE) throw std::runtime_error(sqlite3_errmsg(db_));
    ++count_[topic];
    first_ = std::min(first_, timestamp_ns);
    last_ = std::max(last_, timestamp_ns);
  }
  void Close() {
    if (!db_) return;
    Exec("COMMIT;");
    sqlite3_close(db_);
    db_ = nullptr;
    std::ofstream m(dir_ / "metadata.yaml");
    size_t total = 0;
    for (const auto& [id, n] : count_) total += n;
    m << "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: sqlite3\n"
      << "  duration:\n    nanoseconds: " << (total ? last_ - first_ : 0) << "\n"
      << "  starting_time:\n    nanoseconds_since_epoch: " << (total ? first_ : 0) << "\n"
      << "  message_count: " << total << "\n  topics_with_message_count:\n";
    for (const auto& [id, t] : topics_) {
      m << "    - topic_metadata:\n        name: " << t.first << "\n        type: " << t.second
        << "\n        serialization_format: cdr\n        offered_qos_profiles: \"\"\n"
        << "      message_count: " << count_[id] << "\n";
    }
    m << "  compression_format: \"\"\n  compression_mode: \"\"\n  relative_file_paths:\n    - "
      << db3_ << "\n";
  }
  std::filesystem::path db3_path() const { return dir_ / db3_; }

 private:
  void Exec(const std::string& sql) {
    char* err = nullptr;
    if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
      const std::string e = err ? err : "?";
      sqlite3_free(err);
      throw std::runtime_error("sqlite: " + e);
    }
  }

  std::filesystem::path dir_;
  std::string db3_;
  sqlite3* db_ = nullptr;
  std::map<int, std::pair<std::string, std::string>> topics_;
  std::map<int, size_t> count_;
  int64_t first_ = INT64_MAX, last_ = INT64_MIN;
};

}  // namespace testing_util
}  // namespace aerograsp
