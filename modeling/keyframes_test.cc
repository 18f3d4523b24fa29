// Keyframe selection and the on-demand feature stage, on rendered orbits with known poses.
#include "modeling/keyframes.h"

#include <filesystem>

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>

#include "modeling/build.h"
#include "modeling/build_stages.h"
#include "modeling/testing/build_accuracy.h"

namespace aerograsp {
namespace {

// A box orbit at 640x360, one ray per pixel (fast to render).
SynthOptions SmallOrbit(int frames, double span_deg, int seed) {
  SynthOptions o;
  o.kind = SynthKind::kModel;
  o.frames = frames;
  o.orbit_span_deg = span_deg;
  o.width = 640;
  o.height = 360;
  o.seed = seed;
  o.samples_per_axis = 1;
  return o;
}

// 1 deg per frame over 120 deg: what a 30 fps video of a slow orbit gives.
const RenderedCapture& VideoRateOrbit() {
  static const RenderedCapture* f =
      RenderCapture(SmallOrbit(121, 120, 31), "aerograsp_keyframes_video_orbit").release();
  return *f;
}

// Keyframes of every frame of `capture`, as the build selects them in a static-object capture.
std::vector<int> Select(const Capture& capture, const BuildOptions& options, KeyframeSummary* s) {
  std::vector<int> all;
  for (size_t i = 0; i < capture.size(); ++i) all.push_back(static_cast<int>(i));
  FrameExtractor extractor(capture, all, options, 2, nullptr);
  return SelectKeyframes(&extractor, extractor.rectified(), extractor.norm_type(),
                         MatchOptionsFor(SceneMode::kStaticObject, options), options.keyframes,
                         nullptr, s);
}

double TrueTurnDeg(const SynthRenderer& truth, int a, int b) {
  const Eigen::Matrix3d R =
      truth.frame(static_cast<size_t>(b)).left_from_object.rotation() *
      truth.frame(static_cast<size_t>(a)).left_from_object.rotation().transpose();
  return Eigen::AngleAxisd(R).angle() * 180 / M_PI;
}

TEST(Keyframes, VideoRateOrbitKeepsTheFramesThatAddViewpoint) {
  const RenderedCapture& f = VideoRateOrbit();
  BuildOptions options;
  options.keyframes.min_keyframes = 10;  // The thresholds alone decide here.
  KeyframeSummary s;
  const std::vector<int> keys = Select(*f.capture, options, &s);
  ASSERT_GE(keys.size(), 3u);
  EXPECT_EQ(keys.front(), 0);
  std::printf("%d keyframes of %d frames, %d examined, median turn %.2f deg\n", s.keyframes,
              s.frames_in, s.frames_examined, s.median_angle_deg);
  // 120 deg in steps that add 5 deg of turn (or 8 % of the depth in baseline, ~4.6 deg here).
  EXPECT_GE(s.keyframes, 12);
  EXPECT_LE(s.keyframes, 32);
  EXPECT_LT(s.frames_examined, 121 / 2) << "the walk skips most frames";
  EXPECT_EQ(s.unmatched, 0);
  for (size_t k = 1; k < keys.size(); ++k) {
    const double turn = TrueTurnDeg(*f.renderer, keys[k - 1], keys[k]);
    EXPECT_GE(turn, 3.5) << "keyframes " << keys[k - 1] << " -> " << keys[k];
    EXPECT_LE(turn, 10.5) << "keyframes " << keys[k - 1] << " -> " << keys[k];
  }
  EXPECT_GE(keys.back(), 110) << "the walk reaches the end of the capture";
  EXPECT_EQ(s.threshold_scale, 1.0);

  // With the default minimum of 30 keyframes the 120 deg arc gets smaller steps.
  options.keyframes.min_keyframes = 30;
  KeyframeSummary s30;
  Select(*f.capture, options, &s30);
  EXPECT_GE(s30.keyframes, 30);
  EXPECT_LE(s30.keyframes, 45);
  EXPECT_LT(s30.threshold_scale, 1.0);
  EXPECT_LT(s30.frames_examined, 121 * 3 / 4);
}

// The same full orbit rendered as 48 frames (7.5 deg apart) and as 180 (2 deg apart, a video):
// with keyframes the video builds a model no more than twice the size and at least as accurate.
TEST(Keyframes, VideoRateOrbitBuildsAsWellAsA48FrameOne) {
  const auto sparse = RenderCapture(SmallOrbit(48, 360, 33), "aerograsp_keyframes_orbit48");
  const auto video = RenderCapture(SmallOrbit(180, 360, 33), "aerograsp_keyframes_orbit180");
  const BuildResult r48 = BuildModel(*sparse->capture, BuildOptions(), nullptr);
  const BuildResult r180 = BuildModel(*video->capture, BuildOptions(), nullptr);
  const BuildAccuracy a48 = MeasureBuild(*sparse, r48, "48 frames");
  const BuildAccuracy a180 = MeasureBuild(*video, r180, "180 frames, keyframes");
  EXPECT_EQ(r48.summary.features.frames_used, 48) << "every sparse frame adds viewpoint";
  // Measured: 57 keyframes, 586 vs 464 points, trajectory 5.6 vs 7.8 mm, scale error 0.68 vs
  // 0.87 % (640x360, one ray per pixel: both far from the accuracy goals at this size).
  EXPECT_LT(r180.summary.features.frames_used, 80);
  EXPECT_LT(r180.summary.features.frames_extracted, 110);
  EXPECT_LE(r180.model.num_points(), 2 * r48.model.num_points());
  EXPECT_LT(a180.trajectory_rms_m, a48.trajectory_rms_m + 0.0005);
  EXPECT_LT(a180.scale_error, a48.scale_error + 0.001);
  EXPECT_LT(a180.median_surface_m, a48.median_surface_m + 0.0003);
}

TEST(Keyframes, FramesThatEachAddViewpointAreAllKept) {
  // 7.9 deg apart.
  const auto f = RenderCapture(SmallOrbit(20, 150, 32), "aerograsp_keyframes_sparse_orbit");
  const BuildOptions options;
  KeyframeSummary s;
  const std::vector<int> keys = Select(*f->capture, options, &s);
  EXPECT_EQ(keys.size(), 20u);
  EXPECT_EQ(s.frames_examined, 20);
}

TEST(FrameExtractor, MaskedPixelsGiveNoFeatures) {
  const RenderedCapture& f = VideoRateOrbit();
  const BuildOptions options;
  FrameExtractor plain(*f.capture, {0}, options, 1, nullptr);
  FeatureStageSummary plain_summary;
  const FrameSet unmasked = plain.Take({0}, &plain_summary);
  EXPECT_EQ(plain_summary.frames_masked, 0);

  // The same frame with its left image's left half masked out, in a copy of the capture.
  const std::filesystem::path dir =
      std::filesystem::path(testing::TempDir()) / "aerograsp_keyframes_masked";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir / "masks" / "left");
  for (const char* sub : {"left", "right"}) {
    std::filesystem::create_directories(dir / sub);
    std::filesystem::copy_file(std::filesystem::path(f.dir) / sub / "000000.png",
                               dir / sub / "000000.png");
  }
  std::filesystem::copy_file(std::filesystem::path(f.dir) / "calibration.yaml",
                             dir / "calibration.yaml");
  cv::Mat mask(360, 640, CV_8UC1, cv::Scalar(255));
  mask.colRange(0, 320).setTo(0);
  cv::imwrite((dir / "masks" / "left" / "000000.png.png").string(), mask);
  const auto capture = Capture::Open(dir.string());
  ASSERT_TRUE(capture->has_masks());
  FrameExtractor masked_extractor(*capture, {0}, options, 1, nullptr);
  FeatureStageSummary masked_summary;
  const FrameSet masked = masked_extractor.Take({0}, &masked_summary);
  EXPECT_EQ(masked_summary.frames_masked, 1);
  EXPECT_GT(masked_summary.features_masked, 0);
  const size_t before = unmasked.frames[0].stereo.size_pairs(),
               after = masked.frames[0].stereo.size_pairs();
  EXPECT_EQ(before - after, static_cast<size_t>(masked_summary.features_masked));
  EXPECT_LT(after, before);
  EXPECT_GT(after, 0u);
  // The rectified mask's edge lies within a few pixels of the raw one (small distortion there).
  for (const auto& p : masked.frames[0].stereo.left_px) EXPECT_GT(p.x, 320 - 12);
}

}  // namespace
}  // namespace aerograsp
