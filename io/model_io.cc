#include "io/model_io.h"

#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <vector>

#include <Eigen/Geometry>

#include "io/cbor.h"
#include "io/error.h"
#include "io/model_fields.h"
#include "io/options.h"
#include "io/text.h"

namespace aerograsp {
namespace {

using json = nlohmann::json;

constexpr uint64_t kMaxCount = 0xFFFFFFFFull;  // 32-bit indices.
constexpr int64_t kMaxDescriptorLength = 1 << 16;

// ---------------------------------------------------------------------------------------------
// Version 1 payload.

json EncodePayloadV1(const Model& m) {
  const size_t n = m.num_points();
  Binary xyz(12 * n), rgb(3 * n);
  for (size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) {
      PutF32(m.points_in_object[i][k], xyz.data() + 12 * i + 4 * k);
      rgb[3 * i + k] = m.colors[i][k];
    }
  }
  const size_t num_obs = m.observations.size();
  Binary obs_point(4 * num_obs), obs_view(4 * num_obs), obs_camera(num_obs), obs_xy(8 * num_obs);
  for (size_t i = 0; i < num_obs; ++i) {
    const Observation& o = m.observations[i];
    PutU32(o.point, obs_point.data() + 4 * i);
    PutU32(o.view, obs_view.data() + 4 * i);
    obs_camera[i] = o.camera;
    PutF32(o.x, obs_xy.data() + 8 * i);
    PutF32(o.y, obs_xy.data() + 8 * i + 4);
  }

  json grasps = json::array();
  for (const Grasp& g : m.grasps) grasps.push_back(GraspToJson(g));
  json views = json::array();
  for (const ModelingView& v : m.views) views.push_back(ViewToJson(v));

  json p;
  p["format_version"] = 1;
  p["name"] = m.name;
  p["features"] = {{"detector", m.features.detector},
                   {"descriptor", m.features.descriptor},
                   {"parameters", m.features.parameters}};
  p["points"] = {{"count", n},
                 {"xyz_in_object", json::binary(std::move(xyz))},
                 {"rgb", json::binary(std::move(rgb))},
                 {"observation_counts", json::binary(PackU32(m.observation_counts))}};
  if (!m.point_sigma_m.empty()) {
    Binary sigma(4 * n);
    for (size_t i = 0; i < n; ++i) PutF32(m.point_sigma_m[i], sigma.data() + 4 * i);
    p["points"]["sigma_m"] = json::binary(std::move(sigma));
  }
  p["descriptors"] = {{"type", DescriptorTypeName(m.descriptors)},
                      {"rows", m.descriptors.empty() ? 0 : m.descriptors.rows},
                      {"cols", m.descriptors.empty() ? 0 : m.descriptors.cols},
                      {"data", json::binary(DescriptorBlob(m.descriptors))},
                      {"point", json::binary(PackU32(m.descriptor_point))}};
  p["camera"] = CameraToJson(m.camera);
  p["calibration"] = CalibrationToJson(m);
  p["rectification"] = {{"left_rect_from_left_R", RowMajor(m.left_rect_from_left_R)},
                        {"right_rect_from_right_R", RowMajor(m.right_rect_from_right_R)}};
  p["bbox_in_object"] = {{"min", Vec(m.bbox_min_in_object)}, {"max", Vec(m.bbox_max_in_object)}};
  p["grasps"] = std::move(grasps);
  p["views"] = std::move(views);
  p["observations"] = {{"count", num_obs},
                       {"point", json::binary(std::move(obs_point))},
                       {"view", json::binary(std::move(obs_view))},
                       {"camera", json::binary(std::move(obs_camera))},
                       {"xy", json::binary(std::move(obs_xy))}};
  p["statistics"] = m.statistics;
  p["build_options"] = m.build_options;
  p["provenance"] = {{"tool_version", m.tool_version},
                     {"capture_path", m.capture_path},
                     {"created_utc", m.created_utc}};
  return p;
}

// A typed view of one payload value with its key path, for precise messages.
class Node {
 public:
  Node(const json& value, std::string path, const std::string& source)
      : value_(value), path_(std::move(path)), source_(source) {}

  [[noreturn]] void Fail(const std::string& what) const {
    throw Error(source_ + ": " + (path_.empty() ? "payload" : "key '" + path_ + "'") + " " + what);
  }

  bool Has(const char* key) const { return value_.is_object() && value_.contains(key); }
  Node operator[](const char* key) const {
    if (!value_.is_object()) Fail("is not a map");
    const auto it = value_.find(key);
    const std::string child = path_.empty() ? key : path_ + "." + key;
    if (it == value_.end()) throw Error(source_ + ": key '" + child + "' is missing");
    return Node(*it, child, source_);
  }
  Node operator[](size_t i) const {
    return Node(value_.at(i), path_ + "[" + std::to_string(i) + "]", source_);
  }

  size_t ArraySize() const {
    if (!value_.is_array()) Fail("is not an array");
    return value_.size();
  }
  const json& Object() const {
    if (!value_.is_object()) Fail("is not a map");
    return value_;
  }
  // A string of at most `max_bytes` bytes (checked before it is copied).
  std::string String(size_t max_bytes = Model::kMaxNameBytes) const {
    if (!value_.is_string()) Fail("is not a string");
    const std::string& s = value_.get_ref<const std::string&>();
    if (s.size() > max_bytes) {
      Fail("is " + std::to_string(s.size()) + " bytes long, at most " + std::to_string(max_bytes));
    }
    return s;
  }
  // A count of items of `item_bytes` bytes each that the payload (`payload_bytes`) can hold.
  uint64_t Count(uint64_t item_bytes, uint64_t payload_bytes) const {
    const uint64_t count = static_cast<uint64_t>(Int(0, kMaxCount));
    if (count > payload_bytes / item_bytes) {
      Fail("is " + std::to_string(count) + " but the " + std::to_string(payload_bytes) +
           "-byte payload holds at most " + std::to_string(payload_bytes / item_bytes));
    }
    return count;
  }
  double Double() const {
    if (!value_.is_number()) Fail("is not a number");
    const double v = value_.get<double>();
    if (!std::isfinite(v)) Fail("is not finite");
    return v;
  }
  int64_t Int(int64_t lo, int64_t hi) const {
    if (!value_.is_number_integer()) Fail("is not an integer");
    const std::string range = ", outside [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
    if (value_.is_number_unsigned()) {
      const uint64_t u = value_.get<uint64_t>();
      if (u > static_cast<uint64_t>(hi)) Fail("is " + std::to_string(u) + range);
    }
    const int64_t v = value_.get<int64_t>();
    if (v < lo || v > hi) Fail("is " + std::to_string(v) + range);
    return v;
  }
  const Binary& Bytes(uint64_t expected_size) const {
    if (!value_.is_binary()) Fail("is not a byte string");
    const Binary& b = value_.get_binary();
    if (b.size() != expected_size) {
      Fail("holds " + std::to_string(b.size()) + " bytes, expected " +
           std::to_string(expected_size));
    }
    return b;
  }
  std::vector<double> Doubles(size_t expected) const {
    if (ArraySize() != expected) {
      Fail("has " + std::to_string(value_.size()) + " values, expected " +
           std::to_string(expected));
    }
    std::vector<double> out(expected);
    for (size_t i = 0; i < expected; ++i) out[i] = (*this)[i].Double();
    return out;
  }
  Eigen::Vector3d Vec3() const {
    const std::vector<double> v = Doubles(3);
    return {v[0], v[1], v[2]};
  }
  Eigen::Matrix3d Mat3() const {
    const std::vector<double> v = Doubles(9);
    Eigen::Matrix3d m;
    for (int i = 0; i < 9; ++i) m(i / 3, i % 3) = v[i];
    return m;
  }
  Eigen::Matrix4d Pose3x4() const {
    const std::vector<double> v = Doubles(12);
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    for (int i = 0; i < 12; ++i) m(i / 4, i % 4) = v[i];
    return m;
  }

 private:
  const json& value_;
  std::string path_;
  const std::string& source_;
};

int Int32(const Node& node) {
  return static_cast<int>(node.Int(0, std::numeric_limits<int>::max()));
}
int ImageSize(const Node& node) { return static_cast<int>(node.Int(0, Model::kMaxImageSize)); }

// Finds the first string or key in `value` that is not valid UTF-8; on success returns false,
// else its key path in *path (built only on the way out) and the problem in *problem.
bool FindBadUtf8(const json& value, std::string* path, std::string* problem) {
  if (value.is_string()) {
    *problem = Utf8Problem(value.get_ref<const std::string&>());
    return !problem->empty();
  }
  if (value.is_array()) {
    for (size_t i = 0; i < value.size(); ++i) {
      if (FindBadUtf8(value[i], path, problem)) {
        *path = "[" + std::to_string(i) + "]" + *path;
        return true;
      }
    }
  } else if (value.is_object()) {
    for (auto it = value.begin(); it != value.end(); ++it) {
      *problem = Utf8Problem(it.key());
      if (!problem->empty()) {
        *path = "." + ForMessage(it.key()) + *path;
        *problem = "(a key) " + *problem;
        return true;
      }
      if (FindBadUtf8(it.value(), path, problem)) {
        *path = "." + it.key() + *path;
        return true;
      }
    }
  }
  return false;
}

CameraIntrinsics CameraIntrinsicsFromJson(const Node& n) {
  CameraIntrinsics c;
  c.width = ImageSize(n["width"]);
  c.height = ImageSize(n["height"]);
  c.fx = n["fx"].Double();
  c.fy = n["fy"].Double();
  c.cx = n["cx"].Double();
  c.cy = n["cy"].Double();
  const Node d = n["distortion"];
  if (d.ArraySize() > 14) d.Fail("has more than 14 coefficients");
  c.distortion = d.Doubles(d.ArraySize());
  return c;
}

// Points: every blob size follows from the count and is checked before unpacking. Returns the
// number of points.
uint64_t DecodePoints(const Node& points, uint64_t payload_bytes, Model* out) {
  Model& m = *out;
  const uint64_t n = points["count"].Count(12, payload_bytes);
  const Binary& xyz = points["xyz_in_object"].Bytes(12 * n);
  const Binary& rgb = points["rgb"].Bytes(3 * n);
  const Binary& counts = points["observation_counts"].Bytes(4 * n);
  m.points_in_object.resize(n);
  m.colors.resize(n);
  for (size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) {
      m.points_in_object[i][k] = GetF32(xyz.data() + 12 * i + 4 * k);
      m.colors[i][k] = rgb[3 * i + k];
    }
  }
  m.observation_counts = UnpackU32(counts);
  if (points.Has("sigma_m")) {  // Optional (models built before it was stored lack it).
    const Binary& sigma = points["sigma_m"].Bytes(4 * n);
    m.point_sigma_m.resize(n);
    for (size_t i = 0; i < n; ++i) m.point_sigma_m[i] = GetF32(sigma.data() + 4 * i);
  }

  return n;
}

void DecodeDescriptors(const Node& desc, uint64_t n, Model* out) {
  Model& m = *out;
  const std::string type = desc["type"].String();
  if (type != "uint8" && type != "float32")
    desc["type"].Fail("is '" + type + "', expected uint8 or float32");
  const int64_t rows = desc["rows"].Int(0, std::numeric_limits<int>::max());
  const int64_t cols = desc["cols"].Int(rows > 0 ? 1 : 0, kMaxDescriptorLength);
  const uint64_t elem = type == "uint8" ? 1 : 4;
  const Binary& data = desc["data"].Bytes(static_cast<uint64_t>(rows * cols) * elem);
  const Binary& desc_point = desc["point"].Bytes(4 * static_cast<uint64_t>(rows));
  if (rows > 0) {
    m.descriptors.create(static_cast<int>(rows), static_cast<int>(cols),
                         type == "uint8" ? CV_8UC1 : CV_32FC1);
    if (type == "uint8") {
      std::memcpy(m.descriptors.data, data.data(), data.size());
    } else {
      float* out = m.descriptors.ptr<float>();
      for (size_t i = 0; i < data.size() / 4; ++i) out[i] = GetF32(data.data() + 4 * i);
    }
  }
  m.descriptor_point = UnpackU32(desc_point);
  for (size_t i = 0; i < m.descriptor_point.size(); ++i) {
    if (m.descriptor_point[i] >= n) {
      desc["point"].Fail("entry " + std::to_string(i) + " is point " +
                         std::to_string(m.descriptor_point[i]) + " but there are " +
                         std::to_string(n) + " points");
    }
  }
}

void DecodeGrasps(const Node& grasps, Model* out) {
  if (grasps.ArraySize() > Model::kMaxGrasps) {
    grasps.Fail("has " + std::to_string(grasps.ArraySize()) + " grasps, at most " +
                std::to_string(Model::kMaxGrasps));
  }
  for (size_t i = 0; i < grasps.ArraySize(); ++i) {
    const Node g = grasps[i];
    Grasp grasp;
    grasp.name = g["name"].String();
    grasp.position_in_object = g["position_in_object"].Vec3();
    grasp.approach_in_object = g["approach_in_object"].Vec3();
    grasp.closing_in_object = g["closing_in_object"].Vec3();
    grasp.opening_width_m = g["opening_width_m"].Double();
    grasp.approach_distance_m = g["approach_distance_m"].Double();
    grasp.quality = g["quality"].Double();
    out->grasps.push_back(std::move(grasp));
  }
}

void DecodeViews(const Node& views, Model* out) {
  if (views.ArraySize() > Model::kMaxViews) {
    views.Fail("has " + std::to_string(views.ArraySize()) + " views, at most " +
               std::to_string(Model::kMaxViews));
  }
  for (size_t i = 0; i < views.ArraySize(); ++i) {
    const Node v = views[i];
    ModelingView view;
    view.name = v["name"].String();
    view.left_image = v["left_image"].String(Model::kMaxPathBytes);
    view.right_image = v["right_image"].String(Model::kMaxPathBytes);
    view.left_rect_from_object = v["cam_from_object"].Pose3x4();
    view.num_observations = Int32(v["num_observations"]);
    view.mean_reprojection_error_px = v["mean_reprojection_error_px"].Double();
    out->views.push_back(std::move(view));
  }
}

void DecodeObservations(const Node& obs, uint64_t payload_bytes, Model* out) {
  const uint64_t count = obs["count"].Count(17, payload_bytes);
  const Binary& point = obs["point"].Bytes(4 * count);
  const Binary& view = obs["view"].Bytes(4 * count);
  const Binary& cam = obs["camera"].Bytes(count);
  const Binary& xy = obs["xy"].Bytes(8 * count);
  out->observations.resize(count);
  for (size_t i = 0; i < count; ++i) {
    Observation& o = out->observations[i];
    o.point = GetU32(point.data() + 4 * i);
    o.view = GetU32(view.data() + 4 * i);
    o.camera = cam[i];
    o.x = GetF32(xy.data() + 8 * i);
    o.y = GetF32(xy.data() + 8 * i + 4);
  }
}

Model DecodePayloadV1(const json& root, uint64_t payload_bytes, const std::string& source) {
  const Node p(root, "", source);
  Model m;
  m.name = p["name"].String();

  const Node features = p["features"];
  m.features.detector = features["detector"].String();
  m.features.descriptor = features["descriptor"].String();
  m.features.parameters = features["parameters"].Object();

  const uint64_t n = DecodePoints(p["points"], payload_bytes, &m);

  DecodeDescriptors(p["descriptors"], n, &m);

  const Node camera = p["camera"];
  m.camera.width = ImageSize(camera["width"]);
  m.camera.height = ImageSize(camera["height"]);
  m.camera.f = camera["f"].Double();
  m.camera.cx = camera["cx"].Double();
  m.camera.cy = camera["cy"].Double();
  m.camera.baseline_m = camera["baseline_m"].Double();

  if (p.Has("calibration")) {
    const Node calib = p["calibration"];
    m.calibration.left = CameraIntrinsicsFromJson(calib["left"]);
    m.calibration.right = CameraIntrinsicsFromJson(calib["right"]);
    const Eigen::Matrix3d R = calib["right_from_left_R"].Mat3();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) m.calibration.right_from_left_R(r, c) = R(r, c);
    }
    const Eigen::Vector3d t = calib["right_from_left_t"].Vec3();
    m.calibration.right_from_left_t = {t.x(), t.y(), t.z()};
    m.calibration.source = calib["source"].String(Model::kMaxPathBytes);
  }
  if (p.Has("rectification")) {
    m.left_rect_from_left_R = p["rectification"]["left_rect_from_left_R"].Mat3();
    m.right_rect_from_right_R = p["rectification"]["right_rect_from_right_R"].Mat3();
  }
  m.bbox_min_in_object = p["bbox_in_object"]["min"].Vec3();
  m.bbox_max_in_object = p["bbox_in_object"]["max"].Vec3();

  if (p.Has("grasps")) DecodeGrasps(p["grasps"], &m);
  if (p.Has("views")) DecodeViews(p["views"], &m);
  if (p.Has("observations")) DecodeObservations(p["observations"], payload_bytes, &m);
  if (p.Has("statistics")) m.statistics = p["statistics"].Object();
  if (p.Has("build_options")) m.build_options = p["build_options"].Object();
  if (p.Has("provenance")) {
    const Node prov = p["provenance"];
    m.tool_version = prov["tool_version"].String();
    m.capture_path = prov["capture_path"].String(Model::kMaxPathBytes);
    m.created_utc = prov["created_utc"].String();
  }
  return m;
}

struct Header {
  uint32_t version = 0;
  uint32_t crc = 0;
  uint64_t payload_size = 0;
};

// Checks the fixed header given its first `available` bytes and the total size.
Header ParseHeader(const uint8_t* data, size_t available, uint64_t total_size,
                   const std::string& source) {
  if (available < sizeof(kModelMagic) || std::memcmp(data, kModelMagic, sizeof(kModelMagic)) != 0) {
    throw Error(source + ": not an aerograsp model (missing the AGMODEL header)");
  }
  if (available < kModelHeaderSize) {
    throw Error(source + ": truncated: " + std::to_string(total_size) +
                " bytes, shorter than the " + std::to_string(kModelHeaderSize) + "-byte header");
  }
  Header h;
  h.version = GetU32(data + 8);
  h.crc = GetU32(data + 12);
  h.payload_size = GetU64(data + 16);
  if (h.version == 0) throw Error(source + ": invalid model format version 0");
  if (h.version > Model::kFormatVersion) {
    throw Error(source + ": model format version " + std::to_string(h.version) +
                " is newer than this aerograsp (supports up to " +
                std::to_string(Model::kFormatVersion) + ")");
  }
  const uint64_t actual = total_size - kModelHeaderSize;
  if (h.payload_size > actual) {
    throw Error(source + ": truncated: the header announces " + std::to_string(h.payload_size) +
                " payload bytes but only " + std::to_string(actual) + " follow");
  }
  if (h.payload_size < actual) {
    throw Error(source + ": " + std::to_string(actual - h.payload_size) +
                " bytes of unexpected data after the payload");
  }
  return h;
}

}  // namespace

// -----------------------------------------------------------------------------------------------

uint32_t Crc32(const void* data, size_t size) {
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  uint32_t crc = 0xFFFFFFFFu;
  const uint8_t* p = static_cast<const uint8_t*>(data);
  for (size_t i = 0; i < size; ++i) crc = table[(crc ^ p[i]) & 0xFF] ^ (crc >> 8);
  return crc ^ 0xFFFFFFFFu;
}

std::string Base64Encode(const void* data, size_t size) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const uint8_t* p = static_cast<const uint8_t*>(data);
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  for (size_t i = 0; i < size; i += 3) {
    const uint32_t b0 = p[i];
    const uint32_t b1 = i + 1 < size ? p[i + 1] : 0;
    const uint32_t b2 = i + 2 < size ? p[i + 2] : 0;
    const uint32_t v = (b0 << 16) | (b1 << 8) | b2;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < size ? kAlphabet[(v >> 6) & 63] : '=';
    out += i + 2 < size ? kAlphabet[v & 63] : '=';
  }
  return out;
}

std::string Base64Decode(const std::string& text) {
  auto value = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
  };
  if (text.size() % 4 != 0)
    throw Error("base64: length " + std::to_string(text.size()) + " is not a multiple of 4");
  std::string out;
  out.reserve(text.size() / 4 * 3);
  for (size_t i = 0; i < text.size(); i += 4) {
    const bool last = i + 4 == text.size();
    const int pad = last ? (text[i + 3] == '=') + (text[i + 2] == '=') : 0;
    if (pad == 1 && text[i + 2] == '=') throw Error("base64: bad padding");
    uint32_t v = 0;
    for (int k = 0; k < 4; ++k) {
      const int d = k >= 4 - pad ? 0 : value(text[i + k]);
      if (d < 0) throw Error("base64: invalid character at offset " + std::to_string(i + k));
      v = (v << 6) | static_cast<uint32_t>(d);
    }
    out += static_cast<char>((v >> 16) & 0xFF);
    if (pad < 2) out += static_cast<char>((v >> 8) & 0xFF);
    if (pad < 1) out += static_cast<char>(v & 0xFF);
  }
  return out;
}

std::string EncodeModel(const Model& model) {
  model.Validate();
  const std::vector<uint8_t> payload = json::to_cbor(EncodePayloadV1(model));
  std::string bytes(kModelHeaderSize + payload.size(), '\0');
  uint8_t* header = reinterpret_cast<uint8_t*>(&bytes[0]);
  std::memcpy(header, kModelMagic, sizeof(kModelMagic));
  PutU32(Model::kFormatVersion, header + 8);
  PutU32(Crc32(payload.data(), payload.size()), header + 12);
  PutU64(payload.size(), header + 16);
  std::memcpy(header + kModelHeaderSize, payload.data(), payload.size());
  return bytes;
}

Model DecodeModel(const std::string& bytes, const std::string& source) {
  const uint8_t* data = reinterpret_cast<const uint8_t*>(bytes.data());
  const Header header = ParseHeader(data, bytes.size(), bytes.size(), source);
  const uint8_t* payload = data + kModelHeaderSize;
  if (Crc32(payload, header.payload_size) != header.crc) {
    throw Error(source + ": checksum mismatch: the file is corrupt");
  }
  json root;
  ParseCbor(payload, header.payload_size, source, &root);
  if (!root.is_object()) throw Error(source + ": payload is not a CBOR map");
  const Node version_node = Node(root, "", source)["format_version"];
  const int64_t payload_version = version_node.Int(1, Model::kFormatVersion);
  if (payload_version != header.version) {
    version_node.Fail("is " + std::to_string(payload_version) + " but the header says " +
                      std::to_string(header.version));
  }

  // Every string must be UTF-8 (JSON exports cannot hold anything else).
  std::string bad_path, problem;
  if (FindBadUtf8(root, &bad_path, &problem)) {
    throw Error(source + ": key '" + bad_path.substr(bad_path[0] == '.' ? 1 : 0) + "' " + problem);
  }

  Model model;
  switch (header.version) {
    case 1:
      model = DecodePayloadV1(root, header.payload_size, source);
      break;
    default:
      throw Error(source + ": unsupported model format version " + std::to_string(header.version));
  }
  try {
    model.Validate();
  } catch (const Error& e) {
    throw Error(source + ": " + e.what());
  }
  return model;
}

void WriteModel(const Model& model, const std::string& path) {
  std::string bytes;
  try {
    bytes = EncodeModel(model);
  } catch (const Error& e) {
    throw Error(path + ": cannot write: " + e.what());
  }
  WriteFileAtomic(path, bytes);
}

Model ReadModel(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw Error(path + ": model file not found");
  if (!std::filesystem::is_regular_file(path, ec)) throw Error(path + ": is not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open the model file");
  in.seekg(0, std::ios::end);
  const std::streamoff end = in.tellg();
  if (end < 0) throw Error(path + ": cannot determine the file size");
  const uint64_t size = static_cast<uint64_t>(end);
  in.seekg(0, std::ios::beg);

  // Header first: magic, version and the announced size are checked before the payload is read.
  uint8_t header[kModelHeaderSize] = {};
  const size_t header_bytes = static_cast<size_t>(std::min<uint64_t>(size, kModelHeaderSize));
  in.read(reinterpret_cast<char*>(header), static_cast<std::streamsize>(header_bytes));
  if (!in) throw Error(path + ": read error");
  ParseHeader(header, header_bytes, size, path);

  std::string bytes(static_cast<size_t>(size), '\0');
  in.seekg(0, std::ios::beg);
  in.read(&bytes[0], static_cast<std::streamsize>(size));
  if (!in) throw Error(path + ": read error");
  return DecodeModel(bytes, path);
}

}  // namespace aerograsp
