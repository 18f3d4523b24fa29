#include "io/model_io.h"

#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>

#include "io/error.h"
#include "io/options.h"
#include "io/text.h"

namespace aerograsp {
namespace {

using json = nlohmann::json;
using Binary = std::vector<uint8_t>;  // Packed blob; json::binary() wraps it.

constexpr uint64_t kMaxCount = 0xFFFFFFFFull;  // 32-bit indices.
constexpr int64_t kMaxDescriptorLength = 1 << 16;
constexpr int kMaxCborDepth = 32;

// ---------------------------------------------------------------------------------------------
// Little-endian packing.

void PutU32(uint32_t v, uint8_t* out) {
  for (int i = 0; i < 4; ++i) out[i] = static_cast<uint8_t>(v >> (8 * i));
}
uint32_t GetU32(const uint8_t* in) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(in[i]) << (8 * i);
  return v;
}
void PutU64(uint64_t v, uint8_t* out) {
  for (int i = 0; i < 8; ++i) out[i] = static_cast<uint8_t>(v >> (8 * i));
}
uint64_t GetU64(const uint8_t* in) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<uint64_t>(in[i]) << (8 * i);
  return v;
}
void PutF32(float f, uint8_t* out) {
  uint32_t v;
  std::memcpy(&v, &f, 4);
  PutU32(v, out);
}
float GetF32(const uint8_t* in) {
  const uint32_t v = GetU32(in);
  float f;
  std::memcpy(&f, &v, 4);
  return f;
}

Binary PackU32(const std::vector<uint32_t>& values) {
  Binary out(values.size() * 4);
  for (size_t i = 0; i < values.size(); ++i) PutU32(values[i], out.data() + 4 * i);
  return out;
}

std::vector<uint32_t> UnpackU32(const Binary& blob) {
  std::vector<uint32_t> values(blob.size() / 4);
  for (size_t i = 0; i < values.size(); ++i) values[i] = GetU32(blob.data() + 4 * i);
  return values;
}

// ---------------------------------------------------------------------------------------------
// Small JSON helpers for the payload.

json Vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

json RowMajor(const Eigen::MatrixXd& m) {
  json a = json::array();
  for (int r = 0; r < m.rows(); ++r) {
    for (int c = 0; c < m.cols(); ++c) a.push_back(m(r, c));
  }
  return a;
}

Eigen::Matrix3d ToEigen(const cv::Matx33d& m) {
  Eigen::Matrix3d e;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) e(r, c) = m(r, c);
  }
  return e;
}

json CameraIntrinsicsToJson(const CameraIntrinsics& c) {
  return {{"width", c.width}, {"height", c.height},        {"fx", c.fx}, {"fy", c.fy}, {"cx", c.cx},
          {"cy", c.cy},       {"distortion", c.distortion}};
}

json GraspToJson(const Grasp& g) {
  return {{"name", g.name},
          {"position_in_object", Vec(g.position_in_object)},
          {"approach_in_object", Vec(g.approach_in_object)},
          {"closing_in_object", Vec(g.closing_in_object)},
          {"opening_width_m", g.opening_width_m},
          {"approach_distance_m", g.approach_distance_m},
          {"quality", g.quality}};
}

json ViewToJson(const ModelingView& v) {
  return {{"name", v.name},
          {"left_image", v.left_image},
          {"right_image", v.right_image},
          {"cam_from_object", RowMajor(v.cam_from_object.topRows<3>())},
          {"num_observations", v.num_observations},
          {"mean_reprojection_error_px", v.mean_reprojection_error_px}};
}

json CalibrationToJson(const Model& m) {
  return {{"left", CameraIntrinsicsToJson(m.calibration.left)},
          {"right", CameraIntrinsicsToJson(m.calibration.right)},
          {"right_from_left_R", RowMajor(ToEigen(m.calibration.right_from_left_R))},
          {"right_from_left_t",
           json::array({m.calibration.right_from_left_t[0], m.calibration.right_from_left_t[1],
                        m.calibration.right_from_left_t[2]})},
          {"source", m.calibration.source}};
}

json CameraToJson(const PinholeCamera& c) {
  return {{"width", c.width}, {"height", c.height}, {"f", c.f},
          {"cx", c.cx},       {"cy", c.cy},         {"baseline_m", c.baseline_m}};
}

std::string DescriptorTypeName(const cv::Mat& d) {
  return d.empty() || d.depth() == CV_8U ? "uint8" : "float32";
}

// Descriptor rows as one contiguous little-endian blob.
Binary DescriptorBlob(const cv::Mat& d) {
  if (d.empty()) return Binary();
  const size_t row_bytes = static_cast<size_t>(d.cols) * d.elemSize();
  Binary out(static_cast<size_t>(d.rows) * row_bytes);
  for (int r = 0; r < d.rows; ++r) {
    if (d.depth() == CV_8U) {
      std::memcpy(out.data() + r * row_bytes, d.ptr<uint8_t>(r), row_bytes);
    } else {
      const float* row = d.ptr<float>(r);
      for (int c = 0; c < d.cols; ++c) PutF32(row[c], out.data() + r * row_bytes + 4 * c);
    }
  }
  return out;
}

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

Model DecodePayloadV1(const json& root, uint64_t payload_bytes, const std::string& source) {
  const Node p(root, "", source);
  Model m;
  m.name = p["name"].String();

  const Node features = p["features"];
  m.features.detector = features["detector"].String();
  m.features.descriptor = features["descriptor"].String();
  m.features.parameters = features["parameters"].Object();

  // Points: every blob size follows from the count and is checked before unpacking.
  const Node points = p["points"];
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

  const Node desc = p["descriptors"];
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

  if (p.Has("grasps")) {
    const Node grasps = p["grasps"];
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
      m.grasps.push_back(std::move(grasp));
    }
  }
  if (p.Has("views")) {
    const Node views = p["views"];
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
      view.cam_from_object = v["cam_from_object"].Pose3x4();
      view.num_observations = Int32(v["num_observations"]);
      view.mean_reprojection_error_px = v["mean_reprojection_error_px"].Double();
      m.views.push_back(std::move(view));
    }
  }
  if (p.Has("observations")) {
    const Node obs = p["observations"];
    const uint64_t count = obs["count"].Count(17, payload_bytes);
    const Binary& point = obs["point"].Bytes(4 * count);
    const Binary& view = obs["view"].Bytes(4 * count);
    const Binary& cam = obs["camera"].Bytes(count);
    const Binary& xy = obs["xy"].Bytes(8 * count);
    m.observations.resize(count);
    for (size_t i = 0; i < count; ++i) {
      Observation& o = m.observations[i];
      o.point = GetU32(point.data() + 4 * i);
      o.view = GetU32(view.data() + 4 * i);
      o.camera = cam[i];
      o.x = GetF32(xy.data() + 8 * i);
      o.y = GetF32(xy.data() + 8 * i + 4);
    }
  }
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

// ---------------------------------------------------------------------------------------------
// CBOR parsing with a nesting limit (nlohmann's binary reader recurses per nesting level) and no
// duplicate keys in a map (the DOM would keep the last one silently).

class DepthLimitedSax {
 public:
  explicit DepthLimitedSax(json* root) : dom_(*root, true) {}
  bool null() { return dom_.null(); }
  bool boolean(bool v) { return dom_.boolean(v); }
  bool number_integer(json::number_integer_t v) { return dom_.number_integer(v); }
  bool number_unsigned(json::number_unsigned_t v) { return dom_.number_unsigned(v); }
  bool number_float(json::number_float_t v, const json::string_t& s) {
    return dom_.number_float(v, s);
  }
  bool string(json::string_t& v) { return dom_.string(v); }
  bool binary(json::binary_t& v) { return dom_.binary(v); }
  bool start_object(std::size_t n) {
    keys_.emplace_back();
    return Enter() && dom_.start_object(n);
  }
  bool key(json::string_t& v) {
    if (!keys_.back().insert(v).second) {
      duplicate_key_ = v;
      return false;
    }
    return dom_.key(v);
  }
  bool end_object() {
    --depth_;
    keys_.pop_back();
    return dom_.end_object();
  }
  bool start_array(std::size_t n) { return Enter() && dom_.start_array(n); }
  bool end_array() {
    --depth_;
    return dom_.end_array();
  }
  template <class Exception>
  bool parse_error(std::size_t position, const std::string& token, const Exception& ex) {
    return dom_.parse_error(position, token, ex);
  }
  bool too_deep() const { return too_deep_; }
  const std::optional<std::string>& duplicate_key() const { return duplicate_key_; }

 private:
  bool Enter() {
    if (++depth_ > kMaxCborDepth) too_deep_ = true;
    return !too_deep_;
  }
  nlohmann::detail::json_sax_dom_parser<json> dom_;
  int depth_ = 0;
  bool too_deep_ = false;
  std::vector<std::set<std::string>> keys_;  // Keys seen in each open map.
  std::optional<std::string> duplicate_key_;
};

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

std::string FormatNumber(double v, int precision = 12) {
  std::ostringstream s;
  s << std::setprecision(precision) << v;
  return s.str();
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
  DepthLimitedSax sax(&root);
  bool ok = false;
  try {
    ok = json::sax_parse(payload, payload + header.payload_size, &sax, json::input_format_t::cbor,
                         /*strict=*/true);
  } catch (const json::exception& e) {
    throw Error(source + ": malformed CBOR payload: " + e.what());
  }
  if (sax.too_deep()) {
    throw Error(source + ": malformed payload: nested deeper than " +
                std::to_string(kMaxCborDepth) + " levels");
  }
  if (sax.duplicate_key()) {
    throw Error(source + ": malformed payload: a map holds the key \"" +
                ForMessage(*sax.duplicate_key()) + "\" twice");
  }
  if (!ok) throw Error(source + ": malformed CBOR payload");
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

// -----------------------------------------------------------------------------------------------
// Exports.

nlohmann::json ModelToJson(const Model& m) {
  json j;
  j["format"] = "aerograsp-model-json";
  j["format_version"] = Model::kFormatVersion;
  j["name"] = m.name;
  j["features"] = {{"detector", m.features.detector},
                   {"descriptor", m.features.descriptor},
                   {"parameters", m.features.parameters}};
  json points = json::array(), colors = json::array();
  for (size_t i = 0; i < m.num_points(); ++i) {
    const Eigen::Vector3f& p = m.points_in_object[i];
    points.push_back({p.x(), p.y(), p.z()});
    colors.push_back({m.colors[i][0], m.colors[i][1], m.colors[i][2]});
  }
  j["points_in_object"] = std::move(points);
  j["colors"] = std::move(colors);
  j["observation_counts"] = m.observation_counts;
  if (!m.point_sigma_m.empty()) j["point_sigma_m"] = m.point_sigma_m;
  const Binary blob = DescriptorBlob(m.descriptors);
  j["descriptors"] = {{"type", DescriptorTypeName(m.descriptors)},
                      {"rows", m.descriptors.empty() ? 0 : m.descriptors.rows},
                      {"cols", m.descriptors.empty() ? 0 : m.descriptors.cols},
                      {"encoding", "base64, row-major, little-endian"},
                      {"data_base64", Base64Encode(blob.data(), blob.size())},
                      {"point", m.descriptor_point}};
  j["camera"] = CameraToJson(m.camera);
  j["calibration"] = CalibrationToJson(m);
  j["rectification"] = {{"left_rect_from_left_R", RowMajor(m.left_rect_from_left_R)},
                        {"right_rect_from_right_R", RowMajor(m.right_rect_from_right_R)}};
  j["bbox_in_object"] = {{"min", Vec(m.bbox_min_in_object)}, {"max", Vec(m.bbox_max_in_object)}};
  j["grasps"] = json::array();
  for (const Grasp& g : m.grasps) j["grasps"].push_back(GraspToJson(g));
  j["views"] = json::array();
  for (const ModelingView& v : m.views) j["views"].push_back(ViewToJson(v));
  j["observations"] = json::array();
  for (const Observation& o : m.observations) {
    j["observations"].push_back(
        {{"point", o.point}, {"view", o.view}, {"camera", o.camera}, {"x", o.x}, {"y", o.y}});
  }
  j["statistics"] = m.statistics;
  j["build_options"] = m.build_options;
  j["provenance"] = {{"tool_version", m.tool_version},
                     {"capture_path", m.capture_path},
                     {"created_utc", m.created_utc}};
  return j;
}

void ExportModelJson(const Model& model, const std::string& path) {
  WriteFileAtomic(path, ModelToJson(model).dump(1) + "\n");
}

void ExportModelPly(const Model& model, const std::string& path) {
  std::string name = model.name;
  for (char& c : name) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  std::ostringstream header;
  header << "ply\nformat binary_little_endian 1.0\n"
         << "comment aerograsp model " << name << " (object frame, metres)\n"
         << "element vertex " << model.num_points() << "\n"
         << "property float x\nproperty float y\nproperty float z\n"
         << "property uchar red\nproperty uchar green\nproperty uchar blue\n"
         << "end_header\n";
  std::string bytes = header.str();
  const size_t offset = bytes.size();
  bytes.resize(offset + 15 * model.num_points());
  uint8_t* out = reinterpret_cast<uint8_t*>(&bytes[offset]);
  for (size_t i = 0; i < model.num_points(); ++i, out += 15) {
    for (int k = 0; k < 3; ++k) {
      PutF32(model.points_in_object[i][k], out + 4 * k);
      out[12 + k] = i < model.colors.size() ? model.colors[i][k] : 255;
    }
  }
  WriteFileAtomic(path, bytes);
}

void ExportModelColmap(const Model& model, const std::string& dir) {
  const StereoCalibration& calib = model.calibration;
  if (calib.left.width <= 0 || calib.right.width <= 0) {
    throw Error("model '" + model.name + "': no capture calibration, cannot export COLMAP cameras");
  }
  if (model.camera.f <= 0) {
    throw Error("model '" + model.name + "': no modeling camera, cannot export COLMAP");
  }
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir)) {
    throw Error(dir + ": cannot create the COLMAP output folder");
  }
  const std::filesystem::path root(dir);
  const std::array<const CameraIntrinsics*, 2> intrinsics = {&calib.left, &calib.right};

  // cameras.txt
  std::ostringstream cameras;
  cameras << "# Camera list with one line of data per camera:\n"
          << "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
          << "# Number of cameras: 2\n";
  for (int c = 0; c < 2; ++c) {
    const CameraIntrinsics& cam = *intrinsics[c];
    std::vector<double> d = cam.distortion;
    d.resize(std::max<size_t>(d.size(), 8), 0.0);
    for (size_t k = 8; k < d.size(); ++k) {
      if (d[k] != 0) {
        throw Error(std::string(c == 0 ? "left" : "right") + " camera: distortion coefficient " +
                    std::to_string(k) + " (thin prism/tilt) has no COLMAP camera model");
      }
    }
    const bool full = d[4] != 0 || d[5] != 0 || d[6] != 0 || d[7] != 0;
    cameras << (c + 1) << (full ? " FULL_OPENCV " : " OPENCV ") << cam.width << " " << cam.height
            << " " << FormatNumber(cam.fx, 15) << " " << FormatNumber(cam.fy, 15) << " "
            << FormatNumber(cam.cx + 0.5, 15) << " " << FormatNumber(cam.cy + 0.5, 15);
    for (int k = 0; k < (full ? 8 : 4); ++k) cameras << " " << FormatNumber(d[k], 15);
    cameras << "\n";
  }

  // Poses of the original cameras, per view: [left, right].
  const Eigen::Matrix3d right_from_left_R = ToEigen(calib.right_from_left_R);
  const Eigen::Vector3d right_from_left_t(calib.right_from_left_t[0], calib.right_from_left_t[1],
                                          calib.right_from_left_t[2]);
  std::vector<std::array<Eigen::Matrix4d, 2>> cam_from_object(model.views.size());
  for (size_t v = 0; v < model.views.size(); ++v) {
    Eigen::Matrix4d left_from_left_rect = Eigen::Matrix4d::Identity();
    left_from_left_rect.topLeftCorner<3, 3>() = model.left_rect_from_left_R.transpose();
    Eigen::Matrix4d right_from_left = Eigen::Matrix4d::Identity();
    right_from_left.topLeftCorner<3, 3>() = right_from_left_R;
    right_from_left.topRightCorner<3, 1>() = right_from_left_t;
    cam_from_object[v][0] = left_from_left_rect * model.views[v].cam_from_object;
    cam_from_object[v][1] = right_from_left * cam_from_object[v][0];
  }

  // Observations: rectified pixel -> ray in the rectified camera -> original camera -> distorted
  // original pixel.
  const size_t num_obs = model.observations.size();
  std::vector<cv::Point2d> original(num_obs);
  for (int c = 0; c < 2; ++c) {
    const Eigen::Matrix3d orig_from_rect =
        (c == 0 ? model.left_rect_from_left_R : model.right_rect_from_right_R).transpose();
    std::vector<cv::Point3d> rays;
    std::vector<size_t> index;
    for (size_t i = 0; i < num_obs; ++i) {
      const Observation& o = model.observations[i];
      if (o.camera != c) continue;
      const Eigen::Vector3d ray_rect((o.x - model.camera.cx) / model.camera.f,
                                     (o.y - model.camera.cy) / model.camera.f, 1.0);
      const Eigen::Vector3d ray = orig_from_rect * ray_rect;
      if (ray.z() <= 0) {
        throw Error("observation " + std::to_string(i) +
                    ": the rectified ray points behind the original camera");
      }
      rays.emplace_back(ray.x(), ray.y(), ray.z());
      index.push_back(i);
    }
    if (rays.empty()) continue;
    std::vector<cv::Point2d> pixels;
    cv::projectPoints(rays, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), intrinsics[c]->K(),
                      intrinsics[c]->DistortionMat(), pixels);
    for (size_t k = 0; k < index.size(); ++k) original[index[k]] = pixels[k];
  }

  // Per image (2 per view) the observation indices sorted by point; per point its track.
  const size_t num_images = 2 * model.views.size();
  std::vector<std::vector<size_t>> image_obs(num_images);
  for (size_t i = 0; i < num_obs; ++i) {
    const Observation& o = model.observations[i];
    image_obs[2 * o.view + o.camera].push_back(i);
  }
  struct TrackElement {
    uint32_t image_id;
    size_t point2d_idx;
    size_t observation;
  };
  std::vector<std::vector<TrackElement>> tracks(model.num_points());
  for (size_t img = 0; img < num_images; ++img) {
    std::vector<size_t>& list = image_obs[img];
    std::stable_sort(list.begin(), list.end(), [&](size_t a, size_t b) {
      return model.observations[a].point < model.observations[b].point;
    });
    for (size_t k = 0; k < list.size(); ++k) {
      tracks[model.observations[list[k]].point].push_back(
          {static_cast<uint32_t>(img + 1), k, list[k]});
    }
  }

  // images.txt
  std::ostringstream images;
  images << "# Image list with two lines of data per image:\n"
         << "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
         << "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
         << "# Number of images: " << num_images << ", mean observations per image: "
         << FormatNumber(num_images ? static_cast<double>(num_obs) / num_images : 0.0, 6) << "\n";
  for (size_t img = 0; img < num_images; ++img) {
    const size_t v = img / 2;
    const int c = static_cast<int>(img % 2);
    const ModelingView& view = model.views[v];
    const Eigen::Matrix4d& T = cam_from_object[v][c];
    Eigen::Quaterniond q(Eigen::Matrix3d(T.topLeftCorner<3, 3>()));
    q.normalize();
    if (q.w() < 0) q.coeffs() *= -1.0;
    std::string name = c == 0 ? view.left_image : view.right_image;
    if (name.empty()) {
      name = std::string(c == 0 ? "left/" : "right/") +
             (view.name.empty() ? std::to_string(v) : view.name);
    }
    images << (img + 1) << " " << FormatNumber(q.w(), 15) << " " << FormatNumber(q.x(), 15) << " "
           << FormatNumber(q.y(), 15) << " " << FormatNumber(q.z(), 15) << " "
           << FormatNumber(T(0, 3), 15) << " " << FormatNumber(T(1, 3), 15) << " "
           << FormatNumber(T(2, 3), 15) << " " << (c + 1) << " " << name << "\n";
    bool first = true;
    for (size_t i : image_obs[img]) {
      images << (first ? "" : " ") << FormatNumber(original[i].x + 0.5) << " "
             << FormatNumber(original[i].y + 0.5) << " " << (model.observations[i].point + 1);
      first = false;
    }
    images << "\n";
  }

  // points3D.txt, with the mean reprojection error of each track in the original images.
  std::vector<double> error(model.num_points(), 0.0);
  for (size_t img = 0; img < num_images; ++img) {
    if (image_obs[img].empty()) continue;
    const int c = static_cast<int>(img % 2);
    const Eigen::Matrix4d& T = cam_from_object[img / 2][c];
    std::vector<cv::Point3d> points_in_cam;
    for (size_t i : image_obs[img]) {
      const Eigen::Vector3d p =
          T.topLeftCorner<3, 3>() *
              model.points_in_object[model.observations[i].point].cast<double>() +
          T.topRightCorner<3, 1>();
      points_in_cam.emplace_back(p.x(), p.y(), p.z());
    }
    std::vector<cv::Point2d> projected;
    cv::projectPoints(points_in_cam, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), intrinsics[c]->K(),
                      intrinsics[c]->DistortionMat(), projected);
    for (size_t k = 0; k < image_obs[img].size(); ++k) {
      const size_t i = image_obs[img][k];
      error[model.observations[i].point] += cv::norm(projected[k] - original[i]);
    }
  }
  std::ostringstream points;
  points << "# 3D point list with one line of data per point:\n"
         << "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
         << "# Number of points: " << model.num_points() << ", mean track length: "
         << FormatNumber(
                model.num_points() ? static_cast<double>(num_obs) / model.num_points() : 0.0, 6)
         << "\n";
  for (size_t p = 0; p < model.num_points(); ++p) {
    const Eigen::Vector3f& x = model.points_in_object[p];
    const double mean_error = tracks[p].empty() ? 0.0 : error[p] / tracks[p].size();
    points << (p + 1) << " " << FormatNumber(x.x(), 9) << " " << FormatNumber(x.y(), 9) << " "
           << FormatNumber(x.z(), 9) << " " << int(model.colors[p][0]) << " "
           << int(model.colors[p][1]) << " " << int(model.colors[p][2]) << " "
           << FormatNumber(mean_error, 6);
    for (const TrackElement& t : tracks[p]) points << " " << t.image_id << " " << t.point2d_idx;
    points << "\n";
  }

  WriteFileAtomic((root / "cameras.txt").string(), cameras.str());
  WriteFileAtomic((root / "images.txt").string(), images.str());
  WriteFileAtomic((root / "points3D.txt").string(), points.str());
}

nlohmann::json ModelSummary(const Model& m) {
  json s;
  s["name"] = m.name;
  s["format_version"] = Model::kFormatVersion;
  s["points"] = m.num_points();
  s["descriptors"] = {{"type", m.descriptors.empty() ? "none" : DescriptorTypeName(m.descriptors)},
                      {"length", m.descriptors.empty() ? 0 : m.descriptors.cols},
                      {"count", m.descriptors.empty() ? 0 : m.descriptors.rows}};
  s["features"] = {{"detector", m.features.detector},
                   {"descriptor", m.features.descriptor},
                   {"parameters", m.features.parameters}};
  s["camera"] = CameraToJson(m.camera);
  s["views"] = m.views.size();
  s["observations"] = m.observations.size();
  const Eigen::Vector3d size_mm = 1000.0 * (m.bbox_max_in_object - m.bbox_min_in_object);
  s["bbox_size_mm"] = Vec(size_mm);
  s["bbox_in_object"] = {{"min", Vec(m.bbox_min_in_object)}, {"max", Vec(m.bbox_max_in_object)}};
  s["grasps"] = json::array();
  for (const Grasp& g : m.grasps) s["grasps"].push_back(GraspToJson(g));
  s["statistics"] = m.statistics;
  s["provenance"] = {{"tool_version", m.tool_version},
                     {"capture_path", m.capture_path},
                     {"created_utc", m.created_utc}};
  return s;
}

}  // namespace aerograsp
