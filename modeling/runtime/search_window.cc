#include "modeling/runtime/search_window.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace aerograsp {

SearchWindow::SearchWindow(std::vector<Eigen::Vector3d> corners_in_object, const cv::Rect& full,
                           const StereoPinhole& left_rect)
    : corners_in_object_(std::move(corners_in_object)),
      full_(full),
      left_rect_(left_rect),
      window_(full) {}

void SearchWindow::Reset() {
  window_ = full_;
  min_depth_m_ = max_depth_m_ = 0;
  tracked_ = false;
  has_last_ = false;
  velocity_px_.setZero();
}

bool SearchWindow::ObjectWithinDepths(const Eigen::Matrix4d& left_rect_from_object, double z0,
                                      double z1) const {
  for (const auto& corner : corners_in_object_) {
    const double z =
        (left_rect_from_object.block<3, 3>(0, 0) * corner + left_rect_from_object.block<3, 1>(0, 3))
            .z();
    if (z < z0 || z > z1) return false;
  }
  return true;
}

void SearchWindow::Update(bool found, const Eigen::Matrix4d& left_rect_from_object, double time) {
  if (!found) {
    tracked_ = false;
    has_last_ = false;
    velocity_px_.setZero();
    return;
  }
  const Eigen::Matrix3d R = left_rect_from_object.block<3, 3>(0, 0);
  const Eigen::Vector3d t = left_rect_from_object.block<3, 1>(0, 3);
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300, z0 = 1e300, z1 = 0;
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const auto& corner : corners_in_object_) {
    const Eigen::Vector3d p = R * corner + t;
    if (p.z() < 0.02) {
      tracked_ = false;
      has_last_ = false;
      return;
    }
    z0 = std::min(z0, p.z());
    z1 = std::max(z1, p.z());
    const Eigen::Vector2d u = left_rect_.Left(p);
    x0 = std::min(x0, u.x());
    y0 = std::min(y0, u.y());
    x1 = std::max(x1, u.x());
    y1 = std::max(y1, u.y());
    centre += u / 8.0;
  }
  const double dt = time - last_time_;
  velocity_px_ = has_last_ && dt > 0 ? Eigen::Vector2d((centre - last_centre_px_) / dt)
                                     : Eigen::Vector2d::Zero();
  last_centre_px_ = centre;
  last_time_ = time;
  has_last_ = true;
  tracked_ = true;
  box_x0_ = x0, box_y0_ = y0, box_x1_ = x1, box_y1_ = y1, box_z0_ = z0, box_z1_ = z1;
}

void SearchWindow::Predict(double time, const DetectorOptions& options) {
  min_depth_m_ = max_depth_m_ = 0;
  window_ = full_;
  if (!tracked_) return;
  // The image motion since the last detection (constant velocity): over one frame of an evenly
  // spaced stream the motion between the last two detections, further over a gap.
  const Eigen::Vector2d motion_px = velocity_px_ * (time - last_time_);
  double x0 = box_x0_, y0 = box_y0_, x1 = box_x1_, y1 = box_y1_;
  if (options.predict_motion) {
    x0 += motion_px.x();
    x1 += motion_px.x();
    y0 += motion_px.y();
    y1 += motion_px.y();
  }
  const double margin = options.window_margin_px +
                        options.window_margin_ratio * std::max(x1 - x0, y1 - y0) +
                        options.window_motion_gain * motion_px.norm();
  x0 -= margin;
  y0 -= margin;
  x1 += margin;
  y1 += margin;
  const double min_side = options.window_min_px;
  if (x1 - x0 < min_side) {
    const double c = 0.5 * (x0 + x1);
    x0 = c - 0.5 * min_side;
    x1 = c + 0.5 * min_side;
  }
  if (y1 - y0 < min_side) {
    const double c = 0.5 * (y0 + y1);
    y0 = c - 0.5 * min_side;
    y1 = c + 0.5 * min_side;
  }
  const cv::Rect window(cv::Point(static_cast<int>(std::floor(std::max(x0, -1e6))),
                                  static_cast<int>(std::floor(std::max(y0, -1e6)))),
                        cv::Point(static_cast<int>(std::ceil(std::min(x1, 1e6))),
                                  static_cast<int>(std::ceil(std::min(y1, 1e6)))));
  window_ = window & full_;
  if (window_.width < 8 || window_.height < 8) window_ = full_;
  if (options.window_depth_ratio > 0 && window_ != full_) {
    min_depth_m_ = box_z0_ / (1 + options.window_depth_ratio);
    max_depth_m_ = box_z1_ * (1 + options.window_depth_ratio);
  }
}

}  // namespace aerograsp
