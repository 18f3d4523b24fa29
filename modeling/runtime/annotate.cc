#include "modeling/runtime/annotate.h"

#include <algorithm>

#include <cstdio>

#include <opencv2/imgproc.hpp>

namespace aerograsp {
namespace {

bool Project(const RectifiedStereo& r, const Eigen::Matrix4d& cam_from_x, const Eigen::Vector3d& p,
             cv::Point2f* out) {
  const Eigen::Vector3d q = cam_from_x.block<3, 3>(0, 0) * p + cam_from_x.block<3, 1>(0, 3);
  if (q.z() < 1e-3) return false;
  *out = cv::Point2f(static_cast<float>(r.f * q.x() / q.z() + r.cx),
                     static_cast<float>(r.f * q.y() / q.z() + r.cy));
  return true;
}

}  // namespace

void DrawDetection(const Detection& d, const Model& model, const RectifiedStereo& rectified,
                   cv::Mat* image, const AnnotateOptions& options) {
  if (image->channels() == 1) cv::cvtColor(*image, *image, cv::COLOR_GRAY2BGR);
  const cv::Scalar white(255, 255, 255), green(0, 200, 0);
  for (size_t i = 0; i < d.candidate_px.size(); ++i) {
    const float size = i < d.candidate_size.size() ? d.candidate_size[i] : 7.f;
    // Thin and small, as in the paper's Figure 6: the object must stay visible under them.
    const int radius = std::clamp(static_cast<int>(size / 10.f), 2, 6);
    cv::circle(*image, d.candidate_px[i], radius, white, 1, cv::LINE_AA);
  }
  for (const auto& p : d.inlier_px) cv::circle(*image, p, 5, green, 3, cv::LINE_AA);
  cv::rectangle(*image, d.window, green, 2);
  char caption[160];
  if (d.found) {
    const Eigen::Matrix4d& T = d.left_rect_from_object;
    cv::Point2f o, a;
    if (Project(rectified, T, Eigen::Vector3d::Zero(), &o)) {
      const cv::Scalar colours[3] = {{0, 0, 255}, {0, 255, 0}, {255, 0, 0}};
      for (int k = 0; k < 3; ++k) {
        if (Project(rectified, T, options.axis_length_m * Eigen::Vector3d::Unit(k), &a)) {
          cv::arrowedLine(*image, o, a, colours[k], 2, cv::LINE_AA, 0, 0.15);
        }
      }
    }
    for (const Grasp& g : model.grasps) {
      cv::Point2f p, pre, c0, c1;
      const Eigen::Vector3d centre = g.position_in_object;
      const Eigen::Vector3d stand_off = centre - g.approach_distance_m * g.approach_in_object;
      const Eigen::Vector3d half = 0.5 * g.opening_width_m * g.closing_in_object;
      if (!Project(rectified, T, centre, &p)) continue;
      if (Project(rectified, T, stand_off, &pre)) {
        cv::arrowedLine(*image, pre, p, cv::Scalar(0, 255, 255), 2, cv::LINE_AA, 0, 0.1);
      }
      if (Project(rectified, T, centre - half, &c0) && Project(rectified, T, centre + half, &c1)) {
        cv::line(*image, c0, c1, cv::Scalar(255, 0, 255), 3, cv::LINE_AA);
      }
    }
    const Eigen::Vector3d t = d.camera_from_object.block<3, 1>(0, 3);
    std::snprintf(caption, sizeof(caption),
                  "%s: found%s, %d inliers (%d stereo), t = (%.3f, %.3f, %.3f) m", d.model.c_str(),
                  d.left_only    ? " (left-only)"
                  : d.right_only ? " (right-only)"
                                 : "",
                  d.inliers, d.stereo_inliers, t.x(), t.y(), t.z());
  } else {
    std::snprintf(caption, sizeof(caption), "%s: not found (%d matches)", d.model.c_str(),
                  d.matches);
  }
  const cv::Point at(d.window.x + 4, std::max(16, d.window.y - 6));
  cv::putText(*image, caption, at, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 3,
              cv::LINE_AA);
  cv::putText(*image, caption, at, cv::FONT_HERSHEY_SIMPLEX, 0.5, d.found ? green : white, 1,
              cv::LINE_AA);
}

}  // namespace aerograsp
