// The aerograsp model: what the drone loads to find an object and grasp it.
//
// Frames: `object` is the object frame (origin at the centre of the object's base on its support
// plane, z up the plane normal, x along the main horizontal axis). `cam` is a modeling camera, the
// rectified left camera of the capture. All lengths are metres.
//
// The file format (CBOR, versioned) is in io/model_io.h and docs/model-format.md.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "io/calibration.h"

namespace aerograsp {

// A grasp for a parallel gripper, as robotics grasp messages describe one.
// The gripper frame has z = approach axis (the direction the gripper moves to reach the object),
// x = closing axis (the direction the fingers close along), y = z x x.
struct Grasp {
  std::string name;
  Eigen::Vector3d position_in_object = Eigen::Vector3d::Zero();  // Centre between the fingertips.
  Eigen::Vector3d approach_in_object = Eigen::Vector3d(0, 0, -1);
  Eigen::Vector3d closing_in_object = Eigen::Vector3d(1, 0, 0);
  double opening_width_m = 0.08;     // Gripper opening before closing.
  double approach_distance_m = 0.1;  // Pre-grasp stand-off along -approach.
  double quality = -1.0;             // In [0, 1]; negative = not scored.

  // 4x4 pose of the gripper frame in the object frame (columns x, y, z, position).
  Eigen::Matrix4d ObjectFromGrasp() const;
  // Throws Error naming the grasp unless both axes are unit vectors (within kAxisTolerance),
  // orthogonal (|dot| within kAxisTolerance), the position is finite, the opening width is
  // positive, the approach distance is not negative and the quality is at most 1. The name must
  // pass TextProblem(name, Model::kMaxNameBytes) (io/text.h) and not be empty.
  void Validate() const;
  static constexpr double kAxisTolerance = 1e-3;
};

// The feature type used to build the model; the detector must compute the same one.
struct FeatureConfig {
  std::string detector = "orb";  // Factory name, see modeling/features/features.h.
  std::string descriptor = "orb";
  nlohmann::json parameters = nlohmann::json::object();  // Detector/descriptor parameters.
};

// The rectified modeling camera.
struct PinholeCamera {
  int width = 0, height = 0;
  double f = 0, cx = 0, cy = 0;
  double baseline_m = 0;
};

struct ModelingView {
  std::string name;        // Frame name in the capture ("000012.png").
  std::string left_image;  // Image paths relative to the capture ("left/000012.png").
  std::string right_image;
  // Pose of the rectified left camera of this frame (stored under the key `cam_from_object` in
  // the .agm and JSON export; frames in docs/frames.md).
  Eigen::Matrix4d left_rect_from_object = Eigen::Matrix4d::Identity();
  int num_observations = 0;
  double mean_reprojection_error_px = 0;
};

// One 2D observation of a model point in a modeling view, in rectified pixel coordinates (OpenCV
// convention: the centre of the top-left pixel is (0, 0)).
struct Observation {
  uint32_t point = 0;
  uint32_t view = 0;
  uint8_t camera = 0;  // 0 = left, 1 = right.
  float x = 0, y = 0;
};

struct Model {
  static constexpr uint32_t kFormatVersion = 1;

  // Plausibility bounds that Validate (so every reader and writer) enforces.
  static constexpr size_t kMaxNameBytes = 256;   // Object, grasp, view and feature names.
  static constexpr size_t kMaxPathBytes = 4096;  // Image paths, capture path, calibration source.
  static constexpr size_t kMaxGrasps = 10000;
  static constexpr size_t kMaxViews = 100000;
  static constexpr double kMaxPointDistanceM = 100;  // From the object origin.
  static constexpr double kMaxBaselineM = 10;        // Exclusive; the baseline must be > 0.
  static constexpr int kMaxImageSize = 65536;        // Width and height, modeling and capture.

  std::string name;  // Object name (defaults to the capture folder's name).
  FeatureConfig features;

  // Per point.
  std::vector<Eigen::Vector3f> points_in_object;
  std::vector<std::array<uint8_t, 3>> colors;  // RGB.
  std::vector<uint32_t> observation_counts;
  // Each point's largest position standard deviation (the principal axis of its covariance from
  // the bundle adjustment, poses held fixed), metres. Empty in models built before it was stored.
  std::vector<float> point_sigma_m;

  // Descriptors, one per row (CV_8U for binary descriptors, CV_32F otherwise); a point may have
  // several (views that differ a lot). descriptor_point[row] is the point the row belongs to.
  cv::Mat descriptors;
  std::vector<uint32_t> descriptor_point;

  PinholeCamera camera;  // The rectified modeling camera (both images share it).
  // The modeling capture's calibration and its rectification, so that views and observations can
  // be mapped back to the original images (COLMAP export).
  StereoCalibration calibration;
  Eigen::Matrix3d left_rect_from_left_R = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d right_rect_from_right_R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d bbox_min_in_object = Eigen::Vector3d::Zero();
  Eigen::Vector3d bbox_max_in_object = Eigen::Vector3d::Zero();

  std::vector<Grasp> grasps;
  std::vector<ModelingView> views;
  std::vector<Observation> observations;  // Optional (quality checks, COLMAP export).

  nlohmann::json statistics = nlohmann::json::object();     // Build summary numbers.
  nlohmann::json build_options = nlohmann::json::object();  // Options used (registry JSON).
  std::string tool_version;
  std::string capture_path;
  std::string created_utc;  // ISO 8601.

  size_t num_points() const { return points_in_object.size(); }
  // Throws Error when sizes/counts are inconsistent (what a reader must never accept): per-point
  // arrays of different lengths, descriptors that are not one CV_8UC1/CV_32FC1 row per entry of
  // descriptor_point, indices out of range (descriptor_point < points, observation point/view/
  // camera), non-finite numbers, an inverted bounding box, poses or rectification rotations that
  // are not rigid, invalid grasps (Grasp::Validate), a missing camera while views or observations
  // exist, and a calibration that fails StereoCalibration::Validate (when one is set).
  // It also refuses implausible content: names and strings that fail TextProblem (io/text.h;
  // kMaxNameBytes for names, versions and dates, kMaxPathBytes for paths), duplicate or more than
  // kMaxGrasps grasps, more than kMaxViews views, points farther than kMaxPointDistanceM, a
  // baseline outside (0, kMaxBaselineM), image sizes outside [1, kMaxImageSize], and descriptors
  // whose type or width does not match a known descriptor name (ExpectedDescriptor). Messages
  // name the field ("model 'box': grasps[2].name: ..."); the work is linear in the model's size.
  void Validate() const;
};

// The descriptor matrix a built-in descriptor produces (modeling/features/features.cc; kept here
// because io/ does not depend on modeling/): ORB 32 bytes, BRISK 64 bytes, AKAZE (MLDB) 61
// bytes, BRIEF 32 bytes (CV_8U), SIFT 128, SURF and SURF upright 64, DAISY 200 values (CV_32F).
// False for a name it does not know (a descriptor registered at run time).
struct DescriptorShape {
  int depth;  // CV_8U or CV_32F.
  int cols;
};
bool ExpectedDescriptor(const std::string& descriptor_name, DescriptorShape* shape);

}  // namespace aerograsp
