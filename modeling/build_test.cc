// Accuracy of `aerograsp build` against rendered ground truth (issue: offline modeling).
#include "modeling/build.h"

#include <gtest/gtest.h>

#include "io/error.h"
#include "modeling/testing/build_accuracy.h"

namespace aerograsp {
namespace {

// One 48-frame 1280x720 orbit, rendered once for the whole test binary.
const RenderedCapture& Orbit() {
  static const RenderedCapture* f = [] {
    SynthOptions o;
    o.kind = "model";
    o.frames = 48;
    return RenderCapture(o, "aerograsp_build_test_orbit").release();
  }();
  return *f;
}

TEST(BuildModel, StereoOrbitIsMetricAndAccurate) {
  const RenderedCapture& f = Orbit();
  const BuildResult r = BuildModel(*f.capture, BuildOptions(), nullptr);
  std::printf("%s\n", r.summary.dump().c_str());
  EXPECT_EQ(r.cam_from_world.size(), 48u) << "every frame registered";
  const BuildAccuracy a = MeasureBuild(f, r, "stereo bundle adjustment");
  EXPECT_LT(a.trajectory_rms_m, 0.002);
  EXPECT_LT(a.scale_error, 0.003);
  EXPECT_LT(a.median_surface_m, 0.001);
  EXPECT_LT(a.max_surface_m, 0.005);
  EXPECT_LT(a.frame_translation_m, 0.002);
  EXPECT_LT(a.frame_rotation_deg, 1.0);
  EXPECT_GT(r.model.num_points(), 300u);
  EXPECT_NEAR(r.summary["scale"]["svd_fit"].get<double>(), 1.0, 0.01);
}

TEST(BuildModel, LeftOnlyWithSvdScaleLandsWithinOnePercent) {
  const RenderedCapture& f = Orbit();
  BuildOptions options;
  options.ba.mode = "left-only";
  const BuildResult r = BuildModel(*f.capture, options, nullptr);
  const BuildAccuracy a = MeasureBuild(f, r, "left-only + SVD scale");
  EXPECT_LT(a.scale_error, 0.01);
  EXPECT_LT(a.median_surface_m, 0.002);
}

TEST(BuildModel, TexturelessObjectIsRefusedClearly) {
  SynthOptions o;
  o.kind = "model";
  o.object = "plainbox";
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
