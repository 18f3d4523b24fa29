// Accuracy of `aerograsp build` against rendered ground truth (issue: offline modeling).
#include "modeling/build.h"

#include <gtest/gtest.h>

#include "io/capture.h"
#include "io/error.h"
#include "io/testing/test_util.h"
#include "modeling/testing/build_accuracy.h"

namespace aerograsp {
namespace {

// One 48-frame 1280x720 orbit, rendered once for the whole test binary.
const RenderedCapture& Orbit() {
  static const RenderedCapture* f = [] {
    SynthOptions o;
    o.kind = SynthKind::kModel;
    o.frames = 48;
    return RenderCapture(o, "aerograsp_build_test_orbit").release();
  }();
  return *f;
}

TEST(BuildModel, StereoOrbitIsMetricAndAccurate) {
  const RenderedCapture& f = Orbit();
  const BuildResult r = BuildModel(*f.capture, BuildOptions(), nullptr);
  std::printf("%s\n", r.summary.ToJson().dump().c_str());
  EXPECT_EQ(r.left_rect_from_world.size(), 48u) << "every frame registered";
  const BuildAccuracy a = MeasureBuild(f, r, "stereo bundle adjustment");
  EXPECT_LT(a.trajectory_rms_m, 0.002);
  EXPECT_LT(a.scale_error, 0.003);
  EXPECT_LT(a.median_surface_m, 0.001);
  EXPECT_LT(a.max_surface_m, 0.005);
  EXPECT_LT(a.frame_translation_m, 0.002);
  EXPECT_LT(a.frame_rotation_deg, 1.0);
  EXPECT_GT(r.model.num_points(), 300u);
  EXPECT_NEAR(r.summary.scale.svd_fit, 1.0, 0.01);
  // The points' standard deviations are honest: their distance to the true surface (the normal
  // part of their error) is within 2 sigma for about 95 % (measured 97.7 %), and sigma is not
  // inflated either (a doubled sigma would put 99.9 % within). Median sigma measured 0.87 mm.
  ASSERT_EQ(r.model.point_sigma_m.size(), r.model.num_points());
  EXPECT_GT(a.points_within_2_sigma, 0.92);
  EXPECT_LT(a.points_within_3_sigma, 0.999);
  EXPECT_GT(a.median_sigma_m, 0.0003);
  EXPECT_LT(a.median_sigma_m, 0.002);
  EXPECT_NEAR(r.quality.point_sigma_median_m, a.median_sigma_m, 1e-6);
}

TEST(BuildModel, LeftOnlyWithSvdScaleLandsWithinOnePercent) {
  const RenderedCapture& f = Orbit();
  BuildOptions options;
  options.ba.mode = BundleMode::kLeftOnly;
  const BuildResult r = BuildModel(*f.capture, options, nullptr);
  const BuildAccuracy a = MeasureBuild(f, r, "left-only + SVD scale");
  EXPECT_LT(a.scale_error, 0.01);
  EXPECT_LT(a.median_surface_m, 0.002);
}

// A turntable: the rig and a textured room stand still, the object turns on a disc, a box moves
// through part of the frames on its own. The build must find it is a moving-object capture, model
// the object (not the room) and be as metric as an orbit. Two seeds and two image sizes.
TEST(BuildModel, TurntableCaptureModelsTheObjectNotTheRoom) {
  struct Case {
    int seed, width, height;
  };
  for (const Case c : {Case{3, 960, 540}, Case{8, 640, 360}}) {
    SynthOptions o;
    o.kind = SynthKind::kTurntable;
    o.seed = c.seed;
    o.width = c.width;
    o.height = c.height;
    const auto f = RenderCapture(o, "aerograsp_build_test_turntable");
    const BuildResult r = BuildModel(*f->capture, BuildOptions(), nullptr);
    const std::string label = "turntable seed " + std::to_string(c.seed) + " " +
                              std::to_string(c.width) + "x" + std::to_string(c.height);
    EXPECT_EQ(r.summary.scene.scene, SceneMode::kMovingObject) << label;
    EXPECT_GT(r.summary.scene.static_fraction, 0.2) << label;
    EXPECT_EQ(r.left_rect_from_world.size(), 48u) << label;
    const BuildAccuracy a = MeasureBuild(*f, r, label);
    // Measured: 3.3 / 5.6 mm, 0.21 / 0.17 %, median 0.58 / 1.13 mm, 2 / 8 % of the points more
    // than 3 mm off (room points would lie decimetres off the box's surface).
    EXPECT_LT(a.trajectory_rms_m, 0.008) << label;
    EXPECT_LT(a.scale_error, 0.004) << label;
    EXPECT_LT(a.median_surface_m, 0.0016) << label;
    EXPECT_LT(a.points_over_3mm, static_cast<int>(0.12 * r.model.num_points())) << label;
    EXPECT_LT(a.max_surface_m, 0.015) << label;
    EXPECT_TRUE(r.quality.problems.empty()) << label;
    EXPECT_GT(r.quality.azimuth_span_deg, 300) << label;
    EXPECT_GT(r.model.num_points(), 200u) << label;
    // Measured 95.9 / 93.1 % of the points within 2 sigma of the true surface.
    EXPECT_GT(a.points_within_2_sigma, 0.88) << label;
  }
}

// The bundled straight approach cannot give a model: refused with its cause, or saved flagged
// partial when asked for.
// A turntable seen from 2.4x farther, among twice the distractors: the still room is three
// quarters of the features. The build refuses, naming the room, both where no track survives
// (640x360) and where the poses mix the room's and the object's motion (960x540: measured frame
// scales 2.5 % apart, trajectory 32 mm off; a good turntable build: 0.34 %, 3.5 mm).
TEST(BuildModel, TurntableWhereTheRoomDominatesIsRefusedNamingTheRoom) {
  for (const auto& [seed, size] :
       std::vector<std::pair<int, cv::Size>>{{5, {640, 360}}, {3, {960, 540}}}) {
    SynthOptions o;
    o.kind = SynthKind::kTurntable;
    o.turntable_room_dominates = true;
    o.seed = seed;
    o.width = size.width;
    o.height = size.height;
    const auto f = RenderCapture(o, "aerograsp_build_test_room" + std::to_string(seed));
    testing_util::ExpectError([&] { BuildModel(*f->capture, BuildOptions(), nullptr); },
                              {"% of the features are the still room", "bring the rig closer"});
  }
}

TEST(BuildModel, StraightApproachIsRefusedWithItsDiagnosis) {
  const auto capture = Capture::Open("samples/box_approach");
  try {
    BuildModel(*capture, BuildOptions(), nullptr);
    ADD_FAILURE() << "a straight approach gave a model";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("no model saved"), std::string::npos) << msg;
    EXPECT_NE(msg.find("deg of azimuth around the object"), std::string::npos) << msg;
  }
  BuildOptions partial;
  partial.quality.allow_partial = true;
  const BuildResult r = BuildModel(*capture, partial, nullptr);
  EXPECT_TRUE(r.quality.partial);
  EXPECT_LT(r.quality.azimuth_span_deg, 40);
  EXPECT_TRUE(r.model.statistics["quality"]["partial"].get<bool>());
}

TEST(BuildModel, TexturelessObjectIsRefusedClearly) {
  SynthOptions o;
  o.kind = SynthKind::kModel;
  o.object = SynthObjectKind::kPlainBox;
  o.frames = 12;
  o.width = 640;
  o.height = 360;
  const auto plain = RenderCapture(o, "aerograsp_build_test_plain");
  try {
    BuildModel(*plain->capture, BuildOptions(), nullptr);
    FAIL() << "a plain white box must not give a model";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("too few stable features"), std::string::npos) << msg;
    EXPECT_NE(msg.find("needs texture"), std::string::npos) << msg;
  }
}

}  // namespace
}  // namespace aerograsp
