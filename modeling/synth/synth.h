// Rendered stereo test captures with known ground truth.
//
// The accuracy of every later stage can only be measured where the truth is known, so aerograsp
// renders its own captures (in the spirit of COLMAP's synthetic scenes): a ray caster images a
// textured object standing on a floor with a ZED-like stereo rig (about 120 mm baseline, a slight
// rotation between the cameras, radial-tangential distortion, each camera its own intrinsics).
//
// Frames. The object frame is the world frame of the scene and the convention of the whole
// project:
//   - origin at the centre of the object's base, on the support plane; the floor is z = 0,
//   - z up the plane normal,
//   - x along the object's main (longest) horizontal axis.
// Camera poses are `left_from_object` (a 4x4 rigid transform taking point_in_object to
// point_in_left) for the UNRECTIFIED left camera of the calibration, OpenCV camera axes (x right,
// y down, z forward). The right camera follows from the calibration:
//   point_in_right = right_from_left_R * point_in_left + right_from_left_t.
// The room frame holds what stands still (floor, distractors, the mover's path). It is the object
// frame for every kind except turntable, where the object turns in it: the room's origin is then
// on the floor at the turntable's axis, z up, the object frame is `room_from_object` of each frame
// (its origin on the disc's top, kSynthDiscThicknessM above the floor, the object's support plane)
// and the rig's fixed pose is `left_from_room`.
//
// Image formation. Each pixel averages `samples_per_axis`^2 jittered rays (a rotated grid for 2x2)
// whose directions are the exact inverse of OpenCV's distortion model, so a point projected with
// cv::projectPoints and the calibration lands where it is rendered. Surfaces are Lambertian under
// one directional light plus ambient (faces of a box differ in brightness); textures are real
// photographs sampled bilinearly from a mip-map pyramid with the level chosen from each ray's
// footprint (no aliasing at a distance); the exposure varies per frame; Gaussian sensor noise is
// added last. Everything is a function of the options and the seed: the same options give the
// same bytes.
//
// Kinds of capture:
//   model     an orbit (default 48 frames over 360 deg, radius 0.5 m, elevation 35 deg) looking at
//             the object's centre, on a plain (uniform colour) table: features come from the
//             object only. This is what the modeling stage consumes.
//   random    independent views 0.3-1.0 m from the object on a textured floor with distractor
//             boxes; about 20% of the frames have an occluder card in front of the object hiding
//             20-40% of it, about 15% have no object at all (it is removed from the scene).
//   approach  a smooth descent from 1.0 m to 0.3 m towards the object with a slight lateral sway,
//             textured floor and distractors: what the drone sees while it approaches.
//   turntable a FIXED rig (orbit_radius_m from the object's centre, elevation_deg) looks at the
//             object standing on a textured turntable disc (radius 0.14 m, 15 mm thick) on the
//             textured floor; disc and object turn together about the vertical axis through the
//             object's base centre (default 48 frames over orbit_span_deg, clockwise seen from
//             above, so frame i sees the object from the azimuth of model's frame i). The room
//             (floor, `distractors` boxes around the disc, each inside the left image and never
//             between the rig and the object) stands still relative to the rig, so most
//             features do not move with the object; a textured "hand" box
//             (kSynthMover) moves on its own along a curve into the view towards the disc and
//             out again in frames 30-65% of the capture, hiding at most a little of the object.
//             synth.turntable_room_dominates puts the rig 2.4 x orbit_radius_m away (1.2 m) with
//             twice the distractors, spread wider: the object is small and the static room fills
//             almost the whole image (the modeling stage must refuse it).
//
// Objects: `box` (0.16 x 0.10 x 0.07 m, a different photograph on each face), `can` (a cylinder of
// radius 0.033 m and height 0.12 m wrapped in an unwrapped can label), `plainbox` (the box's
// geometry, plain white: the modeling stage must refuse it for lack of texture).
//
// Textures are read by file name from `SynthOptions::textures` or, when that is empty, from
// samples/textures of the source tree (CC0 / public-domain photographs, see SOURCE.md there) and,
// for the can label only, from ../shared/data/textures. Every kind but the can needs only the
// four photographs of samples/textures (turntable: the disc is the brick photograph, tinted like
// wood planks, the hand a crop of the grass photograph tinted like skin).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "io/calibration.h"

namespace aerograsp {

class OptionRegistry;
class Progress;

// What is rendered (see the top of this file): an orbit over a plain table ("model"), random
// views ("random"), an approach ("approach"), or a fixed rig before a turntable ("turntable").
enum class SynthKind { kModel, kRandom, kApproach, kTurntable };
inline const std::vector<std::string>& ChoiceNames(SynthKind) {
  static const std::vector<std::string> names{"model", "random", "approach", "turntable"};
  return names;
}
// The object: a textured box ("box"), a can ("can"), or a box with untextured faces
// ("plainbox").
enum class SynthObjectKind { kBox, kCan, kPlainBox };
inline const std::vector<std::string>& ChoiceNames(SynthObjectKind) {
  static const std::vector<std::string> names{"box", "can", "plainbox"};
  return names;
}
// Image file format of written captures.
enum class ImageFormat { kPng, kJpg };
inline const std::vector<std::string>& ChoiceNames(ImageFormat) {
  static const std::vector<std::string> names{"png", "jpg"};
  return names;
}

struct SynthOptions {
  // What to render (registered as synth.kind, synth.object, synth.frames, synth.width,
  // synth.height and synth.seed; `aerograsp synth` has the shortcut flags --kind, --object,
  // --frames, --size WIDTHxHEIGHT and --seed).
  SynthKind kind = SynthKind::kModel;
  SynthObjectKind object = SynthObjectKind::kBox;
  int frames = 0;    // Number of stereo frames; 0 = the kind's default (48/40/30/48).
  int width = 1280;  // Image size of both cameras, px.
  int height = 720;
  int seed = 1;  // Seeds the scene, the poses, the exposure and the noise.

  // Rig (registered as synth.*).
  double focal_px = 700;  // Left camera focal length at a 1280 px wide image (scales with width).
  double baseline_m = 0.12;       // Distance between the camera centres, m.
  double rig_rotation_deg = 0.4;  // Rotation between the two cameras, deg.
  double distortion_k1 = -0.17;  // Radial distortion k1 of the left camera (right: slightly other).
  // Views.
  double orbit_radius_m = 0.5;  // model/turntable: left camera distance to the object centre, m.
  double elevation_deg = 35;    // model/turntable: elevation of the camera above the floor, deg.
  double orbit_span_deg = 360;  // model: azimuth of the orbit; turntable: angle it turns, deg.
  double min_distance_m = 0.3;  // random/approach: nearest camera distance to the object, m.
  double max_distance_m = 1.0;  // random/approach: farthest camera distance to the object, m.
  double occluded_ratio = 0.2;  // random: fraction of frames with an occluder in front.
  double absent_ratio = 0.15;   // random: fraction of frames without the object.
  int distractors = 4;          // random/approach/turntable: distractor boxes on the floor.
  // turntable: the rig 2.4x farther away, twice the distractors: the static room fills the image.
  bool turntable_room_dominates = false;
  // Image formation.
  int samples_per_axis = 2;         // Anti-aliasing: rays per pixel = samples_per_axis^2.
  double noise_sigma = 2.0;         // Gaussian sensor noise, grey levels (0-255).
  double exposure_jitter = 0.12;    // Std. dev. of the per-frame log exposure.
  double light_elevation_deg = 55;  // Elevation of the directional light, deg.
  double light_azimuth_deg = 30;    // Azimuth of the directional light, deg.
  double ambient = 0.35;            // Ambient light level (directional light adds up to 0.75).
  std::string textures;             // Folder with the texture photographs ("" = search, see above).
  ImageFormat format = ImageFormat::kPng;  // Image file format of written captures.
  int jpeg_quality = 90;                   // JPEG quality when format is jpg.

  // Frames the kind renders when `frames` is 0.
  int FrameCount() const;

  bool Check(std::string* error) const;
  void Register(OptionRegistry* registry);
};

// The object's geometry in the object frame (see the top of this file).
struct SynthObject {
  SynthObjectKind kind = SynthObjectKind::kBox;
  Eigen::Vector3d size_m = Eigen::Vector3d(0.16, 0.10, 0.07);  // Box: extent along x, y, z.
  double radius_m = 0.033;                                     // Can only.
  double height_m = 0.12;                                      // Can only.

  bool IsBox() const { return kind != SynthObjectKind::kCan; }
  double Height() const { return IsBox() ? size_m.z() : height_m; }
  // The centre of the object's bounding box (what the cameras look at).
  Eigen::Vector3d Centre() const { return Eigen::Vector3d(0, 0, 0.5 * Height()); }
  // Radius of the sphere around Centre() that holds the whole object.
  double BoundingRadius() const;
};

SynthObject MakeSynthObject(SynthObjectKind kind);

// Unsigned Euclidean distance from a point to the object's closed surface (box: six faces; can:
// side, top and bottom disc). Zero on the surface; points inside get the distance to the nearest
// face. Used by tests to measure how far triangulated points lie from the truth.
double DistanceToObjectSurface(const SynthObject& object, const Eigen::Vector3d& point_in_object);

// Box: its 8 corners (bottom four first, counter-clockwise seen from above, starting at
// (-x, -y)). Can: 8 points on the bottom rim then 8 on the top rim, every 45 deg from +x.
std::vector<Eigen::Vector3d> ObjectCorners(const SynthObject& object);

// The turntable disc (kind turntable): a cylinder under the object, its top the object's base.
constexpr double kSynthDiscRadiusM = 0.14;
constexpr double kSynthDiscThicknessM = 0.015;

// An oriented textured box of the scene other than the object (a distractor, the occluder, the
// mover).
struct SynthBox {
  // Box frame: at its centre. Posed in the ROOM frame (see the top of this file), which is the
  // object frame for every kind but turntable.
  Eigen::Isometry3d object_from_box = Eigen::Isometry3d::Identity();
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();
  int texture = 0;  // Index into the renderer's texture set.
};

// Ground truth of one stereo frame.
struct SynthFrameTruth {
  int index = 0;
  std::string name;  // Image file name, "000012.png" (or .jpg).
  Eigen::Isometry3d left_from_object = Eigen::Isometry3d::Identity();
  bool object_present = true;
  bool occluded = false;  // An occluder card is placed between the camera and the object.
  // Fraction of the object's left-image silhouette (what it covers when nothing else is in the
  // way) hidden by other scene parts (the occluder, rarely a distractor). 0 when absent.
  double occluded_fraction = 0;
  int object_pixels = 0;  // Left-image pixels whose first ray sees the object.
  SynthBox occluder;      // Valid when `occluded`.
  double exposure = 1;    // Exposure factor of the frame.
  // Where the object stands in the room (turntable: turned about z and lifted onto the disc; other
  // kinds: identity, the room is the object frame). left_from_room = left_from_object *
  // room_from_object^-1 is the same for every turntable frame.
  Eigen::Isometry3d room_from_object = Eigen::Isometry3d::Identity();
  bool mover_present = false;  // turntable: the independently moving "hand" box is in the scene.
  SynthBox mover;              // Valid when `mover_present`, posed in the room frame.
};

// Per-pixel label of what a pixel shows (majority of its rays).
enum SynthLabel : uint8_t {
  kSynthBackground = 0,  // Nothing (above the horizon).
  kSynthFloor = 1,
  kSynthObject = 2,
  kSynthDistractor = 3,
  kSynthOccluder = 4,
  kSynthSupport = 5,  // The turntable disc (turns with the object).
  kSynthMover = 6,    // The turntable kind's independently moving "hand".
};

struct SynthStereoImages {
  cv::Mat left, right;                // CV_8UC3, BGR.
  cv::Mat left_labels, right_labels;  // CV_8UC1, SynthLabel.
};

// Builds the scene, the rig and every frame's truth once, then renders frames on demand.
// Construction loads the textures and precomputes the per-pixel ray directions of both cameras
// (a fraction of a second at 1280x720); RenderFrame() is thread-compatible (const) and runs in
// parallel over rows with cv::parallel_for_.
class SynthRenderer {
 public:
  // Throws Error for invalid options or missing/unreadable textures (naming the file and where it
  // was looked for).
  explicit SynthRenderer(const SynthOptions& options);
  ~SynthRenderer();

  const SynthOptions& options() const { return options_; }
  const StereoCalibration& calibration() const { return calibration_; }
  const SynthObject& object() const { return object_; }
  const std::vector<SynthBox>& distractors() const { return distractors_; }  // Room frame.
  // turntable: the rig's fixed pose in the room (other kinds: identity, there is no fixed pose).
  const Eigen::Isometry3d& left_from_room() const { return left_from_room_; }
  // turntable: the object moves in the room (gt.json "scene": "moving-object").
  bool moving_object() const { return options_.kind == SynthKind::kTurntable; }
  size_t size() const { return frames_.size(); }
  const SynthFrameTruth& frame(size_t i) const { return frames_.at(i); }

  // Renders frame i of the capture.
  SynthStereoImages RenderFrame(size_t i) const { return Render(frames_.at(i)); }
  // Renders any frame description: tests change a frame's truth (remove the occluder, put the
  // object back) and compare. The noise and exposure follow `frame.index` and `frame.exposure`.
  SynthStereoImages Render(const SynthFrameTruth& frame) const;

  // The whole ground truth as written to gt.json (see RenderSynthCapture).
  nlohmann::json GroundTruthJson() const;

 private:
  struct Impl;
  SynthOptions options_;
  StereoCalibration calibration_;
  SynthObject object_;
  std::vector<SynthBox> distractors_;
  Eigen::Isometry3d left_from_room_ = Eigen::Isometry3d::Identity();
  std::vector<SynthFrameTruth> frames_;
  std::unique_ptr<Impl> impl_;
};

// The rig used by every capture of these options: left fx = focal_px * width / 1280, the right
// camera with slightly different intrinsics and distortion, x_right = R * x_left + T (T about
// (-baseline, 0, 0) m, R a rotation of rig_rotation_deg).
StereoCalibration MakeSynthCalibration(const SynthOptions& options);

struct SynthCaptureSummary {
  std::string path;
  int frames = 0;
  int frames_with_object = 0;
  int frames_occluded = 0;
  double seconds = 0;
  double seconds_per_frame = 0;
};

// Renders the capture layout into `out_dir`:
//   calibration.yaml          WriteCalibrationYaml (x_right = R * x_left + T, T in metres)
//   left/000000.png ...       left images (6-digit names; .jpg with format jpg)
//   right/000000.png ...      right images, same names
//   gt.json                   {"kind", "seed", "scene" ("static-object" | "moving-object"),
//                              "object": {"kind", "size_m" | "radius_m", "height_m"},
//                              "image_size", "options", "distractors": [...],
//                              "frames": [{"name", "T_left_from_object" (4x4 row-major, m),
//                              "object_present", "occluded", "occluded_fraction",
//                              "object_pixels", "exposure", "occluder"?}]}
//                             turntable adds "T_left_from_room" (constant), "room_convention",
//                             "turntable": {"radius_m", "thickness_m"}, distractors as
//                             {"T_room_from_box", "size_m"}, and per frame "T_room_from_object",
//                             "mover_present", "mover"? ({"T_room_from_box", "size_m"}).
// The capture is rendered into a sibling temporary folder and renamed to `out_dir` at the end, so
// an interrupted run leaves nothing half-written. A non-empty existing `out_dir` is refused unless
// `overwrite`. Reports progress per frame and honours cancellation (throws CancelledError).
SynthCaptureSummary RenderSynthCapture(const SynthOptions& options, const std::string& out_dir,
                                       bool overwrite, Progress* progress);

}  // namespace aerograsp
