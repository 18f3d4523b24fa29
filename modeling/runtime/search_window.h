// The moving search window of one model (paper Algorithm 2; internal to aerograsp_runtime, not
// installed). After a detection the next frame is searched only around where the object was: the
// model's bounding box projected into the rectified left image under left_rect_from_object, plus
// a margin (fixed, a fraction of the box's size, and a multiple of the image motion), optionally
// shifted by the predicted motion (the box centre's image velocity between the last two
// detections times the time since the last one), and only over the box's depth range widened by
// `window_depth_ratio`. Without a detection in the last frame the window is the whole frame.
//
// Use per frame: Predict(t, options) before the search, Update(found, pose, t) after it.
// Pixels are rectified left pixels, depths metres along the rectified left camera's z.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "modeling/runtime/detector_options.h"
#include "modeling/runtime/pose_solvers.h"

namespace aerograsp {

class SearchWindow {
 public:
  SearchWindow() = default;
  // `corners_in_object`: the eight corners of the model's bounding box; `full`: the whole
  // rectified image; `left_rect`: the rectified rig (its Left() projection is used).
  SearchWindow(std::vector<Eigen::Vector3d> corners_in_object, const cv::Rect& full,
               const StereoPinhole& left_rect);

  // Forgets the last detection and motion: the next window is the whole frame.
  void Reset();
  // The window and depth range of a frame at time t (any increasing clock; the detector's
  // untimed calls count frames), from the state Update left.
  void Predict(double t, const DetectorOptions& options);
  // After the frame at time t: `found` with its pose left_rect_from_object, or lost. A pose that
  // puts a box corner nearer than 2 cm (or behind the camera) counts as lost.
  void Update(bool found, const Eigen::Matrix4d& left_rect_from_object, double t);

  // The current window (the whole frame when not tracked) and its depth range (both 0: the stereo
  // depth limits, i.e. no band).
  const cv::Rect& window() const { return window_; }
  double min_depth_m() const { return min_depth_m_; }
  double max_depth_m() const { return max_depth_m_; }
  // The last frame found the object (the next window is not necessarily the whole frame).
  bool tracked() const { return tracked_; }
  // Image velocity of the box centre, rectified left px per time unit (0 until two detections in
  // a row).
  const Eigen::Vector2d& velocity_px() const { return velocity_px_; }
  // Whether every corner of the bounding box lies between depths z0 and z1 under the pose.
  bool ObjectWithinDepths(const Eigen::Matrix4d& left_rect_from_object, double z0, double z1) const;

 private:
  std::vector<Eigen::Vector3d> corners_in_object_;
  cv::Rect full_;
  StereoPinhole left_rect_;
  // The window and depth range of the current frame (Predict).
  cv::Rect window_;
  double min_depth_m_ = 0, max_depth_m_ = 0;
  // From the last detection (Update): the projected box, its depths, its time and the image
  // velocity of its centre (from the detection before it).
  bool tracked_ = false;
  double box_x0_ = 0, box_y0_ = 0, box_x1_ = 0, box_y1_ = 0, box_z0_ = 0, box_z1_ = 0;
  bool has_last_ = false;
  double last_time_ = 0;
  Eigen::Vector2d last_centre_px_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d velocity_px_ = Eigen::Vector2d::Zero();
};

}  // namespace aerograsp
