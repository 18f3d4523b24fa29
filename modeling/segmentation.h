// Separating the object from its background, and setting the object frame.
//
// Automatic mode (the default): the up direction comes from the support plane when one is found
// among the points and otherwise from the orbit of the modeling cameras; points on or below the
// support plane, far from the orbit's centre, or outside the largest 3D cluster near that centre
// are removed. A crop box (object frame) can be set by hand instead or on top.
//
// The support plane: the plane with the most points within `plane_threshold_m` whose normal lies
// near the starting up direction and below which few points lie (at most 3 % of all and a quarter
// of those on it; a plane through the object leaves a whole part of it below). Its points must be
// at least `min_plane_fraction` of all (`min_plane_fraction_moving` when the views do not orbit:
// a board turned by hand with the object holds few). RANSAC draws its planes from all points, and
// then from the lowest layer of points along the up direction and along the normal of the largest
// plane (a box's top is parallel to what it stands on), which finds a support holding a few
// percent of the points where drawing from all points would not.
//
// The object frame: origin at the centre of the object's base on the support plane, z up the
// plane normal, x along the long side of the footprint's smallest rectangle (the footprint taken
// between its 1st and 99th percentiles, so that stray points do not turn it).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "modeling/geometry.h"

namespace aerograsp {

class OptionRegistry;

// "auto" (plane removal + clustering), "plane" (plane removal only), "crop" (crop box only),
// "none".
enum class SegmentMode { kAuto, kPlane, kCrop, kNone };
inline const std::vector<std::string>& ChoiceNames(SegmentMode) {
  static const std::vector<std::string> names{"auto", "plane", "crop", "none"};
  return names;
}

struct SegmentOptions {
  SegmentMode mode = SegmentMode::kAuto;
  // Support plane inlier distance, m.
  double plane_threshold_m = 0.003;
  // Fewest points (fraction of all) on a plane for it to count as the support plane.
  double min_plane_fraction = 0.08;
  // The same when the views do not orbit (an object turned before a still rig): its support moves
  // with it and is often weakly textured (a wooden board), and the object's faces hold most points.
  double min_plane_fraction_moving = 0.02;
  // Points closer than this are in one cluster, m.
  double cluster_radius_m = 0.025;
  // Points farther than this fraction of the orbit radius from the orbit axis are background.
  double max_axis_distance_fraction = 0.6;
  // Hand-set crop box in the object frame, "xmin,ymin,zmin,xmax,ymax,zmax" in metres (empty =
  // none).
  std::string crop_box;

  bool Check(std::string* error) const;
  void Register(OptionRegistry* registry);
};

struct SegmentationResult {
  std::vector<char> keep;  // Per input point.
  Rigid3 object_from_world = Rigid3::Identity();
  bool plane_found = false;
  int plane_inliers = 0;
  int num_kept = 0;
  Eigen::Vector3d bbox_min_in_object = Eigen::Vector3d::Zero();
  Eigen::Vector3d bbox_max_in_object = Eigen::Vector3d::Zero();
  std::string up_source;  // "support plane" or "camera orbit".
};

// `left_rect_from_world` are the modeling cameras (rectified left, OpenCV axes). `cameras_orbit`
// false (views along a short arc, or an object turned before a still rig): "up" starts from the
// images' mean up direction (an upright rig) instead of the orbit's axis, the support plane may be
// tilted up to 75 deg from it with the cameras above it, and there is no orbit-axis distance test
// (the plane and the largest cluster decide).
SegmentationResult SegmentObject(const std::vector<Eigen::Vector3d>& point_in_world,
                                 const std::vector<Rigid3>& left_rect_from_world,
                                 const SegmentOptions& options, bool cameras_orbit = true);

// The extent of points in the object frame (the model's bounding box): their minimum and maximum,
// with the base at z = 0 or below. In the "auto" mode a lone point (no other within
// `cluster_radius_m`, as when the points that linked it to the object's cluster were dropped for
// their reprojection error) does not stretch it. For Eigen::Vector3d and Eigen::Vector3f points.
template <typename Vec>
void ObjectExtent(const std::vector<Vec>& points_in_object, const SegmentOptions& options,
                  Eigen::Vector3d* lo, Eigen::Vector3d* hi);

}  // namespace aerograsp
