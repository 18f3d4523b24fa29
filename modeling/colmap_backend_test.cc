// The COLMAP backend against rendered ground truth, its failure modes, and COLMAP workspaces in
// and out. Needs the `colmap` program (scripts/setup.sh installs it); skips clearly without it.
#include "modeling/colmap_backend.h"

#include <sys/stat.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "io/colmap_io.h"
#include "io/error.h"
#include "io/model_io.h"
#include "io/rectify.h"
#include "io/testing/test_util.h"
#include "modeling/build.h"
#include "modeling/colmap_database.h"
#include "modeling/synth/synth.h"
#include "modeling/testing/build_accuracy.h"

namespace aerograsp {
namespace {

namespace fs = std::filesystem;
using testing_util::ErrorOf;

bool HaveColmap() {
  try {
    ResolveColmapProgram("colmap");
    return true;
  } catch (const Error&) {
    return false;
  }
}

#define REQUIRE_COLMAP()                                                   \
  if (!HaveColmap())                                                       \
  GTEST_SKIP() << "the colmap program is not installed (scripts/setup.sh " \
                  "installs Debian's colmap)"

// A 32-frame 1280x720 orbit, rendered once for the whole binary. (Smaller orbits miss the
// bounds with either backend: 24 frames give 2.2-2.4 mm trajectory RMS, and 960x540 renders
// about 0.3 % scale error even for the Ceres backend.)
const RenderedCapture& Orbit() {
  static const RenderedCapture* f = [] {
    SynthOptions o;
    o.kind = SynthKind::kModel;
    // AEROGRASP_COLMAP_TEST_FRAMES / _WIDTH render other orbits (for measurements by hand).
    const char* frames = std::getenv("AEROGRASP_COLMAP_TEST_FRAMES");
    const char* width = std::getenv("AEROGRASP_COLMAP_TEST_WIDTH");
    o.frames = frames ? std::atoi(frames) : 32;
    o.width = width ? std::atoi(width) : 1280;
    o.height = o.width * 9 / 16;
    return RenderCapture(o, "aerograsp_colmap_test_orbit").release();
  }();
  return *f;
}

// The Ceres backend's model of the orbit, built once.
const BuildResult& CeresOrbitModel() {
  static const BuildResult* r =
      new BuildResult(BuildModel(*Orbit().capture, BuildOptions(), nullptr));
  return *r;
}

void ExpectCeresBounds(const BuildAccuracy& a) {
  EXPECT_LT(a.trajectory_rms_m, 0.002);
  EXPECT_LT(a.scale_error, 0.003);
  EXPECT_LT(a.median_surface_m, 0.001);
}

BuildOptions ColmapBuild(ColmapMode mode, bool rig) {
  BuildOptions o;
  o.backend = BuildBackend::kColmap;
  o.colmap.mode = mode;
  o.colmap.rig = rig;
  return o;
}

std::string WriteScript(const std::string& name, const std::string& body) {
  const std::string path = testing::TempDir() + "/" + name;
  std::ofstream(path) << "#!/bin/sh\n" << body << "\n";
  chmod(path.c_str(), 0755);
  return path;
}

TEST(ColmapBackend, TriangulateWithRigMeetsTheCeresBounds) {
  REQUIRE_COLMAP();
  const RenderedCapture& f = Orbit();
  BuildOptions o = ColmapBuild(ColmapMode::kTriangulate, true);
  o.colmap.workspace = testing::TempDir() + "/aerograsp_colmap_test_ws";
  o.colmap.write_images = false;  // Seconds of PNG writing; ColmapWorkspace.Export covers images.
  fs::remove_all(o.colmap.workspace);
  const BuildResult r = BuildModel(*f.capture, o, nullptr);
  const nlohmann::json& report = r.summary.adjustment.backend_report;
  const size_t n = f.renderer->size();
  EXPECT_EQ(report["frames_registered"].get<size_t>(), n);
  EXPECT_EQ(r.left_rect_from_world.size(), n);
  const BuildAccuracy a = MeasureBuild(f, r, "colmap triangulate + rig");
  ExpectCeresBounds(a);
  EXPECT_GT(r.model.num_points(), 200u);
  EXPECT_LT(r.summary.adjustment.report.rms_after_px, 1.0);
  EXPECT_GT(r.summary.adjustment.report.iterations, 0) << "read from COLMAP's log";
  // The kept workspace holds COLMAP's inputs, outputs and logs.
  const fs::path ws(o.colmap.workspace);
  EXPECT_TRUE(fs::exists(ws / "database.db"));
  EXPECT_FALSE(fs::exists(ws / "images/left/000000.png"));
  EXPECT_TRUE(fs::exists(ws / "sparse/adjusted/points3D.bin"));
  EXPECT_TRUE(fs::exists(ws / "logs/point_triangulator.log"));
  EXPECT_TRUE(fs::exists(ws / "logs/rig_bundle_adjuster.log"));
  // Keypoint index = stable-feature index, in COLMAP's pixel convention (frame 0 recomputed).
  {
    const RectifiedStereo rect = RectifiedStereo::Compute(f.capture->calibration());
    const StereoFrame frame = f.capture->Read(0);
    cv::Mat left, right, left_gray, right_gray;
    rect.Rectify(frame.left, frame.right, &left, &right);
    cv::cvtColor(left, left_gray, cv::COLOR_BGR2GRAY);
    cv::cvtColor(right, right_gray, cv::COLOR_BGR2GRAY);
    const StereoFeatures s =
        ComputeStereoFeatures(left_gray, right_gray, rect, FeatureExtractor(o.features), o.stereo);
    const std::string db = (ws / "database.db").string();
    const auto kl = ColmapDatabase::ReadKeypoints(db, 1), kr = ColmapDatabase::ReadKeypoints(db, 2);
    ASSERT_EQ(kl.size(), s.size_pairs());
    ASSERT_EQ(kr.size(), s.size_pairs());
    for (size_t k = 0; k < s.size_pairs(); k += 17) {
      EXPECT_FLOAT_EQ(kl[k].x(), s.left_px[k].x + 0.5f);
      EXPECT_FLOAT_EQ(kl[k].y(), s.left_px[k].y + 0.5f);
      EXPECT_FLOAT_EQ(kr[k].x(), s.right_px[k].x + 0.5f);
    }
    // Each frame's own stereo pairs are verified matches of its left and right image.
    EXPECT_GT(ColmapDatabase::ReadMatches(db, 1, 2, true).size(), 50u);
  }
  EXPECT_EQ(ColmapDatabase::CountRows((ws / "database.db").string(), "images"),
            static_cast<int64_t>(2 * n));
  EXPECT_EQ(ColmapDatabase::CountRows((ws / "database.db").string(), "cameras"), 2);
  const ColmapReconstruction rec = ReadColmapModel((ws / "sparse/adjusted").string());
  EXPECT_EQ(rec.images.size(), 2 * n);
  const auto& cam = rec.cameras.at(1);
  EXPECT_EQ(ColmapCameraModelName(cam.model_id), "PINHOLE");
  EXPECT_NEAR(cam.params[2], r.model.camera.cx + 0.5, 1e-9) << "intrinsics held fixed";
  EXPECT_NEAR(cam.params[0], r.model.camera.f, 1e-9) << "intrinsics held fixed";
}

TEST(ColmapBackend, MapperWithRigMeetsTheCeresBounds) {
  // COLMAP's own incremental mapper on our matches, scaled by the SVD fit, then the rig fixed.
  REQUIRE_COLMAP();
  const RenderedCapture& f = Orbit();
  const BuildResult r = BuildModel(*f.capture, ColmapBuild(ColmapMode::kMapper, true), nullptr);
  EXPECT_EQ(r.left_rect_from_world.size(), f.renderer->size());
  ExpectCeresBounds(MeasureBuild(f, r, "colmap mapper + rig"));
  const nlohmann::json& report = r.summary.adjustment.backend_report;
  EXPECT_NEAR(report["stereo_check_scale"].get<double>(), 1.0, 0.01);
}

TEST(ColmapBackend, CeresReference) {
  // The in-process backend on the same capture, for the side-by-side numbers in the log.
  const RenderedCapture& f = Orbit();
  ExpectCeresBounds(MeasureBuild(f, CeresOrbitModel(), "ceres stereo"));
}

TEST(ColmapBackend, MissingProgramIsAClearError) {
  const RenderedCapture& f = Orbit();
  BuildOptions o = ColmapBuild(ColmapMode::kTriangulate, true);
  o.colmap.program = "/nonexistent/bin/colmap";
  const std::string msg = ErrorOf([&] { BuildModel(*f.capture, o, nullptr); });
  EXPECT_NE(msg.find("/nonexistent/bin/colmap"), std::string::npos) << msg;
  EXPECT_NE(msg.find("does not exist"), std::string::npos) << msg;
  o.colmap.program = "no-such-colmap-program";
  const std::string msg2 = ErrorOf([&] { BuildModel(*f.capture, o, nullptr); });
  EXPECT_NE(msg2.find("not found on PATH"), std::string::npos) << msg2;
}

// The workspace a failed run keeps for inspection (named at the end of its message): checked to
// exist, then removed.
void RemoveKeptWorkspace(const std::string& message) {
  const std::string tag = "workspace kept for inspection: ";
  const size_t at = message.find(tag);
  ASSERT_NE(at, std::string::npos) << message;
  const size_t end = message.find(')', at);
  const fs::path dir = message.substr(at + tag.size(), end - at - tag.size());
  EXPECT_TRUE(fs::is_directory(dir / "logs")) << dir;
  std::error_code ec;
  fs::remove_all(dir, ec);
}

TEST(ColmapBackend, FailingProgramIsReportedWithItsLog) {
  const RenderedCapture& f = Orbit();
  BuildOptions o = ColmapBuild(ColmapMode::kTriangulate, true);
  o.colmap.program =
      WriteScript("fake_colmap_fail", "echo \"fake colmap: $1 cannot run\" >&2\nexit 1");
  o.frame_step = 2;  // Enough tracks to reach COLMAP, in half the time.
  const std::string msg = ErrorOf([&] { BuildModel(*f.capture, o, nullptr); });
  EXPECT_NE(msg.find("COLMAP point_triangulator failed (exit status 1)"), std::string::npos) << msg;
  EXPECT_NE(msg.find("fake colmap: point_triangulator cannot run"), std::string::npos) << msg;
  RemoveKeptWorkspace(msg);
  // A program that succeeds without writing anything: no model either.
  o.colmap.program = WriteScript("fake_colmap_silent", "exit 0");
  const std::string msg2 = ErrorOf([&] { BuildModel(*f.capture, o, nullptr); });
  EXPECT_NE(msg2.find("wrote no model"), std::string::npos) << msg2;
  RemoveKeptWorkspace(msg2);
}

TEST(ColmapBackend, CommandLineExitsNonZeroAndWritesNoModel) {
  const char* bin = std::getenv("AEROGRASP_BIN");
  if (!bin || !fs::exists(bin)) GTEST_SKIP() << "AEROGRASP_BIN (the aerograsp program) not built";
  const RenderedCapture& f = Orbit();
  const std::string out = testing::TempDir() + "/aerograsp_colmap_cli.agm";
  const std::string fail = WriteScript("fake_colmap_fail_cli", "echo boom >&2\nexit 1");
  const std::string err = testing::TempDir() + "/aerograsp_colmap_cli.err";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"/nonexistent/colmap", "does not exist"},
      {fail, "COLMAP point_triangulator failed (exit status 1)"}};
  for (const auto& [program, expected] : cases) {
    fs::remove(out);
    const std::string cmd = std::string(bin) + " --quiet build " + f.dir + " -o " + out +
                            " --backend colmap --build.frame_step 2 --colmap.program " + program +
                            " 2>" + err;
    const int status = std::system(cmd.c_str());
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1) << cmd;
    EXPECT_FALSE(fs::exists(out)) << "no half-written model after " << program;
    std::ifstream in(err);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find(expected), std::string::npos) << text;
    if (program == fail) RemoveKeptWorkspace(text);
  }
}

TEST(ColmapBackend, ImportedColmapPosesGiveAMetricModel) {
  // A user's COLMAP model of the left images: true poses of the ORIGINAL left camera in an
  // arbitrary world frame and scale (x 3.7), an OPENCV camera, no points. --from-colmap must
  // recover the metric model.
  const RenderedCapture& f = Orbit();
  const std::string dir = testing::TempDir() + "/aerograsp_colmap_import";
  fs::remove_all(dir);
  ColmapReconstruction m;
  const StereoCalibration& calib = f.capture->calibration();
  ColmapCamera c;
  c.id = 1;
  c.model_id = static_cast<int>(ColmapCameraModel::kOpenCv);
  c.width = calib.left.width;
  c.height = calib.left.height;
  c.params = {calib.left.fx, calib.left.fy, calib.left.cx + 0.5, calib.left.cy + 0.5};
  for (size_t k = 0; k < 4; ++k) {
    c.params.push_back(k < calib.left.distortion.size() ? calib.left.distortion[k] : 0.0);
  }
  m.cameras[1] = c;
  Eigen::Isometry3d object_from_colmap = Eigen::Isometry3d::Identity();
  object_from_colmap.linear() =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  object_from_colmap.translation() = Eigen::Vector3d(0.3, -1.2, 2.0);
  const double colmap_units_per_metre = 3.7;
  for (size_t i = 0; i < f.renderer->size(); ++i) {
    ColmapImage im;
    im.id = static_cast<uint32_t>(i + 1);
    im.camera_id = 1;
    im.name = f.capture->LeftImageName(i);
    Eigen::Isometry3d cam_from_colmap = f.renderer->frame(i).left_from_object * object_from_colmap;
    cam_from_colmap.translation() *= colmap_units_per_metre;
    im.SetCamFromWorld(cam_from_colmap);
    m.images[im.id] = im;
  }
  WriteColmapModelText(m, dir);
  BuildOptions o;
  o.backend = BuildBackend::kColmap;
  o.colmap.import_path = dir;
  o.colmap.program = "/nonexistent/colmap";  // Nothing is run.
  const BuildResult r = BuildModel(*f.capture, o, nullptr);
  const nlohmann::json& report = r.summary.adjustment.backend_report;
  EXPECT_EQ(report["import"]["frames_matched"].get<size_t>(), f.renderer->size());
  EXPECT_NEAR(report["import"]["svd_scale"].get<double>(), 1 / colmap_units_per_metre,
              0.01 / colmap_units_per_metre);
  ExpectCeresBounds(MeasureBuild(f, r, "imported COLMAP poses"));
}

TEST(ColmapWorkspace, ExportOpensInColmap) {
  REQUIRE_COLMAP();
  const BuildResult& r = CeresOrbitModel();
  const std::string model_path = testing::TempDir() + "/aerograsp_colmap_export.agm";
  WriteModel(r.model, model_path);
  const Model model = ReadModel(model_path);
  const std::string dir = testing::TempDir() + "/aerograsp_colmap_export_ws";
  fs::remove_all(dir);
  const nlohmann::json summary = ExportColmapWorkspace(model, dir);
  EXPECT_EQ(summary["images"].get<size_t>(), 2 * model.views.size());
  EXPECT_TRUE(fs::exists(dir + "/images/left/" + model.views[0].name));
  EXPECT_TRUE(fs::exists(dir + "/images/right/" + model.views.back().name));
  // Keypoints are the observations in COLMAP's convention.
  const auto kp = ColmapDatabase::ReadKeypoints(dir + "/database.db", 1);
  ASSERT_FALSE(kp.empty());
  const Observation* first = nullptr;
  for (const auto& o : model.observations)
    if (o.view == 0 && o.camera == 0) {
      first = &o;
      break;
    }
  ASSERT_NE(first, nullptr);
  EXPECT_FLOAT_EQ(kp[0].x(), first->x + 0.5f);
  EXPECT_FLOAT_EQ(kp[0].y(), first->y + 0.5f);

  // COLMAP reads the sparse model: every image registered, every point, a small error.
  const std::string log = testing::TempDir() + "/aerograsp_colmap_export_analyzer.log";
  RunColmapCommand(ResolveColmapProgram("colmap"), "model_analyzer", {"--path", dir + "/sparse/0"},
                   log, nullptr);
  std::ifstream in(log);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::smatch match;
  ASSERT_TRUE(std::regex_search(text, match, std::regex("Registered images: (\\d+)"))) << text;
  EXPECT_EQ(std::stoul(match[1]), 2 * model.views.size());
  ASSERT_TRUE(std::regex_search(text, match, std::regex("Points: (\\d+)"))) << text;
  EXPECT_EQ(std::stoul(match[1]), model.num_points());
  ASSERT_TRUE(std::regex_search(text, match, std::regex("Mean reprojection error: ([0-9.]+)")))
      << text;
  EXPECT_LT(std::stod(match[1]), 1.0);

  // COLMAP's binary conversion reads back equal to the text model (the binary reader).
  const std::string bin_dir = testing::TempDir() + "/aerograsp_colmap_export_bin";
  fs::remove_all(bin_dir);
  fs::create_directories(bin_dir);
  RunColmapCommand(
      ResolveColmapProgram("colmap"), "model_converter",
      {"--input_path", dir + "/sparse/0", "--output_path", bin_dir, "--output_type", "BIN"}, log,
      nullptr);
  const ColmapReconstruction text_model = ReadColmapModelText(dir + "/sparse/0");
  const ColmapReconstruction bin_model = ReadColmapModelBinary(bin_dir);
  ASSERT_EQ(bin_model.points.size(), text_model.points.size());
  ASSERT_EQ(bin_model.images.size(), text_model.images.size());
  for (const auto& [id, p] : text_model.points) {
    EXPECT_NEAR((bin_model.points.at(id).xyz - p.xyz).norm(), 0, 1e-12);
    EXPECT_EQ(bin_model.points.at(id).track, p.track);
  }
  for (const auto& [id, im] : text_model.images) {
    EXPECT_EQ(bin_model.images.at(id).name, im.name);
    EXPECT_NEAR(
        (bin_model.images.at(id).CamFromWorld().matrix() - im.CamFromWorld().matrix()).norm(), 0,
        1e-12);
  }

  // COLMAP reads the database too: re-triangulating the exported poses from its matches gives
  // back most points.
  const std::string tri = testing::TempDir() + "/aerograsp_colmap_export_tri";
  fs::remove_all(tri);
  fs::create_directories(tri);
  RunColmapCommand(ResolveColmapProgram("colmap"), "point_triangulator",
                   {"--database_path", dir + "/database.db", "--image_path", dir + "/images",
                    "--input_path", dir + "/sparse/0", "--output_path", tri, "--clear_points", "1",
                    "--Mapper.ba_refine_focal_length", "0", "--Mapper.ba_refine_extra_params", "0"},
                   log, nullptr);
  const ColmapReconstruction retri = ReadColmapModelBinary(tri);
  EXPECT_GT(retri.points.size(), model.num_points() * 8 / 10);
}

TEST(ColmapWorkspace, ExportNeedsTheCapture) {
  Model model;
  model.name = "m";
  const std::string msg = ErrorOf([&] { ExportColmapWorkspace(model, testing::TempDir() + "/x"); });
  EXPECT_NE(msg.find("has no views"), std::string::npos) << msg;
}

}  // namespace
}  // namespace aerograsp
