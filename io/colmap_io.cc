#include "io/colmap_io.h"

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>

#include "io/atomic_file.h"
#include "io/error.h"

namespace aerograsp {
namespace {

struct ModelInfo {
  const char* name;
  int num_params;
};
constexpr ModelInfo kModels[] = {
    {"SIMPLE_PINHOLE", 3},
    {"PINHOLE", 4},
    {"SIMPLE_RADIAL", 4},
    {"RADIAL", 5},
    {"OPENCV", 8},
    {"OPENCV_FISHEYE", 8},
    {"FULL_OPENCV", 12},
    {"FOV", 5},
    {"SIMPLE_RADIAL_FISHEYE", 4},
    {"RADIAL_FISHEYE", 5},
    {"THIN_PRISM_FISHEYE", 12},
};
constexpr int kNumModels = static_cast<int>(sizeof(kModels) / sizeof(kModels[0]));

// Text lines with their numbers, for messages.
class LineReader {
 public:
  explicit LineReader(const std::string& path) : path_(path), in_(path) {
    if (!in_) throw Error(path + ": cannot open the COLMAP model file");
  }
  bool Next(std::string* line) {
    if (!std::getline(in_, *line)) return false;
    ++number_;
    while (!line->empty() && (line->back() == '\r' || line->back() == ' ')) line->pop_back();
    return true;
  }
  // Next line that is neither empty nor a comment.
  bool NextData(std::string* line) {
    while (Next(line)) {
      const size_t first = line->find_first_not_of(" \t");
      if (first != std::string::npos && (*line)[first] != '#') return true;
    }
    return false;
  }
  [[noreturn]] void Fail(const std::string& what) const {
    throw Error(path_ + ":" + std::to_string(number_) + ": " + what);
  }

 private:
  std::string path_;
  std::ifstream in_;
  int number_ = 0;
};

class BinaryReader {
 public:
  explicit BinaryReader(const std::string& path) : path_(path), in_(path, std::ios::binary) {
    if (!in_) throw Error(path + ": cannot open the COLMAP model file");
  }
  template <typename T>
  T Read(const char* what) {
    T value;
    if (!in_.read(reinterpret_cast<char*>(&value), sizeof(T))) {
      throw Error(path_ + ": truncated at " + what + " (byte " + std::to_string(offset_) + ")");
    }
    offset_ += sizeof(T);
    return value;
  }
  std::string ReadString(const char* what) {
    std::string s;
    for (char c; (c = Read<char>(what)) != '\0';) s.push_back(c);
    return s;
  }
  // Counts are checked against what the rest of the file can hold before allocating.
  uint64_t ReadCount(const char* what, size_t bytes_per_item) {
    const uint64_t n = Read<uint64_t>(what);
    if (size_ == 0) {
      const auto pos = in_.tellg();
      in_.seekg(0, std::ios::end);
      size_ = static_cast<uint64_t>(in_.tellg());
      in_.seekg(pos);
    }
    if (bytes_per_item > 0 && n > (size_ - offset_) / bytes_per_item) {
      throw Error(path_ + ": " + what + " = " + std::to_string(n) + " does not fit in the file");
    }
    return n;
  }
  void ExpectEnd() {
    if (in_.peek() != std::char_traits<char>::eof()) {
      throw Error(path_ + ": unexpected data after the last record (byte " +
                  std::to_string(offset_) + ")");
    }
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::ifstream in_;
  uint64_t offset_ = 0;
  uint64_t size_ = 0;
};

void CheckCameraParams(const ColmapCamera& c, const std::string& where) {
  const int n = ColmapCameraModelNumParams(c.model_id);
  if (static_cast<int>(c.params.size()) != n) {
    throw Error(where + ": camera " + std::to_string(c.id) + " (" +
                ColmapCameraModelName(c.model_id) + ") has " + std::to_string(c.params.size()) +
                " parameters, the model needs " + std::to_string(n));
  }
  if (c.width <= 0 || c.height <= 0) {
    throw Error(where + ": camera " + std::to_string(c.id) + " has size " +
                std::to_string(c.width) + "x" + std::to_string(c.height));
  }
}

void CheckReferences(const ColmapReconstruction& m, const std::string& dir) {
  for (const auto& [id, image] : m.images) {
    if (!m.cameras.count(image.camera_id)) {
      throw Error(dir + ": image " + std::to_string(id) + " (" + image.name +
                  ") refers to camera " + std::to_string(image.camera_id) +
                  ", which the model does not have");
    }
  }
  for (const auto& [id, point] : m.points) {
    for (const auto& [image_id, idx] : point.track) {
      auto it = m.images.find(image_id);
      if (it == m.images.end() || idx >= it->second.points2D.size()) {
        throw Error(dir + ": point " + std::to_string(id) + " refers to image " +
                    std::to_string(image_id) + " point " + std::to_string(idx) +
                    ", which the model does not have");
      }
    }
  }
}

std::string Join(const std::filesystem::path& dir, const char* name) {
  return (dir / name).string();
}

}  // namespace

std::string ColmapCameraModelName(int model_id) {
  if (model_id < 0 || model_id >= kNumModels) {
    throw Error("unknown COLMAP camera model id " + std::to_string(model_id));
  }
  return kModels[model_id].name;
}

int ColmapCameraModelId(const std::string& name) {
  for (int i = 0; i < kNumModels; ++i) {
    if (name == kModels[i].name) return i;
  }
  throw Error("unknown COLMAP camera model '" + name + "'");
}

int ColmapCameraModelNumParams(int model_id) {
  ColmapCameraModelName(model_id);
  return kModels[model_id].num_params;
}

Eigen::Isometry3d ColmapImage::CamFromWorld() const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = cam_from_world_q.normalized().toRotationMatrix();
  T.translation() = cam_from_world_t;
  return T;
}

void ColmapImage::SetCamFromWorld(const Eigen::Isometry3d& cam_from_world) {
  cam_from_world_q = Eigen::Quaterniond(cam_from_world.linear()).normalized();
  if (cam_from_world_q.w() < 0) cam_from_world_q.coeffs() *= -1;
  cam_from_world_t = cam_from_world.translation();
}

ColmapReconstruction ReadColmapModel(const std::string& dir) {
  const std::filesystem::path root(dir);
  if (std::filesystem::exists(root / "cameras.txt")) return ReadColmapModelText(dir);
  if (std::filesystem::exists(root / "cameras.bin")) return ReadColmapModelBinary(dir);
  throw Error(dir + ": not a COLMAP sparse model (no cameras.txt or cameras.bin)");
}

ColmapReconstruction ReadColmapModelText(const std::string& dir) {
  const std::filesystem::path root(dir);
  ColmapReconstruction m;
  std::string line;
  {
    LineReader in(Join(root, "cameras.txt"));
    while (in.NextData(&line)) {
      std::istringstream s(line);
      ColmapCamera c;
      std::string model;
      if (!(s >> c.id >> model >> c.width >> c.height)) {
        in.Fail("expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]");
      }
      try {
        c.model_id = ColmapCameraModelId(model);
      } catch (const Error& e) {
        in.Fail(e.what());
      }
      for (double v; s >> v;) c.params.push_back(v);
      if (!s.eof()) in.Fail("camera parameters must be numbers");
      try {
        CheckCameraParams(c, "camera");
      } catch (const Error& e) {
        in.Fail(e.what());
      }
      if (!m.cameras.emplace(c.id, c).second) in.Fail("camera " + std::to_string(c.id) + " twice");
    }
  }
  {
    LineReader in(Join(root, "images.txt"));
    while (in.NextData(&line)) {
      std::istringstream s(line);
      ColmapImage im;
      double qw, qx, qy, qz, tx, ty, tz;
      if (!(s >> im.id >> qw >> qx >> qy >> qz >> tx >> ty >> tz >> im.camera_id)) {
        in.Fail("expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME");
      }
      std::getline(s >> std::ws, im.name);
      if (im.name.empty()) in.Fail("image " + std::to_string(im.id) + " has no name");
      im.cam_from_world_q = Eigen::Quaterniond(qw, qx, qy, qz);
      if (std::abs(im.cam_from_world_q.norm() - 1.0) > 1e-3) {
        in.Fail("image " + std::to_string(im.id) + ": the quaternion is not a unit quaternion");
      }
      im.cam_from_world_t = Eigen::Vector3d(tx, ty, tz);
      if (!in.Next(&line)) line.clear();  // The POINTS2D line may be empty or missing at the end.
      std::istringstream p(line);
      std::vector<double> values;
      for (double v; p >> v;) values.push_back(v);
      if (!p.eof() || values.size() % 3 != 0) in.Fail("POINTS2D[] must be triples X Y POINT3D_ID");
      for (size_t k = 0; k < values.size(); k += 3) {
        im.points2D.emplace_back(values[k], values[k + 1]);
        im.point3D_ids.push_back(static_cast<int64_t>(values[k + 2]));
      }
      if (!m.images.emplace(im.id, std::move(im)).second) in.Fail("an image id appears twice");
    }
  }
  {
    LineReader in(Join(root, "points3D.txt"));
    while (in.NextData(&line)) {
      std::istringstream s(line);
      ColmapPoint3D pt;
      int r, g, b;
      if (!(s >> pt.id >> pt.xyz.x() >> pt.xyz.y() >> pt.xyz.z() >> r >> g >> b >> pt.error)) {
        in.Fail("expected POINT3D_ID X Y Z R G B ERROR TRACK[]");
      }
      pt.rgb = {static_cast<uint8_t>(r), static_cast<uint8_t>(g), static_cast<uint8_t>(b)};
      std::vector<uint32_t> values;
      for (uint32_t v; s >> v;) values.push_back(v);
      if (!s.eof() || values.size() % 2 != 0) in.Fail("TRACK[] must be pairs IMAGE_ID POINT2D_IDX");
      for (size_t k = 0; k < values.size(); k += 2) pt.track.emplace_back(values[k], values[k + 1]);
      if (!m.points.emplace(pt.id, std::move(pt)).second) in.Fail("a point id appears twice");
    }
  }
  CheckReferences(m, dir);
  return m;
}

ColmapReconstruction ReadColmapModelBinary(const std::string& dir) {
  const std::filesystem::path root(dir);
  ColmapReconstruction m;
  {
    BinaryReader in(Join(root, "cameras.bin"));
    const uint64_t n = in.ReadCount("number of cameras", 24);
    for (uint64_t i = 0; i < n; ++i) {
      ColmapCamera c;
      c.id = in.Read<uint32_t>("camera id");
      c.model_id = in.Read<int32_t>("camera model");
      c.width = static_cast<int>(in.Read<uint64_t>("camera width"));
      c.height = static_cast<int>(in.Read<uint64_t>("camera height"));
      int num_params = 0;
      try {
        num_params = ColmapCameraModelNumParams(c.model_id);
      } catch (const Error& e) {
        throw Error(in.path() + ": camera " + std::to_string(c.id) + ": " + e.what());
      }
      for (int k = 0; k < num_params; ++k) c.params.push_back(in.Read<double>("camera params"));
      CheckCameraParams(c, in.path());
      m.cameras[c.id] = c;
    }
    in.ExpectEnd();
  }
  {
    BinaryReader in(Join(root, "images.bin"));
    const uint64_t n = in.ReadCount("number of images", 64);
    for (uint64_t i = 0; i < n; ++i) {
      ColmapImage im;
      im.id = in.Read<uint32_t>("image id");
      const double qw = in.Read<double>("image pose"), qx = in.Read<double>("image pose"),
                   qy = in.Read<double>("image pose"), qz = in.Read<double>("image pose");
      im.cam_from_world_q = Eigen::Quaterniond(qw, qx, qy, qz);
      for (int k = 0; k < 3; ++k) im.cam_from_world_t[k] = in.Read<double>("image pose");
      im.camera_id = in.Read<uint32_t>("image camera id");
      im.name = in.ReadString("image name");
      const uint64_t np = in.ReadCount("number of 2D points", 24);
      im.points2D.reserve(np);
      im.point3D_ids.reserve(np);
      for (uint64_t k = 0; k < np; ++k) {
        const double x = in.Read<double>("2D point"), y = in.Read<double>("2D point");
        const uint64_t id = in.Read<uint64_t>("2D point's 3D point id");
        im.points2D.emplace_back(x, y);
        im.point3D_ids.push_back(
            id == std::numeric_limits<uint64_t>::max() ? -1 : static_cast<int64_t>(id));
      }
      m.images[im.id] = std::move(im);
    }
    in.ExpectEnd();
  }
  {
    BinaryReader in(Join(root, "points3D.bin"));
    const uint64_t n = in.ReadCount("number of points", 43);
    for (uint64_t i = 0; i < n; ++i) {
      ColmapPoint3D pt;
      pt.id = in.Read<uint64_t>("point id");
      for (int k = 0; k < 3; ++k) pt.xyz[k] = in.Read<double>("point xyz");
      for (int k = 0; k < 3; ++k) pt.rgb[static_cast<size_t>(k)] = in.Read<uint8_t>("point colour");
      pt.error = in.Read<double>("point error");
      const uint64_t len = in.ReadCount("track length", 8);
      for (uint64_t k = 0; k < len; ++k) {
        const uint32_t image_id = in.Read<uint32_t>("track image id");
        const uint32_t idx = in.Read<uint32_t>("track 2D point index");
        pt.track.emplace_back(image_id, idx);
      }
      m.points[pt.id] = std::move(pt);
    }
    in.ExpectEnd();
  }
  CheckReferences(m, dir);
  return m;
}

void WriteColmapModelText(const ColmapReconstruction& m, const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (!std::filesystem::is_directory(dir)) throw Error(dir + ": cannot create the model folder");
  const std::filesystem::path root(dir);
  auto number = [](std::ostream& out) -> std::ostream& { return out << std::setprecision(17); };
  {
    std::ostringstream out;
    number(out);
    out << "# Camera list with one line of data per camera:\n"
        << "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
        << "# Number of cameras: " << m.cameras.size() << "\n";
    for (const auto& [id, c] : m.cameras) {
      out << id << ' ' << ColmapCameraModelName(c.model_id) << ' ' << c.width << ' ' << c.height;
      for (double v : c.params) out << ' ' << v;
      out << '\n';
    }
    WriteFileAtomic(Join(root, "cameras.txt"), out.str());
  }
  {
    size_t num_obs = 0;
    for (const auto& [id, im] : m.images) num_obs += im.points2D.size();
    std::ostringstream out;
    number(out);
    out << "# Image list with two lines of data per image:\n"
        << "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
        << "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
        << "# Number of images: " << m.images.size() << ", mean observations per image: "
        << (m.images.empty() ? 0.0 : double(num_obs) / double(m.images.size())) << "\n";
    for (const auto& [id, im] : m.images) {
      const Eigen::Quaterniond& q = im.cam_from_world_q;
      const Eigen::Vector3d& t = im.cam_from_world_t;
      out << id << ' ' << q.w() << ' ' << q.x() << ' ' << q.y() << ' ' << q.z() << ' ' << t.x()
          << ' ' << t.y() << ' ' << t.z() << ' ' << im.camera_id << ' ' << im.name << '\n';
      for (size_t k = 0; k < im.points2D.size(); ++k) {
        out << (k ? " " : "") << im.points2D[k].x() << ' ' << im.points2D[k].y() << ' '
            << im.point3D_ids[k];
      }
      out << '\n';
    }
    WriteFileAtomic(Join(root, "images.txt"), out.str());
  }
  {
    double mean_track = 0;
    for (const auto& [id, p] : m.points) mean_track += static_cast<double>(p.track.size());
    std::ostringstream out;
    number(out);
    out << "# 3D point list with one line of data per point:\n"
        << "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
        << "# Number of points: " << m.points.size() << ", mean track length: "
        << (m.points.empty() ? 0.0 : mean_track / static_cast<double>(m.points.size())) << "\n";
    for (const auto& [id, p] : m.points) {
      out << id << ' ' << p.xyz.x() << ' ' << p.xyz.y() << ' ' << p.xyz.z() << ' ' << int(p.rgb[0])
          << ' ' << int(p.rgb[1]) << ' ' << int(p.rgb[2]) << ' ' << p.error;
      for (const auto& [image_id, idx] : p.track) out << ' ' << image_id << ' ' << idx;
      out << '\n';
    }
    WriteFileAtomic(Join(root, "points3D.txt"), out.str());
  }
}

void WriteColmapRigConfig(const std::vector<ColmapRig>& rigs, const std::string& path) {
  nlohmann::json out = nlohmann::json::array();
  for (const ColmapRig& rig : rigs) {
    nlohmann::json cameras = nlohmann::json::array();
    for (const ColmapRigCamera& c : rig.cameras) {
      cameras.push_back({{"camera_id", c.camera_id},
                         {"image_prefix", c.image_prefix},
                         {"rel_tvec", {c.rel_t.x(), c.rel_t.y(), c.rel_t.z()}},
                         {"rel_qvec", {c.rel_q.w(), c.rel_q.x(), c.rel_q.y(), c.rel_q.z()}}});
    }
    out.push_back({{"ref_camera_id", rig.ref_camera_id}, {"cameras", std::move(cameras)}});
  }
  WriteFileAtomic(path, out.dump(2) + "\n");
}

}  // namespace aerograsp
