#include "io/model_export.h"

#include <sstream>

#include "io/cbor.h"
#include "io/model_fields.h"
#include "io/model_io.h"
#include "io/options.h"

namespace aerograsp {

using json = nlohmann::json;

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
