// ROS 1 bags as captures: the rosbag storage library finds topics and messages, roscpp's
// serialisation deserialises them; the rest is io/ros_bag.h's. See io/ros1_bag.h.
#include "io/ros1_bag.h"

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string_view>

#include "io/error.h"

#ifdef AEROGRASP_HAVE_ROSBAG
#include <map>
#include <mutex>
#include <vector>

#include <bzlib.h>
#include <console_bridge/console.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <roslz4/lz4s.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>

#include "io/ros_bag.h"
#endif

namespace aerograsp {
namespace {

namespace fs = std::filesystem;

#ifdef AEROGRASP_HAVE_ROSBAG

constexpr int64_t kNs = 1000000000LL;

std::string TimeText(const ros::Time& t) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%u.%09u", t.sec, t.nsec);
  return buf;
}

// The largest chunk (uncompressed) accepted: the library allocates what a chunk header says.
constexpr uint64_t kMaxChunkBytes = 1ull << 30;

// The fields of a record header that the checks need ("op", "index_pos", "size",
// "compression"); throws Error (naming `where`) when a field's length runs past the header.
struct RecordFields {
  int op = -1;
  uint64_t index_pos = 0;
  uint32_t size = 0;
  std::string compression;
};

RecordFields ParseRecordHeader(const char* header, size_t length, const std::string& where) {
  RecordFields r;
  for (size_t at = 0; at < length;) {
    uint32_t n = 0;
    if (length - at < 4) throw Error(where + " has a bad header (a field length is cut off)");
    std::memcpy(&n, header + at, 4);
    at += 4;
    if (n > length - at) throw Error(where + " has a bad header (a field runs past its end)");
    const std::string field(header + at, n);
    at += n;
    const size_t eq = field.find('=');
    if (eq == std::string::npos) continue;
    const std::string name = field.substr(0, eq), value = field.substr(eq + 1);
    if (name == "op" && value.size() == 1) r.op = static_cast<uint8_t>(value[0]);
    if (name == "index_pos" && value.size() == 8) std::memcpy(&r.index_pos, value.data(), 8);
    if (name == "size" && value.size() == 4) std::memcpy(&r.size, value.data(), 4);
    if (name == "compression") r.compression = value;
  }
  return r;
}

// Checks the records inside one chunk (`data`: its bytes as stored, `fields`: its header):
// decompressed as the library will, every record's header and data lie inside the chunk and its
// header fields inside the header. The library trusts these lengths and reads past its buffer.
void CheckChunkRecords(const std::string& data, const RecordFields& fields,
                       const std::string& where) {
  // The decompressed bytes: a buffer of the size the header claims, not filled beforehand (a
  // small file claiming a large chunk costs no memory until it decompresses to it).
  std::unique_ptr<char[]> buffer;
  const char* bytes = data.data();
  size_t n = data.size();
  if (fields.compression == "lz4" || fields.compression == "bz2") {
    buffer.reset(new char[std::max<uint32_t>(1, fields.size)]);
    unsigned int out = fields.size;
    std::string in = data;  // The decompressors take non-const input.
    const bool ok =
        fields.compression == "lz4"
            ? roslz4_buffToBuffDecompress(in.data(), static_cast<unsigned int>(in.size()),
                                          buffer.get(), &out) == ROSLZ4_OK
            : BZ2_bzBuffToBuffDecompress(buffer.get(), &out, in.data(),
                                         static_cast<unsigned int>(in.size()), 0, 0) == BZ_OK;
    if (!ok) throw Error(where + ": its " + fields.compression + " data does not decompress");
    bytes = buffer.get();
    n = out;
  } else if (fields.compression != "none") {
    throw Error(where + ": unknown compression '" + fields.compression + "'");
  }
  if (n != fields.size) {
    throw Error(where + " holds " + std::to_string(n) + " bytes, its header says " +
                std::to_string(fields.size));
  }
  const std::string_view plain(bytes, n);
  for (size_t pos = 0; pos < plain.size();) {
    const std::string record = where + ": the record at byte " + std::to_string(pos);
    uint32_t header_len = 0, data_len = 0;
    if (plain.size() - pos < 4) throw Error(record + " is cut off");
    std::memcpy(&header_len, plain.data() + pos, 4);
    if (plain.size() - pos - 4 < static_cast<uint64_t>(header_len) + 4) {
      throw Error(record + " (header of " + std::to_string(header_len) + " bytes) runs past it");
    }
    ParseRecordHeader(plain.data() + pos + 4, header_len, record);
    std::memcpy(&data_len, plain.data() + pos + 4 + header_len, 4);
    if (plain.size() - pos - 8 - header_len < data_len) {
      throw Error(record + " (" + std::to_string(header_len) + " + " + std::to_string(data_len) +
                  " bytes) runs past it");
    }
    pos += 8 + static_cast<uint64_t>(header_len) + data_len;
  }
}

// Checks the version line and every record's lengths before the library reads the file, the
// records inside chunks included: it allocates what the lengths say, and reads past its buffers
// and does not say where a file ends too early. Throws Error with the offsets for a file that is
// not a complete format 2.0 bag.
void CheckBagRecords(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open the bag file");
  in.seekg(0, std::ios::end);
  const uint64_t size = static_cast<uint64_t>(in.tellg());
  in.seekg(0);
  std::string version(13, '\0');
  in.read(&version[0], 13);
  if (version.compare(0, 8, "#ROSBAG ") != 0)
    throw Error(path + ": not a ROS 1 bag (it does not start with \"#ROSBAG V2.0\")");
  if (version != "#ROSBAG V2.0\n") {
    throw Error(path + ": ROS 1 bag version '" + version.substr(8, 4) +
                "' is not supported (2.0; `rosbag fix` migrates older bags)");
  }
  auto truncated = [&](uint64_t offset, const std::string& what,
                       const std::string& hint = "is the bag complete?") {
    return Error(path + ": truncated at byte " + std::to_string(size) + ": " + what + " at byte " +
                 std::to_string(offset) + " (" + hint + ")");
  };
  uint64_t index_pos = 0;
  for (uint64_t pos = 13; pos < size;) {
    uint32_t header_len = 0, data_len = 0;
    if (size - pos < 4) throw truncated(pos, "a record should start");
    in.seekg(static_cast<std::streamoff>(pos));
    in.read(reinterpret_cast<char*>(&header_len), 4);
    if (size - pos - 4 < static_cast<uint64_t>(header_len) + 4)
      throw truncated(pos,
                      "the record (header of " + std::to_string(header_len) + " bytes) starts");
    std::string header(header_len, '\0');
    in.read(&header[0], header_len);
    in.read(reinterpret_cast<char*>(&data_len), 4);
    if (!in || size - pos - 8 - header_len < data_len) {
      throw truncated(pos, "the record (" + std::to_string(header_len) + " + " +
                               std::to_string(data_len) + " bytes) starts");
    }
    const std::string where = path + ": the record at byte " + std::to_string(pos);
    const RecordFields fields = ParseRecordHeader(header.data(), header.size(), where);
    const int op = fields.op;
    const uint32_t chunk_size = fields.size;
    if (pos == 13) {
      if (op != 0x03) throw Error(path + ": the record at byte 13 is not the bag's file header");
      index_pos = fields.index_pos;
      if (index_pos == 0) {
        throw Error(path +
                    ": the bag has no index (it was not closed: the recording was cut "
                    "short; `rosbag reindex` repairs it)");
      }
      if (index_pos >= size) {
        throw truncated(index_pos, "the index should start",
                        "the recording was cut short or the copy is incomplete; `rosbag reindex` "
                        "repairs a cut recording");
      }
    }
    if (op == 0x05 && chunk_size > kMaxChunkBytes) {
      throw Error(path + ": the chunk at byte " + std::to_string(pos) + " claims " +
                  std::to_string(chunk_size) + " bytes uncompressed (at most " +
                  std::to_string(kMaxChunkBytes) + " are read)");
    }
    if (op == 0x05) {
      std::string data(data_len, '\0');
      in.read(&data[0], data_len);
      CheckChunkRecords(data, fields, path + ": the chunk at byte " + std::to_string(pos));
    }
    pos += 8 + static_cast<uint64_t>(header_len) + data_len;
  }
}

RosMessageKind KindOf(const std::string& type) {
  if (type == "sensor_msgs/Image") return RosMessageKind::kImage;
  if (type == "sensor_msgs/CompressedImage") return RosMessageKind::kCompressedImage;
  if (type == "sensor_msgs/CameraInfo") return RosMessageKind::kCameraInfo;
  return RosMessageKind::kOther;
}

// The MD5 sum of the message definition this build deserialises, for a kind.
std::string ExpectedMd5(RosMessageKind kind) {
  switch (kind) {
    case RosMessageKind::kImage:
      return ros::message_traits::MD5Sum<sensor_msgs::Image>::value();
    case RosMessageKind::kCompressedImage:
      return ros::message_traits::MD5Sum<sensor_msgs::CompressedImage>::value();
    case RosMessageKind::kCameraInfo:
      return ros::message_traits::MD5Sum<sensor_msgs::CameraInfo>::value();
    default:
      return "*";
  }
}

class Ros1Storage : public BagStorage {
 public:
  explicit Ros1Storage(std::string path) : path_(std::move(path)) {
    // The library also logs what it throws to stderr; the Error it becomes says it once.
    console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_NONE);
    CheckBagRecords(path_);
    Library("cannot read the bag", [&] {
      bag_.open(path_, rosbag::bagmode::Read);
      rosbag::View all(bag_);
      for (const rosbag::ConnectionInfo* c : all.getConnections()) {
        Entry& e = entries_[c->topic];
        if (!e.type.empty() && e.type != c->datatype) {
          throw Error(path_ + ": topic " + c->topic + " has connections of type " + e.type +
                      " and " + c->datatype);
        }
        e.type = c->datatype;
        const RosMessageKind kind = KindOf(c->datatype);
        const std::string expected = ExpectedMd5(kind);
        if (kind != RosMessageKind::kOther && c->md5sum != "*" && c->md5sum != expected)
          e.bad_md5 = c->md5sum;
        topics_[c->topic] = {c->datatype, kind};
      }
    });
  }

  const std::map<std::string, Topic>& topics() const override { return topics_; }

  void CheckTopic(const std::string& topic) const override {
    const Entry& e = entries_.at(topic);
    if (!e.bad_md5.empty()) {
      throw Error(path_ + ": topic " + topic + " holds " + e.type +
                  " messages of another definition" + " (MD5 " + e.bad_md5 + ", expected " +
                  ExpectedMd5(topics_.at(topic).kind) + ")");
    }
  }

  std::vector<BagMessageRef> Stamps(const std::string& topic) override {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<BagMessageRef> out;
    std::vector<uint8_t> buffer;
    Library("cannot read topic " + topic, [&] {
      rosbag::View view(bag_, rosbag::TopicQuery(topic));
      for (const rosbag::MessageInstance& m : view) {
        BagMessageRef ref{0, static_cast<int64_t>(messages_.size()), 0, out.size()};
        messages_.push_back(m);
        // std_msgs/Header leads every message used: uint32 seq, uint32 sec, uint32 nsec.
        buffer.resize(m.size());
        ros::serialization::OStream os(buffer.data(), static_cast<uint32_t>(buffer.size()));
        m.write(os);
        if (buffer.size() < 12) {
          throw Error(MessageWhat(topic, ref) + ": malformed message: " +
                      std::to_string(buffer.size()) + " bytes, shorter than a header stamp");
        }
        uint32_t sec = 0, nsec = 0;
        std::memcpy(&sec, buffer.data() + 4, 4);
        std::memcpy(&nsec, buffer.data() + 8, 4);
        ref.stamp = static_cast<int64_t>(sec) * kNs + nsec;
        if (ref.stamp == 0) ref.stamp = static_cast<int64_t>(m.getTime().toNSec());
        out.push_back(ref);
      }
    });
    return out;
  }

  cv::Mat ReadImage(const std::string& topic, const BagMessageRef& m,
                    std::string* frame_id) const override {
    const std::string what = MessageWhat(topic, m);
    std::unique_lock<std::mutex> lock(mutex_);
    const rosbag::MessageInstance& instance = messages_.at(static_cast<size_t>(m.id));
    if (topics_.at(topic).kind == RosMessageKind::kCompressedImage) {
      const auto msg = Instantiate<sensor_msgs::CompressedImage>(instance, what);
      lock.unlock();
      if (frame_id) *frame_id = msg->header.frame_id;
      return DecodeRosCompressedImage(msg->format, msg->data.data(), msg->data.size(), what);
    }
    const auto msg = Instantiate<sensor_msgs::Image>(instance, what);
    lock.unlock();
    if (frame_id) *frame_id = msg->header.frame_id;
    return DecodeRosImage(msg->width, msg->height, msg->encoding, msg->step, msg->data.data(),
                          msg->data.size(), what);
  }

  bool FirstCameraInfo(const std::string& topic, RosCameraInfo* info) override {
    std::lock_guard<std::mutex> lock(mutex_);
    bool found = false;
    Library("cannot read topic " + topic, [&] {
      rosbag::View view(bag_, rosbag::TopicQuery(topic));
      if (view.begin() == view.end()) return;
      const rosbag::MessageInstance m = *view.begin();
      const auto msg = Instantiate<sensor_msgs::CameraInfo>(
          m, path_ + ": topic " + topic + " message 0 (received " + TimeText(m.getTime()) + ")");
      info->width = static_cast<int>(msg->width);
      info->height = static_cast<int>(msg->height);
      info->distortion_model = msg->distortion_model;
      info->d = msg->D;
      std::copy(msg->K.begin(), msg->K.end(), info->k.begin());
      std::copy(msg->R.begin(), msg->R.end(), info->r.begin());
      std::copy(msg->P.begin(), msg->P.end(), info->p.begin());
      info->binning_x = msg->binning_x;
      info->binning_y = msg->binning_y;
      info->roi_x_offset = msg->roi.x_offset;
      info->roi_y_offset = msg->roi.y_offset;
      info->roi_width = msg->roi.width;
      info->roi_height = msg->roi.height;
      found = true;
    });
    return found;
  }

  std::string MessageWhat(const std::string& topic, const BagMessageRef& m) const override {
    std::string s = path_ + ": topic " + topic + " message " + std::to_string(m.index);
    if (m.id >= 0 && static_cast<size_t>(m.id) < messages_.size())
      s += " (received " + TimeText(messages_[static_cast<size_t>(m.id)].getTime()) + ")";
    return s;
  }

 private:
  struct Entry {
    std::string type;
    std::string bad_md5;  // A connection's MD5 sum when it is not this build's definition's.
  };

  // Runs `f`, turning the library's exceptions into Error naming the bag.
  template <typename F>
  void Library(const std::string& what, F f) const {
    try {
      f();
    } catch (const Error&) {
      throw;
    } catch (const std::exception& e) {
      throw Error(path_ + ": " + what + " (rosbag: " + e.what() + "; is it a complete bag?)");
    }
  }

  // Deserialises one message; throws Error naming it when it does not parse.
  template <typename T>
  boost::shared_ptr<T> Instantiate(const rosbag::MessageInstance& m,
                                   const std::string& what) const {
    boost::shared_ptr<T> msg;
    try {
      msg = m.instantiate<T>();
    } catch (const std::exception& e) {
      throw Error(what + ": malformed message (" + e.what() + ")");
    }
    if (!msg) {
      throw Error(what + ": the message is a " + m.getDataType() + " (MD5 " + m.getMD5Sum() +
                  "), not a " + ros::message_traits::DataType<T>::value());
    }
    return msg;
  }

  std::string path_;
  rosbag::Bag bag_;
  std::map<std::string, Entry> entries_;
  std::map<std::string, Topic> topics_;
  std::vector<rosbag::MessageInstance> messages_;  // Image messages by BagMessageRef::id.
  mutable std::mutex mutex_;                       // The library's file reads are not thread-safe.
};

#endif  // AEROGRASP_HAVE_ROSBAG

}  // namespace

bool RosbagSupported() {
#ifdef AEROGRASP_HAVE_ROSBAG
  return true;
#else
  return false;
#endif
}

bool IsRos1Bag(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return false;
  if (fs::path(path).extension() == ".bag") return true;
  std::ifstream in(path, std::ios::binary);
  char magic[8] = {};
  return in.read(magic, 8) && std::memcmp(magic, "#ROSBAG ", 8) == 0;
}

std::unique_ptr<Capture> OpenRos1Bag(const std::string& path, const CaptureOptions& options) {
#ifdef AEROGRASP_HAVE_ROSBAG
  const fs::path p(path);
  const std::string root = p.has_parent_path() ? p.parent_path().string() : ".";
  return OpenBagCapture(std::make_unique<Ros1Storage>(path), path, root, "ros1-bag", options);
#else
  (void)options;
  throw Error(path +
              ": a ROS 1 bag, but this build of aerograsp has no ROS 1 support (it was "
              "configured without Debian's librosbag-storage-dev and libsensor-msgs-dev; "
              "install them, as scripts/setup.sh does, and configure again)");
#endif
}

}  // namespace aerograsp
