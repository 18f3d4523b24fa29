// Grasps on a model: the parallel gripper's geometry, editing a model's grasp list, reachability
// by the drone's arm, and automatic grasp suggestions (what the paper leaves to future work).
// No Qt and no VTK: the studio and `aerograsp grasp` both call this.
//
// Frames. Everything is in the object frame of io/model.h (origin at the centre of the object's
// base on its support plane, z up), except the gripper geometry, which is in the grasp frame of
// io/model.h's Grasp: z = approach axis (the direction the gripper moves towards the object),
// x = closing axis (the fingers close along it), y = z x x, origin = the centre between the
// fingertips. The fingers reach from the fingertips back along -z; the palm sits behind them.
//
// Suggestions (SuggestGrasps), for a parallel gripper of maximum opening W and friction
// coefficient mu:
//   1. contact candidates: the model points thinned on a voxel grid (`voxel_m`), each with a
//      normal from the PCA of its neighbours within `normal_radius_m` in the FULL point set (the
//      eigenvector of the smallest eigenvalue), oriented outwards: away from the object's centre
//      (the centre of its bounding box);
//   2. antipodal pairs (a, b) with d = (p_b - p_a) / |p_b - p_a|, min_width <= |p_b - p_a| <=
//      W - 2 * finger_clearance: the finger at a pushes along +d, the one at b along -d, and each
//      push must lie inside the contact's friction cone around its inward normal:
//        angle(d, -n_a) <= atan(mu)  and  angle(-d, -n_b) <= atan(mu);
//   2b. pad contacts (`pad_contacts`), for models with few points on some faces: a contact a on
//      a flat neighbourhood (PCA surface variation <= `max_surface_variation`) is pressed by a
//      flat finger pad along d = -n_a; the other pad meets the far side wherever the object first
//      reaches it inside the pad's sweep (finger_width across, finger_length back from the
//      fingertip level), a face or an edge alike. Each side is the mean of the swept points
//      within `contact_depth_m` of the outermost one; width = their distance along d. Rejected
//      when something in the sweep lies in front of a, when the object reaches farther just
//      beside the pad (the sweep missed the far side), or when the line between the contacts
//      leaves the friction cone around d (both pad normals are +-d);
//   3. the grasp: position = the contacts' midpoint (pad contacts: fingertips at the deeper
//      contact), closing axis = d, approach axis = the straight-down direction (-z) made
//      perpendicular to d (horizontal and towards the object's centre when d is vertical);
//      opening = width + 2 * finger_clearance;
//   4. rejected when any corner of the gripper boxes (GripperBoxes) lies below the support plane
//      plus `plane_clearance_m`, or when it is out of the arm's reach (only when a
//      camera_from_object pose is given);
//   5. scored in [0, 1], a weighted mean of
//        friction   1 - max(angle_a, angle_b) / atan(mu)       (centred in both friction cones)
//        width      min(1, (W - opening) / (0.25 W))            (margin to the maximum opening)
//        centre     max(0, 1 - |position - centre| / R)         (R = half the bbox diagonal)
//        approach   (1 - approach_z) / 2                         (1 = straight down from above)
//   6. ranked by score with non-maximum suppression (a candidate within `nms_distance_m` and
//      `nms_angle_deg` of a better one is dropped); the best `top` are returned.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "io/model.h"
#include "modeling/runtime/arm.h"

namespace aerograsp {

class OptionRegistry;
class Progress;

// Dimensions of the parallel gripper as drawn and as checked against the support plane.
struct GripperOptions {
  // Largest opening between the fingers, m.
  double max_opening_m = 0.12;
  // Finger length along the approach axis, m.
  double finger_length_m = 0.045;
  // Finger extent along the grasp's y axis, m.
  double finger_width_m = 0.02;
  // Finger extent along the closing axis, m.
  double finger_thickness_m = 0.01;
  // Palm extent along the approach axis, m.
  double palm_depth_m = 0.02;

  bool Check(std::string* error) const;
  void Register(OptionRegistry* registry);
};

// An axis-aligned box in the grasp frame.
struct GripperBox {
  std::string part;  // "left finger", "right finger", "palm".
  Eigen::Vector3d centre_in_grasp = Eigen::Vector3d::Zero();
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  // Extent along the grasp x, y, z axes, m.
};

// The two fingers (at +-opening/2 along x, their inner faces at the opening) and the palm (behind
// the fingers, spanning both) for `opening_m`.
std::vector<GripperBox> GripperBoxes(double opening_m, const GripperOptions& options);
// The 8 corners of every box of GripperBoxes(grasp.opening_width_m) in the object frame.
std::vector<Eigen::Vector3d> GripperCornersInObject(const Grasp& grasp,
                                                    const GripperOptions& options);

struct GraspSuggestOptions {
  // Friction coefficient between fingers and object (friction cone half-angle atan(mu)).
  double friction = 0.4;
  // Number of suggestions returned.
  int top = 5;
  // Neighbourhood radius of the normal PCA, m.
  double normal_radius_m = 0.02;
  // Fewest neighbours (the point included) for a normal.
  int min_normal_neighbors = 6;
  // Contact candidates: one point per voxel of this side, m (0 = every point).
  double voxel_m = 0.004;
  // Narrowest grasp, m.
  double min_width_m = 0.01;
  // Free space added on each side of the object: opening = width + 2 * this, m.
  double finger_clearance_m = 0.005;
  // The gripper must stay this far above the support plane (z = 0), m.
  double plane_clearance_m = 0.003;
  // Pre-grasp stand-off written into suggested grasps, m.
  double approach_distance_m = 0.1;
  // Also make pad contacts (step 2b above).
  bool pad_contacts = true;
  // Pad contacts: largest surface variation of the contact's PCA neighbourhood (smallest
  // eigenvalue / sum of the three; 0 = a plane, 1/3 = isotropic).
  double max_surface_variation = 0.02;
  // Pad contacts: the points within this distance of the outermost one form the contact, m.
  double contact_depth_m = 0.002;
  // Score weights.
  double weight_friction = 1.0;
  double weight_width = 0.5;
  double weight_centre = 1.0;
  double weight_approach = 0.5;
  // Non-maximum suppression: a candidate this close to a better one (position, m) ...
  double nms_distance_m = 0.015;
  // ... whose closing axis is within this angle of the better one's (either sign), deg.
  double nms_angle_deg = 25;

  GripperOptions gripper;

  bool Check(std::string* error) const;
  // Registers "grasp.*" and the gripper's "gripper.*".
  void Register(OptionRegistry* registry);
};

// The score's parts, each in [0, 1].
struct GraspScore {
  double friction = 0, width = 0, centre = 0, approach = 0;
  double total = 0;  // Weighted mean of the four.
};

struct GraspSuggestion {
  Grasp grasp;  // Named "suggested-<rank>", quality = score.total.
  GraspScore score;
  Eigen::Vector3d contact_a = Eigen::Vector3d::Zero(), contact_b = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal_a = Eigen::Vector3d::Zero(), normal_b = Eigen::Vector3d::Zero();
  uint32_t point_a = 0, point_b = 0;  // Model point indices of the contacts.
  double width_m = 0;                 // |contact_b - contact_a|.
  double cone_angle_deg = 0;          // Largest of the two friction-cone angles.
  ArmSolution arm;                    // Only filled when a camera_from_object was given.
};

struct GraspSuggestResult {
  std::vector<GraspSuggestion> suggestions;  // Best first.
  int contact_candidates = 0;                // Points with a normal after thinning.
  int antipodal_pairs = 0;                   // Pairs passing the width and friction tests.
  int rejected_plane = 0;                    // ... then dropped: gripper below the support plane,
  int rejected_reach = 0;                    // ... out of the arm's reach.
  Eigen::Vector3d centre_in_object = Eigen::Vector3d::Zero();
  double seconds = 0;
};

// Outward unit normals of `points` by local PCA (see the top of this file); a zero vector where a
// point has fewer than `min_neighbors` neighbours within `radius_m`. `centre` orients them.
std::vector<Eigen::Vector3d> EstimateNormals(const std::vector<Eigen::Vector3d>& points,
                                             double radius_m, int min_neighbors,
                                             const Eigen::Vector3d& centre);
// The same, also giving each point's surface variation (smallest PCA eigenvalue / sum; 1 where
// there is no normal).
std::vector<Eigen::Vector3d> EstimateNormals(const std::vector<Eigen::Vector3d>& points,
                                             double radius_m, int min_neighbors,
                                             const Eigen::Vector3d& centre,
                                             std::vector<double>* variation);

// Suggests grasps on `model` (its points and bounding box). When `camera_from_object` is given
// (the object as the drone's camera sees it, the unrectified left camera), candidates whose
// position the arm cannot reach (SolveArmIk with `arm`) are dropped. Throws Error when the model
// has too few points (< 10) or the options fail Check(); CancelledError on cancel.
GraspSuggestResult SuggestGrasps(const Model& model, const GraspSuggestOptions& options,
                                 Progress* progress = nullptr,
                                 const Eigen::Matrix4d* camera_from_object = nullptr,
                                 const ArmOptions& arm = ArmOptions());
// The same on bare points (object frame); the centre is that of their bounding box.
GraspSuggestResult SuggestGrasps(const std::vector<Eigen::Vector3d>& points_in_object,
                                 const GraspSuggestOptions& options, Progress* progress = nullptr,
                                 const Eigen::Matrix4d* camera_from_object = nullptr,
                                 const ArmOptions& arm = ArmOptions());

// The score of any grasp (one placed, moved or turned by hand) as SuggestGrasps scores its
// candidates, on `points_in_object` with their normals (EstimateNormals with the options' radius).
// The contacts are the outermost points on each side of the grasp position along its closing
// axis that lie under a finger (within half the finger width of the closing line across it and
// half the finger length along the approach) and inside the opening. `total` is -1 when the grasp
// holds nothing: no point under one of the fingers, or a contact's normal outside the friction
// cone around the closing axis. Collisions of the open fingers with the object are not checked.
// Throws Error when the options fail Check().
GraspScore ScoreGrasp(const std::vector<Eigen::Vector3d>& points_in_object, const Grasp& grasp,
                      const GraspSuggestOptions& options);
GraspScore ScoreGrasp(const Model& model, const Grasp& grasp, const GraspSuggestOptions& options);

// Inverse kinematics of the grasp position for the object seen at `camera_from_object`:
// SolveArmIk(arm_from_camera * camera_from_object * position).
ArmSolution GraspReach(const Grasp& grasp, const Eigen::Matrix4d& camera_from_object,
                       const ArmOptions& arm);

// A grasp from user input: normalises both axes, and throws Error naming `name` when an axis is
// zero or not finite, the axes are further than 2 deg from orthogonal, or the width is not
// positive; otherwise makes the closing axis exactly orthogonal to the approach axis.
Grasp MakeGrasp(const std::string& name, const Eigen::Vector3d& position_in_object,
                const Eigen::Vector3d& approach_in_object, const Eigen::Vector3d& closing_in_object,
                double opening_width_m, double approach_distance_m = 0.1);

// Orientation edits (the studio's drag handle). Both keep the axes orthonormal and every other
// field as it is; both throw Error naming the grasp when the point gives no direction.
// The approach axis made to point from `standoff_in_object` to the grasp position; the closing
// axis turned by the same (smallest) rotation.
Grasp AimGraspApproach(const Grasp& grasp, const Eigen::Vector3d& standoff_in_object);
// The closing axis turned about the approach axis towards `point_in_object` (its component
// orthogonal to the approach axis, seen from the grasp position).
Grasp AimGraspClosing(const Grasp& grasp, const Eigen::Vector3d& point_in_object);

// Grasp list edits. Names are unique within a model.
// Index of the grasp called `name`, or -1.
int FindGrasp(const Model& model, const std::string& name);
// `base` if unused, else "<base>-2", "<base>-3", ...
std::string UniqueGraspName(const Model& model, const std::string& base);
// Validates and appends; throws Error when the name is empty or taken or the grasp is invalid.
void AddGrasp(Model* model, const Grasp& grasp);
// Removes the grasp called `name`; throws Error listing the model's grasps when there is none.
void RemoveGrasp(Model* model, const std::string& name);

}  // namespace aerograsp
