#include "io/model_fields.h"

#include <cstring>

namespace aerograsp {

using json = nlohmann::json;

json Vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

json RowMajor(const Eigen::MatrixXd& m) {
  json a = json::array();
  for (int r = 0; r < m.rows(); ++r) {
    for (int c = 0; c < m.cols(); ++c) a.push_back(m(r, c));
  }
  return a;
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
          {"cam_from_object", RowMajor(v.left_rect_from_object.topRows<3>())},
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

}  // namespace aerograsp
