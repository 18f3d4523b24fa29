#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include "io/calibration.h"
#include "io/capture.h"
#include "io/error.h"
#include "io/testing/test_util.h"

namespace aerograsp {
namespace {

namespace fs = std::filesystem;
using testing_util::ExpectError;
using testing_util::SharedData;
using testing_util::TempDir;

StereoCalibration ExampleCalibration() {
  StereoCalibration c;
  c.left = {640, 480, 500.25, 501.5, 320.125, 239.75, {-0.1, 0.02, 0.001, -0.0005, 0.003}};
  c.right = {640, 480, 498.0, 499.0, 318.5, 241.25, {-0.12, 0.03, -0.0002, 0.0004}};
  cv::Rodrigues(cv::Vec3d(0.01, -0.02, 0.005), c.right_from_left_R);
  c.right_from_left_t = {-0.12, 0.001, -0.002};
  c.source = "example";
  return c;
}

// Calibrations that parse but describe no real camera are refused, saying what is wrong, instead
// of passing `calib` and sinking the build later with "too few stable features".
TEST(StereoCalibration, RefusesImplausibleCameras) {
  EXPECT_NO_THROW(ExampleCalibration().Validate());
  auto with = [](auto change) {
    StereoCalibration c = ExampleCalibration();
    change(&c);
    return [c] { c.Validate(); };
  };
  ExpectError(with([](StereoCalibration* c) { c->left.fx = c->left.fy = 1e-9; }),
              {"example", "left camera", "focal length", "implausible"});
  ExpectError(with([](StereoCalibration* c) { c->right.fx = c->right.fy = 1e12; }),
              {"right camera", "focal length", "implausible"});
  ExpectError(with([](StereoCalibration* c) { c->left.fy = 3 * c->left.fx; }),
              {"differ by more than 2x"});
  ExpectError(with([](StereoCalibration* c) { c->left.cx = 5000; }),
              {"left camera", "principal point", "outside the 640x480 image"});
  ExpectError(with([](StereoCalibration* c) {
                c->left.distortion = {1e6, 0, 0, 0};
              }),
              {"left camera", "radial distortion", "moves the image corners"});
  ExpectError(with([](StereoCalibration* c) {
                c->right.distortion = {-1e6, 0, 0, 0};
              }),
              {"right camera", "folds the image over"});
  ExpectError(with([](StereoCalibration* c) {
                cv::Rodrigues(cv::Vec3d(0, M_PI / 2, 0), c->right_from_left_R);
              }),
              {"example", "90 deg apart"});
  // Real lenses pass: a strong barrel distortion that stays monotonic, a verged rig of 9 deg.
  EXPECT_NO_THROW(with([](StereoCalibration* c) {
    c->left.distortion = {-0.3, 0.1, 0, 0, -0.02};
  })());
  EXPECT_NO_THROW(with([](StereoCalibration* c) {
    cv::Rodrigues(cv::Vec3d(0, 9 * M_PI / 180, 0), c->right_from_left_R);
  })());
}

TEST(CalibrationYaml, ReadsExactlyWhatWriteWrites) {
  TempDir dir;
  const StereoCalibration c = ExampleCalibration();
  const std::string path = (dir.path() / "calibration.yaml").string();
  WriteCalibrationYaml(c, path);
  const StereoCalibration r = ReadCalibrationYaml(path);
  EXPECT_EQ(r.source, path);
  for (const auto& [a, b] :
       {std::make_pair(&c.left, &r.left), std::make_pair(&c.right, &r.right)}) {
    EXPECT_EQ(a->width, b->width);
    EXPECT_EQ(a->height, b->height);
    EXPECT_DOUBLE_EQ(a->fx, b->fx);
    EXPECT_DOUBLE_EQ(a->fy, b->fy);
    EXPECT_DOUBLE_EQ(a->cx, b->cx);
    EXPECT_DOUBLE_EQ(a->cy, b->cy);
    ASSERT_EQ(a->distortion.size(), b->distortion.size());
    for (size_t i = 0; i < a->distortion.size(); ++i)
      EXPECT_DOUBLE_EQ(a->distortion[i], b->distortion[i]);
  }
  for (int i = 0; i < 9; ++i)
    EXPECT_DOUBLE_EQ(c.right_from_left_R.val[i], r.right_from_left_R.val[i]);
  for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(c.right_from_left_t[i], r.right_from_left_t[i]);
  EXPECT_NEAR(r.BaselineM(), std::sqrt(0.12 * 0.12 + 0.001 * 0.001 + 0.002 * 0.002), 1e-15);

  // No distortion is written as four zeros and read back as such.
  StereoCalibration pinhole = c;
  pinhole.left.distortion.clear();
  WriteCalibrationYaml(pinhole, path);
  const StereoCalibration p = ReadCalibrationYaml(path);
  EXPECT_EQ(p.left.distortion, std::vector<double>(4, 0.0));
}

TEST(CalibrationYaml, ScalesTByItsUnit) {
  TempDir dir;
  StereoCalibration c = ExampleCalibration();
  const std::string path = (dir.path() / "calibration.yaml").string();
  WriteCalibrationYaml(c, path);
  std::ifstream in(path);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t at = text.find("T_unit: m");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 9, "T_unit: mm");
  dir.Write("calibration.yaml", text);
  EXPECT_NEAR(ReadCalibrationYaml(path).right_from_left_t[0], -0.00012, 1e-12);
}

TEST(CalibrationYaml, RejectsBadFilesWithTheFileAndField) {
  TempDir dir;
  const std::string good_path = (dir.path() / "good.yaml").string();
  WriteCalibrationYaml(ExampleCalibration(), good_path);
  std::ifstream in(good_path);
  const std::string good((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto with = [&](const std::string& from, const std::string& to) {
    std::string t = good;
    const size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) t.replace(at, from.size(), to);
    return dir.Write("bad.yaml", t);
  };
  ExpectError([&] { ReadCalibrationYaml((dir.path() / "absent.yaml").string()); },
              {"absent.yaml", "cannot open"});
  const std::string garbage = dir.Write("garbage.yaml", "%YAML:1.0\nM1: [1, 2\n  ]]: {\n");
  ExpectError([&] { ReadCalibrationYaml(garbage); }, {"garbage.yaml", "malformed"});
  ExpectError([&] { ReadCalibrationYaml(with("M2:", "M9:")); }, {"bad.yaml", "missing field 'M2'"});
  ExpectError([&] { ReadCalibrationYaml(with("image_height", "image_h")); }, {"image_height"});
  ExpectError(
      [&] { ReadCalibrationYaml(with("5.0025000000000000e+02", "-5.0025000000000000e+02")); },
      {"bad.yaml", "left camera", "focal length"});
  // A zero baseline: T = 0.
  {
    StereoCalibration zero = ExampleCalibration();
    zero.right_from_left_t = {0, 0, 0};
    // WriteCalibrationYaml does not validate; the reader must.
    const std::string zero_path = (dir.path() / "zero.yaml").string();
    WriteCalibrationYaml(zero, zero_path);
    ExpectError([&] { ReadCalibrationYaml(zero_path); }, {"zero.yaml", "baseline is zero"});
  }
  // D with 3 coefficients, T with 2 values.
  StereoCalibration c = ExampleCalibration();
  cv::FileStorage fs((dir.path() / "short.yaml").string(), cv::FileStorage::WRITE);
  fs << "image_width" << 640 << "image_height" << 480 << "M1" << cv::Mat(c.left.K()) << "D1"
     << cv::Mat(cv::Vec3d(0.1, 0.2, 0.3)) << "M2" << cv::Mat(c.right.K()) << "D2"
     << c.right.DistortionMat() << "R" << cv::Mat(c.right_from_left_R) << "T"
     << cv::Mat(cv::Vec2d(-0.1, 0));
  fs.release();
  ExpectError([&] { ReadCalibrationYaml((dir.path() / "short.yaml").string()); },
              {"short.yaml", "D1 has 3 coefficients"});
}

TEST(ZedConf, ReadsTheSectionOfTheImageSize) {
  REQUIRE_SHARED_DATA("calibration/zed_conf");
  const std::string path = (SharedData() / "calibration/zed_conf/zed-cam-sn-1010.conf").string();
  const StereoCalibration hd = ReadZedConf(path, 1280, 720);
  EXPECT_EQ(hd.left.width, 1280);
  EXPECT_EQ(hd.left.height, 720);
  EXPECT_DOUBLE_EQ(hd.left.fx, 700.819);
  EXPECT_DOUBLE_EQ(hd.left.fy, 700.819);
  EXPECT_DOUBLE_EQ(hd.left.cx, 665.465);
  EXPECT_DOUBLE_EQ(hd.left.cy, 371.953);
  EXPECT_DOUBLE_EQ(hd.left.distortion[0], -0.174318);
  EXPECT_DOUBLE_EQ(hd.left.distortion[1], 0.0261121);
  EXPECT_DOUBLE_EQ(hd.right.fx, 698.76);
  EXPECT_DOUBLE_EQ(hd.right.cx, 640.082);
  EXPECT_DOUBLE_EQ(hd.right.cy, 375.129);
  EXPECT_DOUBLE_EQ(hd.right.distortion[0], -0.172731);
  EXPECT_NEAR(hd.BaselineM(), 0.120, 1e-12);  // Baseline=120 (mm)
  cv::Vec3d rodrigues;
  cv::Rodrigues(hd.right_from_left_R, rodrigues);
  EXPECT_NEAR(rodrigues[0], 0.00497864, 1e-9);   // RX_HD
  EXPECT_NEAR(rodrigues[1], 0.00958521, 1e-9);   // CV_HD
  EXPECT_NEAR(rodrigues[2], -0.00185401, 1e-9);  // RZ_HD
  // The right camera sits 120 mm along +x of the left camera.
  const cv::Vec3d right_centre = -(hd.right_from_left_R.t() * hd.right_from_left_t);
  EXPECT_NEAR(right_centre[0], 0.120, 1e-12);
  EXPECT_NEAR(right_centre[1], 0, 1e-12);

  const StereoCalibration vga = ReadZedConf(path, 672, 376);
  EXPECT_DOUBLE_EQ(vga.left.fx, 350.409);
  EXPECT_DOUBLE_EQ(vga.right.cx, 335.541);
  const StereoCalibration k2 = ReadZedConf(path, 2208, 1242);
  EXPECT_DOUBLE_EQ(k2.left.cx, 1157.93);
  const StereoCalibration fhd = ReadZedConf(path, 1920, 1080);
  EXPECT_DOUBLE_EQ(fhd.right.cy, 573.257);
  ExpectError([&] { ReadZedConf(path, 640, 480); },
              {"zed-cam-sn-1010.conf", "640x480", "1280x720"});
}

TEST(ZedConf, AcceptsRyAndTranslationsAndRejectsIncompleteFiles) {
  TempDir dir;
  const std::string cams =
      "[LEFT_CAM_VGA]\nfx=350\nfy=351\ncx=336\ncy=188\nk1=-0.17\nk2=0.026\n"
      "[RIGHT_CAM_VGA]\nfx=349\nfy=349\ncx=335\ncy=190\nk1=-0.17\nk2=0.025\n";
  const std::string conf =
      dir.Write("SN1.conf", cams +
                                "[STEREO]\nBaseline=63\nTY_VGA=1.5\nTZ_VGA=-0.5\nRY_VGA=0.01\n"
                                "RX_VGA=0\nRZ_VGA=0\n");
  const StereoCalibration c = ReadZedConf(conf, 672, 376);
  const cv::Vec3d right_centre = -(c.right_from_left_R.t() * c.right_from_left_t);
  EXPECT_NEAR(right_centre[0], 0.063, 1e-12);
  EXPECT_NEAR(right_centre[1], 0.0015, 1e-12);
  EXPECT_NEAR(right_centre[2], -0.0005, 1e-12);
  cv::Vec3d rodrigues;
  cv::Rodrigues(c.right_from_left_R, rodrigues);
  EXPECT_NEAR(rodrigues[1], 0.01, 1e-12);

  const std::string no_fx = dir.Write(
      "SN2.conf", "[LEFT_CAM_VGA]\nfy=351\ncx=336\ncy=188\n" + cams.substr(cams.find("[RIGHT")) +
                      "[STEREO]\nBaseline=63\nCV_VGA=0\nRX_VGA=0\nRZ_VGA=0\n");
  ExpectError([&] { ReadZedConf(no_fx, 672, 376); }, {"SN2.conf", "[left_cam_vga] fx"});
  const std::string no_baseline =
      dir.Write("SN3.conf", cams + "[STEREO]\nCV_VGA=0\nRX_VGA=0\nRZ_VGA=0\n");
  ExpectError([&] { ReadZedConf(no_baseline, 672, 376); }, {"SN3.conf", "baseline"});
  const std::string zero_baseline =
      dir.Write("SN4.conf", cams + "[STEREO]\nBaseline=0\nCV_VGA=0\nRX_VGA=0\nRZ_VGA=0\n");
  ExpectError([&] { ReadZedConf(zero_baseline, 672, 376); }, {"SN4.conf", "baseline is zero"});
  const std::string not_number =
      dir.Write("SN5.conf", cams + "[STEREO]\nBaseline=12,5\nCV_VGA=0\nRX_VGA=0\nRZ_VGA=0\n");
  ExpectError([&] { ReadZedConf(not_number, 672, 376); }, {"SN5.conf", "'12,5' is not a number"});
}

TEST(KalibrCamchain, ReadsTheEurocCamchain) {
  REQUIRE_SHARED_DATA("calibration/kalibr_camchain");
  const std::string path =
      (SharedData() / "calibration/kalibr_camchain/euroc_camchain.yaml").string();
  std::vector<std::string> notes;
  const StereoCalibration c = ReadKalibrCamchain(path, &notes);
  EXPECT_EQ(c.left.width, 752);
  EXPECT_EQ(c.left.height, 480);
  EXPECT_DOUBLE_EQ(c.left.fx, 461.3418503026154);
  EXPECT_DOUBLE_EQ(c.left.fy, 460.13885656354387);
  EXPECT_DOUBLE_EQ(c.left.cx, 366.4281018364134);
  EXPECT_DOUBLE_EQ(c.left.cy, 248.8415565479774);
  EXPECT_DOUBLE_EQ(c.right.fx, 459.6820431465863);
  EXPECT_DOUBLE_EQ(c.right.cy, 255.55347731935623);
  // T_cn_cnm1 is cam1_from_cam0 = right_from_left.
  EXPECT_DOUBLE_EQ(c.right_from_left_t[0], -0.11006339056724425);
  EXPECT_DOUBLE_EQ(c.right_from_left_t[1], 0.000510253673254922);
  EXPECT_DOUBLE_EQ(c.right_from_left_t[2], -0.0006164896618526655);
  EXPECT_DOUBLE_EQ(c.right_from_left_R(0, 1), 0.0022551294207702314);
  EXPECT_DOUBLE_EQ(c.right_from_left_R(2, 1), -0.014173982710466103);
  EXPECT_NEAR(c.BaselineM(), 0.110067, 1e-6);
  // Equidistant distortion, converted (one note per camera).
  ASSERT_EQ(notes.size(), 2u);
  EXPECT_NE(notes[0].find("equidistant"), std::string::npos);
  ASSERT_EQ(c.left.distortion.size(), 8u);
}

// The rational model fitted to an equidistant camera must project like it, everywhere in the
// image: compare with OpenCV's own fisheye projection.
TEST(KalibrCamchain, RationalFitProjectsLikeTheEquidistantModel) {
  CameraIntrinsics cam{752, 480, 461.34, 460.14, 366.43, 248.84, {}};
  const std::array<double, 4> k = {-0.011602611404146694, 0.05399058892805103, -0.07542693754837938,
                                   0.03666365316319072};
  double fit_px = -1;
  cam.distortion = RationalFromEquidistant(cam, k, &fit_px);
  EXPECT_GE(fit_px, 0);
  EXPECT_LT(fit_px, 0.05);
  // Points whose equidistant projection fills the image, projected by both models.
  std::vector<cv::Point2d> pixels;
  for (int v = 0; v < cam.height; v += 24) {
    for (int u = 0; u < cam.width; u += 24) pixels.emplace_back(u, v);
  }
  pixels.emplace_back(cam.width - 1, cam.height - 1);
  std::vector<cv::Point2d> undistorted;
  const cv::Mat K(cam.K()), D = (cv::Mat_<double>(1, 4) << k[0], k[1], k[2], k[3]);
  cv::fisheye::undistortPoints(pixels, undistorted, K, D);
  std::vector<cv::Point3d> rays;
  for (const auto& p : undistorted) rays.emplace_back(p.x, p.y, 1.0);
  std::vector<cv::Point2d> fisheye_px, rational_px;
  cv::fisheye::projectPoints(rays, fisheye_px, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, D);
  cv::projectPoints(rays, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, cam.DistortionMat(),
                    rational_px);
  double worst = 0;
  for (size_t i = 0; i < rays.size(); ++i)
    worst = std::max(worst, cv::norm(fisheye_px[i] - rational_px[i]));
  EXPECT_LT(worst, 0.05) << "largest difference of the fitted model, px";
  // And the fisheye round trip itself is exact: the comparison is meaningful.
  EXPECT_LT(cv::norm(fisheye_px.back() - pixels.back()), 1e-3);
}

TEST(KalibrCamchain, RejectsIncompleteChains) {
  TempDir dir;
  const std::string cam0 =
      "cam0:\n  camera_model: pinhole\n  distortion_coeffs: [0.1, 0.01, 0, 0]\n"
      "  distortion_model: radtan\n  intrinsics: [450, 450, 376, 240]\n  resolution: [752, 480]\n";
  const std::string cam1_head =
      "cam1:\n  camera_model: pinhole\n  distortion_coeffs: [0.1, 0.01, 0, 0]\n"
      "  distortion_model: radtan\n  intrinsics: [450, 450, 376, 240]\n  resolution: [752, 480]\n";
  const std::string pose =
      "  T_cn_cnm1:\n  - [1, 0, 0, -0.1]\n  - [0, 1, 0, 0]\n  - [0, 0, 1, 0]\n  - [0, 0, 0, 1]\n";
  const StereoCalibration ok = ReadKalibrCamchain(dir.Write("ok.yaml", cam0 + cam1_head + pose));
  EXPECT_DOUBLE_EQ(ok.right_from_left_t[0], -0.1);
  EXPECT_EQ(ok.left.distortion, (std::vector<double>{0.1, 0.01, 0, 0}));
  ExpectError([&] { ReadKalibrCamchain(dir.Write("nopose.yaml", cam0 + cam1_head)); },
              {"nopose.yaml", "cam1", "T_cn_cnm1"});
  ExpectError([&] { ReadKalibrCamchain(dir.Write("nocam1.yaml", cam0)); }, {"nocam1.yaml", "cam1"});
  std::string omni = cam0 + cam1_head + pose;
  omni.replace(omni.find("pinhole"), 7, "omni");
  ExpectError([&] { ReadKalibrCamchain(dir.Write("omni.yaml", omni)); }, {"omni.yaml", "omni"});
}

// Found by tests/fuzz: YAML whose root or camera is not a map, or that OpenCV's parser fails on
// with a non-OpenCV exception, is an Error naming the file (and the camera), not an abort.
TEST(CalibrationReaders, RejectFilesThatAreNotMapsOrNotYaml) {
  TempDir dir;
  ExpectError([&] { ReadCalibrationYaml(dir.Write("seq.yaml", "- 1\n- 2\n")); },
              {"seq.yaml", "expected a map", "image_width"});
  ExpectError([&] { ReadKalibrCamchain(dir.Write("chain.yaml", "cam0: 5\ncam1: 6\n")); },
              {"chain.yaml", "cam0", "expected a map"});
  const std::string seq = dir.Write("sensor.yaml", "- camera\n");
  ExpectError([&] { ReadEurocSensors(seq, seq); }, {"sensor.yaml", "expected a map"});
  const std::string intrinsics = dir.Write("intrinsics.yml", "- 1\n");
  ExpectError([&] { ReadOpenCvStereoCalib(intrinsics, intrinsics, 1.0); },
              {"intrinsics.yml", "expected a map", "M1"});
  ExpectError([&] { ReadCalibrationYaml(dir.Write("key.yaml", "  s:]\n  :\n")); },
              {"key.yaml", "malformed YAML"});
  // A matrix announcing more values than its data holds is refused before OpenCV allocates it.
  ExpectError(
      [&] {
        ReadCalibrationYaml(
            dir.Write("huge.yaml",
                      "image_width: 640\nimage_height: 480\nM1: !!opencv-matrix\n"
                      "   rows: 100000\n   cols: 100000\n   dt: d\n   data: [ 1. ]\n"));
      },
      {"huge.yaml", "M1", "rows x cols"});
}

// Found by tests/fuzz: OpenCV's YAML parser never returns on this document (a line below the
// first key's indentation, then a bare item); it is refused before OpenCV sees it.
TEST(CalibrationReaders, RejectLinesBelowTheFirstKeysIndentation) {
  TempDir dir;
  ExpectError([&] { ReadCalibrationYaml(dir.Write("hang.yaml", " t: d\n x -: a\n-\nx")); },
              {"hang.yaml", "line 3 is indented less than the first key (line 1)"});
  // Text after a "..." document end marker: OpenCV spins on the '-' (fuzz_calibration found it).
  ExpectError([&] { ReadCalibrationYaml(dir.Write("end.yaml", "a: 1\n...-0.1768\nR: 1\n")); },
              {"end.yaml", "line 2 has text after the document end marker '...'"});
  ExpectError([&] { ReadCalibrationYaml(dir.Write("two.yaml", "a: 1\n...\n# c\n-1\n")); },
              {"two.yaml", "line 4 follows the document end marker '...' (line 2)"});
  // Anything yaml-cpp refuses is refused before OpenCV parses it (a document like this one, a
  // mutated Kalibr camchain, made OpenCV spin), with the line and column.
  ExpectError(
      [&] {
        ReadKalibrCamchain(dir.Write("chain.yaml",
                                     "cam1:\n  T_cn_cnm1:\n  - [0.9, -0.1]\n"
                                     " --- - [0.0, 1.0\n  - [0\n"));
      },
      {"chain.yaml", "malformed YAML at line"});
  // A second document, or what yaml-cpp takes for one (a lone ","; its LoadAll never returns on
  // that, so only two documents are asked for).
  ExpectError([&] { ReadCalibrationYaml(dir.Write("comma.yaml", ", ws:\ns:\n")); },
              {"comma.yaml", "a second YAML document starts at line"});
  ExpectError([&] { ReadCalibrationYaml(dir.Write("docs.yaml", "a: 1\n---\nb: 2\n")); },
              {"docs.yaml", "a second YAML document starts at line 2"});
  ExpectError([&] { ReadCalibrationYaml(dir.Write("dash.yaml", "----x\n\n- 1\n-")); },
              {"dash.yaml", "line 1 starts with '---' but is not a document marker"});
  // Nesting without bound overflowed the stack (fuzz_calibration).
  ExpectError(
      [&] {
        ReadCalibrationYaml(dir.Write(
            "deep.yaml", "image_width: 640\nimage_height: 480\nM1: " + std::string(20, '[') + "1" +
                             std::string(20, ']') + "\n"));
      },
      {"deep.yaml", "M1 nests sequences or maps more than 3 levels deep"});
  const std::string ended =
      dir.Write("ended.yaml", "%YAML:1.0\n---\nT_BS:\n  cols: 4\n...\n# end\n");
  try {  // A document end marker with only comments after it is fine.
    ReadEurocSensors(ended, ended);
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()).find("document end"), std::string::npos) << e.what();
  }
  const std::string euroc = dir.Write("ok.yaml", "%YAML:1.0\n---\n# comment\nT_BS:\n  cols: 4\n");
  try {  // Directives, document markers and comments before the first key are no content.
    ReadEurocSensors(euroc, euroc);
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()).find("indented"), std::string::npos) << e.what();
  }
}

// Found by tests/fuzz: an image size beyond int's range is refused naming the field (the
// conversion to int was undefined behaviour).
TEST(CalibrationReaders, RejectImageSizesBeyondInt) {
  TempDir dir;
  const std::string good_path = (dir.path() / "good.yaml").string();
  WriteCalibrationYaml(ExampleCalibration(), good_path);
  std::ifstream in(good_path);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  text.replace(text.find("image_width: 640"), 16, "image_width: 1e300");
  ExpectError([&] { ReadCalibrationYaml(dir.Write("wide.yaml", text)); },
              {"wide.yaml", "image_width", "not an image size"});
  const std::string cam =
      "  camera_model: pinhole\n  distortion_coeffs: [0.1, 0.01, 0, 0]\n"
      "  distortion_model: radtan\n  intrinsics: [450, 450, 376, 240]\n";
  const std::string chain = "cam0:\n" + cam + "  resolution: [752, -1e20]\ncam1:\n" + cam +
                            "  resolution: [752, 480]\n  T_cn_cnm1:\n  - [1, 0, 0, -0.1]\n"
                            "  - [0, 1, 0, 0]\n  - [0, 0, 1, 0]\n  - [0, 0, 0, 1]\n";
  ExpectError([&] { ReadKalibrCamchain(dir.Write("tall.yaml", chain)); },
              {"tall.yaml", "cam0", "resolution", "not an image size"});
}

TEST(EurocSensors, ReadsTheRealSensorYamls) {
  REQUIRE_SHARED_DATA("euroc_v1_01_micro");
  const fs::path mav0 = SharedData() / "euroc_v1_01_micro/mav0";
  const StereoCalibration c =
      ReadEurocSensors((mav0 / "cam0/sensor.yaml").string(), (mav0 / "cam1/sensor.yaml").string());
  EXPECT_EQ(c.left.width, 752);
  EXPECT_EQ(c.right.height, 480);
  EXPECT_DOUBLE_EQ(c.left.fx, 458.654);
  EXPECT_DOUBLE_EQ(c.left.fy, 457.296);
  EXPECT_DOUBLE_EQ(c.left.cx, 367.215);
  EXPECT_DOUBLE_EQ(c.left.cy, 248.375);
  EXPECT_DOUBLE_EQ(c.right.fx, 457.587);
  EXPECT_DOUBLE_EQ(c.right.cx, 379.999);
  ASSERT_EQ(c.left.distortion.size(), 4u);
  EXPECT_DOUBLE_EQ(c.left.distortion[0], -0.28340811);
  EXPECT_DOUBLE_EQ(c.left.distortion[3], 1.76187114e-05);
  EXPECT_DOUBLE_EQ(c.right.distortion[2], -0.00010473);
  // The body-frame extrinsics give the same rig as Kalibr's T_cn_cnm1 (within calibration noise).
  EXPECT_NEAR(c.BaselineM(), 0.110, 0.0005);
  EXPECT_NEAR(c.right_from_left_t[0], -0.110, 0.001);
  EXPECT_NEAR(c.right_from_left_t[1], 0.0004, 0.001);
  EXPECT_NEAR(c.right_from_left_R(1, 2), 0.0142, 0.001);
}

TEST(OpenCvStereoCalib, ReadsTheChessboardCalibration) {
  REQUIRE_SHARED_DATA("stereo_chessboard");
  const fs::path dir = SharedData() / "stereo_chessboard";
  const StereoCalibration c = ReadOpenCvStereoCalib((dir / "intrinsics.yml").string(),
                                                    (dir / "extrinsics.yml").string(), 0.001);
  EXPECT_EQ(c.left.width, 0);  // The files do not say; Capture takes it from the images.
  EXPECT_DOUBLE_EQ(c.left.fx, 5.1805160946433762e+02);
  EXPECT_DOUBLE_EQ(c.left.cx, 3.1388127793166115e+02);
  EXPECT_DOUBLE_EQ(c.right.cy, 2.6149946533917870e+02);
  ASSERT_EQ(c.left.distortion.size(), 14u);
  EXPECT_DOUBLE_EQ(c.left.distortion[4], -1.3990433418154335e-01);
  EXPECT_DOUBLE_EQ(c.right.distortion[7], -6.3690978055315400e-02);
  EXPECT_DOUBLE_EQ(c.right_from_left_R(0, 1), 3.6183684149507275e-02);
  EXPECT_NEAR(c.right_from_left_t[0], 0.091204379214855877, 1e-15);
  EXPECT_NEAR(c.right_from_left_t[2], 0.012201294785624963, 1e-15);
  ExpectError(
      [&] {
        ReadOpenCvStereoCalib((dir / "intrinsics.yml").string(), (dir / "intrinsics.yml").string(),
                              1.0);
      },
      {"intrinsics.yml", "missing field 'R'"});
  ExpectError(
      [&] {
        ReadOpenCvStereoCalib((dir / "intrinsics.yml").string(), (dir / "extrinsics.yml").string(),
                              0.0);
      },
      {"unit"});
}

}  // namespace
}  // namespace aerograsp
