// Ground truth of a rendered capture (gt.json from `aerograsp synth`), to score detections
// (`aerograsp detect --ground-truth`).
#pragma once

#include <istream>
#include <map>
#include <string>

#include <Eigen/Geometry>

namespace aerograsp {

struct GroundTruth {
  struct Frame {
    Eigen::Matrix4d left_from_object = Eigen::Matrix4d::Identity();
    bool present = false;
    bool occluded = false;  // Part of the object hidden behind an occluder (`random` captures).
  };
  std::map<std::string, Frame> frames;
  Eigen::Vector3d centre_in_object = Eigen::Vector3d::Zero();  // Centre of the object's box.
};

// A detected pose against one frame's ground truth, as `detect --ground-truth` scores it.
struct PoseError {
  double centre_m = 0;      // Distance of the detected centre of the object's box from the true, m.
  double rotation_deg = 0;  // RotationErrorDeg (app/pose_error.h) of the two rotations, deg.
};
PoseError ScorePose(const GroundTruth& gt, const GroundTruth::Frame& frame,
                    const Eigen::Matrix4d& camera_from_object);

// Reads gt.json. Throws Error naming `path` when it cannot be opened or is not a ground truth, and
// naming the frame when a pose is not rigid (a rotation and a translation) or a frame is listed
// twice.
GroundTruth ReadGroundTruth(const std::string& path);
// The same from a stream; `source` names the data in messages.
GroundTruth ParseGroundTruth(std::istream& in, const std::string& source);

}  // namespace aerograsp
