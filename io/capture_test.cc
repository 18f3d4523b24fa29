#include "io/capture.h"

#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "io/error.h"
#include "io/options.h"
#include "io/testing/test_util.h"

namespace aerograsp {
namespace {

namespace fs = std::filesystem;
using testing_util::ExpectError;
using testing_util::SharedData;
using testing_util::TempDir;

StereoCalibration SmallCalibration(int w = 64, int h = 48) {
  StereoCalibration c;
  c.left = {w, h, 60.0, 60.0, w / 2.0, h / 2.0, {}};
  c.right = c.left;
  c.right_from_left_t = {-0.1, 0, 0};
  return c;
}

// Image whose pixels encode (frame, camera): constant value 10 * frame + 100 * camera + 5.
cv::Mat Level(int w, int h, int frame, int camera) {
  return cv::Mat(h, w, CV_8UC1, cv::Scalar(10 * frame + 100 * camera + 5));
}

// calibration.yaml + left/ + right/ with `n` frames of w x h.
void WriteFolders(const fs::path& root, int n, int w = 64, int h = 48) {
  fs::create_directories(root / "left");
  fs::create_directories(root / "right");
  WriteCalibrationYaml(SmallCalibration(w, h), (root / "calibration.yaml").string());
  for (int i = 0; i < n; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.png", i);
    cv::imwrite((root / "left" / name).string(), Level(w, h, i, 0));
    cv::imwrite((root / "right" / name).string(), Level(w, h, i, 1));
  }
}

TEST(Capture, OpensTheFoldersLayoutAndReadsFrames) {
  TempDir dir;
  WriteFolders(dir.path(), 3);
  const auto capture = Capture::Open(dir.str());
  EXPECT_EQ(capture->format(), "folders");
  EXPECT_EQ(capture->layout(), "folders");
  EXPECT_EQ(capture->calibration_format(), "calibration.yaml");
  ASSERT_EQ(capture->size(), 3u);
  EXPECT_EQ(capture->frame_name(2), "000002.png");
  EXPECT_EQ(capture->LeftImageName(1), "left/000001.png");
  EXPECT_EQ(capture->RightImageName(1), "right/000001.png");
  EXPECT_DOUBLE_EQ(capture->calibration().BaselineM(), 0.1);
  EXPECT_TRUE(capture->warnings().empty());
  const StereoFrame f = capture->Read(2);
  EXPECT_EQ(f.name, "000002.png");
  EXPECT_EQ(f.left.type(), CV_8UC1);
  EXPECT_EQ(f.left.at<uint8_t>(10, 10), 25);
  EXPECT_EQ(f.right.at<uint8_t>(10, 10), 125);
  EXPECT_THROW(capture->Read(3), Error);
}

TEST(Capture, ReadIsThreadSafeForFolders) {
  TempDir dir;
  WriteFolders(dir.path(), 8);
  const auto capture = Capture::Open(dir.str());
  std::atomic<int> wrong{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int k = 0; k < 16; ++k) {
        const int i = (t * 3 + k) % 8;
        const StereoFrame f = capture->Read(static_cast<size_t>(i));
        if (f.left.at<uint8_t>(0, 0) != 10 * i + 5 || f.right.at<uint8_t>(0, 0) != 10 * i + 105)
          ++wrong;
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(wrong.load(), 0);
}

TEST(Capture, RejectsBadFolderCaptures) {
  {
    TempDir dir;
    WriteFolders(dir.path(), 3);
    fs::remove(dir.path() / "right" / "000001.png");
    ExpectError([&] { Capture::Open(dir.str()); }, {"unpaired", "000001.png", "left/", "right/"});
  }
  {
    TempDir dir;
    WriteFolders(dir.path(), 2);
    fs::remove_all(dir.path() / "right");
    ExpectError([&] { Capture::Open(dir.str()); }, {dir.str(), "no right/"});
  }
  {
    TempDir dir;
    WriteFolders(dir.path(), 2);
    fs::remove(dir.path() / "calibration.yaml");
    ExpectError([&] { Capture::Open(dir.str()); }, {dir.str(), "no calibration found"});
  }
  {
    TempDir dir;
    fs::create_directories(dir.path() / "left");
    fs::create_directories(dir.path() / "right");
    WriteCalibrationYaml(SmallCalibration(), (dir.path() / "calibration.yaml").string());
    ExpectError([&] { Capture::Open(dir.str()); }, {"hold no images"});
  }
  {  // Images of a size the calibration does not describe.
    TempDir dir;
    WriteFolders(dir.path(), 2);
    WriteCalibrationYaml(SmallCalibration(80, 48), (dir.path() / "calibration.yaml").string());
    ExpectError([&] { Capture::Open(dir.str()); }, {"000000.png", "64x48", "describes 80x48"});
  }
  {  // A later frame of another size is caught by Read.
    TempDir dir;
    WriteFolders(dir.path(), 3);
    cv::imwrite((dir.path() / "right" / "000002.png").string(), Level(32, 48, 2, 1));
    const auto capture = Capture::Open(dir.str());
    EXPECT_NO_THROW(capture->Read(1));
    ExpectError([&] { capture->Read(2); }, {"right/000002.png", "32x48"});
  }
  {  // An unreadable image.
    TempDir dir;
    WriteFolders(dir.path(), 3);
    std::ofstream(dir.path() / "left" / "000001.png") << "not a png";
    const auto capture = Capture::Open(dir.str());
    ExpectError([&] { capture->Read(1); }, {"left/000001.png", "unreadable"});
    std::ofstream(dir.path() / "left" / "000000.png") << "not a png";
    ExpectError([&] { Capture::Open(dir.str()); }, {"left/000000.png", "unreadable"});
  }
  {  // Malformed / incomplete calibration.
    TempDir dir;
    WriteFolders(dir.path(), 2);
    std::ofstream(dir.path() / "calibration.yaml")
        << "%YAML:1.0\nimage_width: 64\nimage_height: 48\n";
    ExpectError([&] { Capture::Open(dir.str()); }, {"calibration.yaml", "missing field 'M1'"});
  }
  {  // Non-positive focal length.
    TempDir dir;
    WriteFolders(dir.path(), 2);
    StereoCalibration c = SmallCalibration();
    c.right.fy = 0;
    WriteCalibrationYaml(c, (dir.path() / "calibration.yaml").string());
    ExpectError([&] { Capture::Open(dir.str()); },
                {"calibration.yaml", "right camera", "focal length"});
  }
  {  // Zero baseline.
    TempDir dir;
    WriteFolders(dir.path(), 2);
    StereoCalibration c = SmallCalibration();
    c.right_from_left_t = {0, 0, 0};
    WriteCalibrationYaml(c, (dir.path() / "calibration.yaml").string());
    ExpectError([&] { Capture::Open(dir.str()); }, {"calibration.yaml", "baseline is zero"});
  }
  ExpectError([] { Capture::Open("/nonexistent/capture"); }, {"/nonexistent/capture", "no such"});
  {
    TempDir dir;
    ExpectError([&] { Capture::Open(dir.str()); }, {dir.str(), "no stereo images found"});
  }
  {
    CaptureOptions bad;
    bad.calib_unit = 0;
    std::string error;
    EXPECT_FALSE(bad.Check(&error));
    EXPECT_NE(error.find("calib_unit"), std::string::npos);
  }
}

TEST(Capture, WarnsAboutImplausibleBaselines) {
  TempDir dir;
  WriteFolders(dir.path(), 1);
  StereoCalibration c = SmallCalibration();
  c.right_from_left_t = {-120, 0, 0};  // Millimetres written as metres.
  WriteCalibrationYaml(c, (dir.path() / "calibration.yaml").string());
  const auto capture = Capture::Open(dir.str());
  ASSERT_EQ(capture->warnings().size(), 1u);
  EXPECT_NE(capture->warnings()[0].find("baseline 120 m looks implausible"), std::string::npos);
}

TEST(Capture, ReadsSideBySideFrames) {
  TempDir dir;
  fs::create_directories(dir.path() / "frames");
  WriteCalibrationYaml(SmallCalibration(), (dir.path() / "calibration.yaml").string());
  for (int i = 0; i < 2; ++i) {
    cv::Mat sbs;
    cv::hconcat(Level(64, 48, i, 0), Level(64, 48, i, 1), sbs);
    cv::imwrite((dir.path() / "frames" / ("f" + std::to_string(i) + ".png")).string(), sbs);
  }
  const auto capture = Capture::Open(dir.str());
  EXPECT_EQ(capture->format(), "side-by-side");
  ASSERT_EQ(capture->size(), 2u);
  EXPECT_EQ(capture->LeftImageName(1), "left/f1.png");
  const StereoFrame f = capture->Read(1);
  EXPECT_EQ(f.left.size(), cv::Size(64, 48));
  EXPECT_EQ(f.left.at<uint8_t>(5, 63), 15);
  EXPECT_EQ(f.right.at<uint8_t>(5, 0), 115);
  // A frame that is not twice as wide as the calibration.
  cv::imwrite((dir.path() / "frames" / "f1.png").string(), Level(64, 48, 1, 0));
  ExpectError([&] { capture->Read(1); },
              {"frames/f1.png", "side-by-side image is 64x48", "two 64x48"});
}

TEST(Capture, ReadsSideBySideVideoInAnyOrderAndFromThreads) {
  TempDir dir;
  const fs::path video = dir.path() / "stereo.avi";
  {
    cv::VideoWriter writer(video.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10,
                           cv::Size(128, 48), true);
    ASSERT_TRUE(writer.isOpened()) << "OpenCV cannot write MJPG .avi here";
    for (int i = 0; i < 6; ++i) {
      cv::Mat sbs, bgr;
      cv::hconcat(Level(64, 48, i, 0), Level(64, 48, i, 1), sbs);
      cv::cvtColor(sbs, bgr, cv::COLOR_GRAY2BGR);
      writer.write(bgr);
    }
  }
  WriteCalibrationYaml(SmallCalibration(), (dir.path() / "calibration.yaml").string());
  for (const std::string& path : {video.string(), dir.str()}) {
    const auto capture = Capture::Open(path);
    EXPECT_EQ(capture->format(), "side-by-side-video");
    ASSERT_EQ(capture->size(), 6u);
    EXPECT_EQ(capture->frame_name(4), "000004.png");
    for (size_t i : {4u, 1u, 2u, 5u, 0u}) {
      const StereoFrame f = capture->Read(i);
      EXPECT_NEAR(cv::mean(f.left)[0], 10.0 * i + 5, 3) << path << " frame " << i;
      EXPECT_NEAR(cv::mean(f.right)[0], 10.0 * i + 105, 3) << path << " frame " << i;
    }
    std::atomic<int> wrong{0};
    std::vector<std::thread> threads;
    for (int t = 0; t < 3; ++t) {
      threads.emplace_back([&, t] {
        for (int k = 0; k < 6; ++k) {
          const size_t i = static_cast<size_t>((t + k) % 6);
          if (std::abs(cv::mean(capture->Read(i).left)[0] - (10.0 * i + 5)) > 3) ++wrong;
        }
      });
    }
    for (auto& th : threads) th.join();
    EXPECT_EQ(wrong.load(), 0);
  }
}

// One camera's frames as an MJPG .avi: frame i has level 10 * i + 100 * camera + 5.
void WriteLevelVideo(const fs::path& path, int frames, int camera) {
  cv::VideoWriter writer(path.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10,
                         cv::Size(64, 48), true);
  ASSERT_TRUE(writer.isOpened()) << "OpenCV cannot write MJPG .avi here";
  for (int i = 0; i < frames; ++i) {
    cv::Mat bgr;
    cv::cvtColor(Level(64, 48, i, camera), bgr, cv::COLOR_GRAY2BGR);
    writer.write(bgr);
  }
}

TEST(Capture, ReadsTwoVideosInSyncInAnyOrderAndFromThreads) {
  TempDir dir;
  WriteLevelVideo(dir.path() / "left.avi", 12, 0);
  WriteLevelVideo(dir.path() / "right.avi", 12, 1);
  WriteCalibrationYaml(SmallCalibration(), (dir.path() / "calibration.yaml").string());
  const auto capture = Capture::Open(dir.str());
  EXPECT_EQ(capture->format(), "two-videos");
  ASSERT_EQ(capture->size(), 12u);
  EXPECT_EQ(capture->frame_name(11), "000011.png");
  EXPECT_EQ(capture->LeftImageName(3), "left/000003.png");
  EXPECT_TRUE(capture->warnings().empty());
  // Backwards, forwards, repeated: always the frame asked for, in both cameras.
  for (size_t i : {11u, 3u, 4u, 4u, 0u, 10u, 9u, 1u}) {
    const StereoFrame f = capture->Read(i);
    EXPECT_NEAR(cv::mean(f.left)[0], 10.0 * i + 5, 3) << "frame " << i;
    EXPECT_NEAR(cv::mean(f.right)[0], 10.0 * i + 105, 3) << "frame " << i;
  }
  std::atomic<int> wrong{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 2; ++t) {
    threads.emplace_back([&, t] {
      for (int k = t; k < 12; k += 2) {
        const StereoFrame f = capture->Read(static_cast<size_t>(k));
        if (std::abs(cv::mean(f.left)[0] - (10.0 * k + 5)) > 3 ||
            std::abs(cv::mean(f.right)[0] - (10.0 * k + 105)) > 3)
          ++wrong;
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(wrong.load(), 0);
  // Frame names are stable across openings.
  EXPECT_EQ(Capture::Open(dir.str())->frame_name(7), capture->frame_name(7));
}

TEST(Capture, TwoVideosOfUnequalLengthOrOtherNames) {
  TempDir dir;
  WriteLevelVideo(dir.path() / "cam_a.avi", 7, 0);
  WriteLevelVideo(dir.path() / "cam_b.avi", 5, 1);
  WriteCalibrationYaml(SmallCalibration(), (dir.path() / "calibration.yaml").string());
  ExpectError([&] { Capture::Open(dir.str()); }, {"none named left.* + right.*"});
  CaptureOptions options;
  options.left_video = "cam_a.avi";
  options.right_video = (dir.path() / "cam_b.avi").string();
  const auto capture = Capture::Open(dir.str(), options);
  EXPECT_EQ(capture->format(), "two-videos");
  ASSERT_EQ(capture->size(), 5u);
  ASSERT_EQ(capture->warnings().size(), 1u);
  EXPECT_NE(capture->warnings()[0].find("cam_a.avi has 7 frames and cam_b.avi 5"),
            std::string::npos);
  EXPECT_NEAR(cv::mean(capture->Read(4).right)[0], 145, 3);
  options.right_video = "missing.avi";
  ExpectError([&] { Capture::Open(dir.str(), options); }, {"missing.avi: no such video file"});
  options.right_video.clear();
  ExpectError([&] { Capture::Open(dir.str(), options); }, {"must be given together"});
  // A calibration of another size is named with the video and frame.
  WriteCalibrationYaml(SmallCalibration(80, 48), (dir.path() / "calibration.yaml").string());
  options.right_video = "cam_b.avi";
  ExpectError([&] { Capture::Open(dir.str(), options); }, {"cam_a.avi frame 0: image is 64x48"});
}

// ---------------------------------------------------------------------------------------------
// Masks.

// A w x h mask with the columns x < black_cols at 0 and the rest at `value`.
cv::Mat MaskImage(int w, int h, int black_cols, int value) {
  cv::Mat mask(h, w, CV_8UC1, cv::Scalar(value));
  mask.colRange(0, black_cols).setTo(0);
  return mask;
}

// Writes `mask` to `file` (inside `root`), creating its folders.
void WriteMask(const fs::path& root, const std::string& file, const cv::Mat& mask) {
  fs::create_directories((root / file).parent_path());
  ASSERT_TRUE(cv::imwrite((root / file).string(), mask)) << file;
}

bool HasWarning(const Capture& capture, const std::string& part) {
  for (const auto& w : capture.warnings()) {
    if (w.find(part) != std::string::npos) return true;
  }
  return false;
}

TEST(CaptureMasks, FoldersWithColmapAndSameNameMasksForSomeFrames) {
  TempDir dir;
  WriteFolders(dir.path(), 4);
  const fs::path masks = dir.path() / "masks";
  WriteMask(masks, "left/000000.png.png", MaskImage(64, 48, 10, 255));  // COLMAP's name.
  WriteMask(masks, "left/000001.png", MaskImage(64, 48, 20, 100));      // The image's own name.
  WriteMask(masks, "left/000002.png.png", MaskImage(64, 48, 5, 200));   // Both: COLMAP's wins.
  WriteMask(masks, "left/000002.png", MaskImage(64, 48, 30, 50));
  // A colour mask is read as greyscale: black stays 0, red becomes nonzero.
  cv::Mat colour(48, 64, CV_8UC3, cv::Scalar(0, 0, 255));
  colour.colRange(0, 40).setTo(cv::Scalar(0, 0, 0));
  WriteMask(masks, "right/000000.png.png", colour);
  WriteMask(masks, "right/000002.png", MaskImage(64, 48, 8, 255));
  const auto capture = Capture::Open(dir.str());
  EXPECT_TRUE(capture->has_masks());
  EXPECT_EQ(capture->masks_dir(), masks.string());
  // Frames 0 and 2 have both masks; frame 1 lacks its right one, frame 3 both.
  ASSERT_EQ(capture->warnings().size(), 1u);
  const std::string& w = capture->warnings()[0];
  for (const std::string& part : std::vector<std::string>{
           masks.string() + ": masks for 2 of 4 frames", "left images 3 of 4",
           "right images 2 of 4", "first missing: " + (masks / "right/000001.png.png").string()}) {
    EXPECT_NE(w.find(part), std::string::npos) << "warning '" << w << "' lacks '" << part << "'";
  }

  const StereoFrame f0 = capture->Read(0);
  ASSERT_EQ(f0.left_mask.type(), CV_8UC1);
  EXPECT_EQ(f0.left_mask.size(), f0.left.size());
  EXPECT_EQ(f0.left_mask.at<uint8_t>(5, 9), 0);
  EXPECT_EQ(f0.left_mask.at<uint8_t>(5, 10), 255);
  ASSERT_EQ(f0.right_mask.type(), CV_8UC1);
  EXPECT_EQ(f0.right_mask.at<uint8_t>(5, 39), 0);
  EXPECT_GT(f0.right_mask.at<uint8_t>(5, 40), 0);
  EXPECT_EQ(f0.left.at<uint8_t>(5, 5), 5);  // The images are unchanged by their masks.

  const StereoFrame f1 = capture->Read(1);
  ASSERT_FALSE(f1.left_mask.empty());
  EXPECT_EQ(f1.left_mask.at<uint8_t>(5, 19), 0);
  EXPECT_EQ(f1.left_mask.at<uint8_t>(5, 20), 100);
  EXPECT_TRUE(f1.right_mask.empty());

  const StereoFrame f2 = capture->Read(2);
  ASSERT_FALSE(f2.left_mask.empty());
  EXPECT_EQ(f2.left_mask.at<uint8_t>(5, 5), 200);  // From 000002.png.png, not 000002.png.
  EXPECT_EQ(cv::countNonZero(f2.left_mask == 0), 5 * 48);
  ASSERT_FALSE(f2.right_mask.empty());
  EXPECT_EQ(f2.right_mask.at<uint8_t>(5, 8), 255);

  const StereoFrame f3 = capture->Read(3);
  EXPECT_TRUE(f3.left_mask.empty());
  EXPECT_TRUE(f3.right_mask.empty());
}

TEST(CaptureMasks, NoMasksFolderNoWarningAndAnEmptyFolderWarns) {
  TempDir dir;
  WriteFolders(dir.path(), 3);
  {
    const auto capture = Capture::Open(dir.str());
    EXPECT_FALSE(capture->has_masks());
    EXPECT_EQ(capture->masks_dir(), "");
    EXPECT_TRUE(capture->warnings().empty());
    const StereoFrame f = capture->Read(1);
    EXPECT_TRUE(f.left_mask.empty());
    EXPECT_TRUE(f.right_mask.empty());
  }
  fs::create_directories(dir.path() / "masks");
  {
    const auto capture = Capture::Open(dir.str());
    EXPECT_FALSE(capture->has_masks());
    EXPECT_EQ(capture->masks_dir(), (dir.path() / "masks").string());
    ASSERT_EQ(capture->warnings().size(), 1u);
    const std::string& w = capture->warnings()[0];
    EXPECT_NE(w.find("masks for 0 of 3 frames"), std::string::npos) << w;
    EXPECT_NE(w.find((dir.path() / "masks/left/000000.png.png").string()), std::string::npos) << w;
    EXPECT_TRUE(capture->Read(0).left_mask.empty());
  }
  // Every image masked: no warning.
  for (int i = 0; i < 3; ++i) {
    const std::string name = "00000" + std::to_string(i) + ".png";
    WriteMask(dir.path() / "masks", "left/" + name + ".png", MaskImage(64, 48, 1, 255));
    WriteMask(dir.path() / "masks", "right/" + name, MaskImage(64, 48, 1, 255));
  }
  const auto capture = Capture::Open(dir.str());
  EXPECT_TRUE(capture->has_masks());
  EXPECT_TRUE(capture->warnings().empty()) << capture->warnings()[0];
  EXPECT_FALSE(capture->Read(2).right_mask.empty());
}

TEST(CaptureMasks, WrongSizeOrUnreadableMasksThrowNamingTheFile) {
  TempDir dir;
  WriteFolders(dir.path(), 3);
  const fs::path masks = dir.path() / "masks";
  WriteMask(masks, "left/000000.png.png", MaskImage(64, 48, 1, 255));
  WriteMask(masks, "left/000001.png.png", MaskImage(32, 48, 1, 255));
  fs::create_directories(masks / "right");
  std::ofstream(masks / "right" / "000002.png.png") << "not a png";
  const auto capture = Capture::Open(dir.str());
  EXPECT_NO_THROW(capture->Read(0));
  ExpectError([&] { capture->Read(1); }, {(masks / "left/000001.png.png").string(), "mask is 32x48",
                                          "its image left/000001.png is 64x48"});
  ExpectError([&] { capture->Read(2); },
              {(masks / "right/000002.png.png").string(), "unreadable mask"});
  // A bad first mask is caught by Open, like a bad first image.
  WriteMask(masks, "left/000000.png.png", MaskImage(64, 24, 1, 255));
  ExpectError([&] { Capture::Open(dir.str()); },
              {(masks / "left/000000.png.png").string(), "mask is 64x24", "64x48"});
}

TEST(CaptureMasks, TwoVideosUseTheSyntheticNamesFrameByFrame) {
  TempDir dir;
  WriteLevelVideo(dir.path() / "left.avi", 6, 0);
  WriteLevelVideo(dir.path() / "right.avi", 6, 1);
  WriteCalibrationYaml(SmallCalibration(), (dir.path() / "calibration.yaml").string());
  // Frame i's masks black out i + 1 columns (left) and i + 2 columns (right, same-name files).
  for (int i = 0; i < 6; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.png", i);
    WriteMask(dir.path() / "masks", std::string("left/") + name + ".png",
              MaskImage(64, 48, i + 1, 255));
    WriteMask(dir.path() / "masks", std::string("right/") + name, MaskImage(64, 48, i + 2, 255));
  }
  const auto capture = Capture::Open(dir.str());
  EXPECT_EQ(capture->format(), "two-videos");
  EXPECT_TRUE(capture->has_masks());
  EXPECT_TRUE(capture->warnings().empty());
  for (size_t i : {4u, 1u, 5u, 0u, 3u}) {
    const StereoFrame f = capture->Read(i);
    EXPECT_NEAR(cv::mean(f.left)[0], 10.0 * i + 5, 3) << "frame " << i;
    ASSERT_FALSE(f.left_mask.empty()) << "frame " << i;
    ASSERT_FALSE(f.right_mask.empty()) << "frame " << i;
    EXPECT_EQ(cv::countNonZero(f.left_mask == 0), static_cast<int>(i + 1) * 48) << "frame " << i;
    EXPECT_EQ(cv::countNonZero(f.right_mask == 0), static_cast<int>(i + 2) * 48) << "frame " << i;
  }
}

TEST(CaptureMasks, SideBySideFramesUseTheSyntheticNames) {
  TempDir dir;
  fs::create_directories(dir.path() / "frames");
  WriteCalibrationYaml(SmallCalibration(), (dir.path() / "calibration.yaml").string());
  cv::Mat sbs;
  cv::hconcat(Level(64, 48, 0, 0), Level(64, 48, 0, 1), sbs);
  cv::imwrite((dir.path() / "frames" / "f0.png").string(), sbs);
  WriteMask(dir.path() / "masks", "left/f0.png.png", MaskImage(64, 48, 3, 255));
  WriteMask(dir.path() / "masks", "right/f0.png.png", MaskImage(64, 48, 4, 255));
  const auto capture = Capture::Open(dir.str());
  EXPECT_TRUE(capture->warnings().empty());
  const StereoFrame f = capture->Read(0);
  EXPECT_EQ(cv::countNonZero(f.left_mask == 0), 3 * 48);
  EXPECT_EQ(cv::countNonZero(f.right_mask == 0), 4 * 48);
}

TEST(CaptureMasks, TheMasksOptionPointsElsewhere) {
  TempDir dir, elsewhere;
  WriteFolders(dir.path(), 2);
  // masks/ in the capture is passed over when the option names another folder.
  WriteMask(dir.path() / "masks", "left/000000.png.png", MaskImage(64, 48, 1, 255));
  WriteMask(elsewhere.path(), "left/000000.png.png", MaskImage(64, 48, 7, 255));
  WriteMask(elsewhere.path(), "right/000001.png", MaskImage(64, 48, 9, 255));
  CaptureOptions options;
  options.masks = elsewhere.str();
  {
    const auto capture = Capture::Open(dir.str(), options);
    EXPECT_EQ(capture->masks_dir(), elsewhere.str());
    EXPECT_TRUE(capture->has_masks());
    EXPECT_TRUE(HasWarning(*capture, "masks for 0 of 2 frames")) << capture->warnings().size();
    EXPECT_EQ(cv::countNonZero(capture->Read(0).left_mask == 0), 7 * 48);
    EXPECT_TRUE(capture->Read(0).right_mask.empty());
    EXPECT_EQ(cv::countNonZero(capture->Read(1).right_mask == 0), 9 * 48);
  }
  // Relative to the capture folder.
  WriteMask(dir.path() / "sam_masks", "right/000000.png.png", MaskImage(64, 48, 2, 255));
  options.masks = "sam_masks";
  {
    const auto capture = Capture::Open(dir.str(), options);
    EXPECT_EQ(capture->masks_dir(), (dir.path() / "sam_masks").string());
    EXPECT_EQ(cv::countNonZero(capture->Read(0).right_mask == 0), 2 * 48);
    EXPECT_TRUE(capture->Read(0).left_mask.empty());
  }
  options.masks = "no_such_masks";
  ExpectError([&] { Capture::Open(dir.str(), options); },
              {"capture.masks", (dir.path() / "no_such_masks").string(), "no such folder"});
  // Registered like the other capture options.
  OptionRegistry registry;
  CaptureOptions registered;
  registered.Register(&registry);
  const OptionRegistry::Entry* entry = registry.Find("capture.masks");
  ASSERT_NE(entry, nullptr);
  OptionRegistry::SetFromText(*entry, "my/masks");
  EXPECT_EQ(registered.masks, "my/masks");
}

TEST(Capture, ReadsTheRealTeaBoxRecordingAsShipped) {
  REQUIRE_SHARED_DATA("visp_teabox_stereo");
  const auto capture = Capture::Open((SharedData() / "visp_teabox_stereo").string());
  EXPECT_EQ(capture->format(), "two-videos");
  EXPECT_EQ(capture->size(), 121u);
  EXPECT_NEAR(capture->calibration().BaselineM(), 0.0619, 0.0005);
  const StereoFrame last = capture->Read(120);
  EXPECT_EQ(last.left.size(), cv::Size(640, 480));
  // The two cameras show different images (not one file twice) that change over time.
  const StereoFrame first = capture->Read(0);
  EXPECT_GT(cv::norm(first.left, first.right, cv::NORM_L1) / first.left.total(), 5.0);
  EXPECT_GT(cv::norm(first.left, last.left, cv::NORM_L1) / first.left.total(), 2.0);
}

TEST(Capture, ReadsOpenCvStereoCalibWithTheImageSizeFromTheImages) {
  REQUIRE_SHARED_DATA("stereo_chessboard");
  TempDir dir;
  WriteFolders(dir.path(), 2, 640, 512);
  fs::remove(dir.path() / "calibration.yaml");
  fs::copy_file(SharedData() / "stereo_chessboard/intrinsics.yml", dir.path() / "intrinsics.yml");
  ExpectError([&] { Capture::Open(dir.str()); }, {"extrinsics.yml", "missing"});
  fs::copy_file(SharedData() / "stereo_chessboard/extrinsics.yml", dir.path() / "extrinsics.yml");
  {
    const auto capture = Capture::Open(dir.str());
    EXPECT_EQ(capture->format(), "folders+opencv-stereo-calib");
    EXPECT_EQ(capture->calibration().left.width, 640);
    EXPECT_EQ(capture->calibration().right.height, 512);
    EXPECT_NEAR(capture->calibration().BaselineM(), 92.1, 0.05);  // |T| = 92.1 units
    bool unit_warning = false;
    for (const auto& w : capture->warnings()) {
      unit_warning |= w.find("--capture.calib_unit") != std::string::npos;
    }
    EXPECT_TRUE(unit_warning);
  }
  CaptureOptions mm;
  mm.calib_unit = 0.001;
  const auto capture = Capture::Open(dir.str(), mm);
  EXPECT_NEAR(capture->calibration().BaselineM(), 0.0921, 0.00005);
  for (const auto& w : capture->warnings())
    EXPECT_EQ(w.find("implausible"), std::string::npos) << w;
}

TEST(Capture, ReadsTheRealChessboardFolder) {
  REQUIRE_SHARED_DATA("stereo_chessboard");
  CaptureOptions mm;
  mm.calib_unit = 0.001;
  const auto capture = Capture::Open((SharedData() / "stereo_chessboard").string(), mm);
  EXPECT_EQ(capture->format(), "flat-pairs+opencv-stereo-calib");
  ASSERT_EQ(capture->size(), 25u);
  EXPECT_EQ(capture->frame_name(0), "left01.jpg");
  EXPECT_EQ(capture->RightImageName(24), "right25.jpg");
  EXPECT_EQ(capture->calibration().left.width, 640);
  EXPECT_EQ(capture->calibration().left.height, 512);
  EXPECT_DOUBLE_EQ(capture->calibration().left.fx, 5.1805160946433762e+02);
  // T = [91.2, -2.6, 12.2]: the camera called right sits at -x of the one called left.
  bool swapped = false;
  for (const auto& w : capture->warnings()) swapped |= w.find("swapped") != std::string::npos;
  EXPECT_TRUE(swapped);
  const StereoFrame f = capture->Read(24);
  EXPECT_EQ(f.left.size(), cv::Size(640, 512));
  EXPECT_EQ(f.left.type(), CV_8UC1);
}

TEST(Capture, ReadsZedConfWithFolders) {
  REQUIRE_SHARED_DATA("calibration/zed_conf");
  TempDir dir;
  WriteFolders(dir.path(), 1, 672, 376);
  fs::remove(dir.path() / "calibration.yaml");
  fs::copy_file(SharedData() / "calibration/zed_conf/zed-cam-sn-1010.conf",
                dir.path() / "SN1010.conf");
  const auto capture = Capture::Open(dir.str());
  EXPECT_EQ(capture->format(), "folders+zed-conf");
  EXPECT_DOUBLE_EQ(capture->calibration().left.fx, 350.409);
  EXPECT_DOUBLE_EQ(capture->calibration().right.cx, 335.541);
  EXPECT_NEAR(capture->calibration().BaselineM(), 0.120, 1e-12);
  // Images of no ZED resolution.
  TempDir other;
  WriteFolders(other.path(), 1, 640, 480);
  fs::remove(other.path() / "calibration.yaml");
  fs::copy_file(dir.path() / "SN1010.conf", other.path() / "SN1010.conf");
  ExpectError([&] { Capture::Open(other.str()); }, {"SN1010.conf", "640x480"});
}

TEST(Capture, ReadsZedConfWithSideBySideFrames) {
  REQUIRE_SHARED_DATA("calibration/zed_conf");
  TempDir dir;
  fs::create_directories(dir.path() / "frames");
  fs::copy_file(SharedData() / "calibration/zed_conf/zed-cam-sn-1010.conf",
                dir.path() / "SN1010.conf");
  cv::Mat sbs;
  cv::hconcat(Level(1280, 720, 0, 0), Level(1280, 720, 0, 1), sbs);
  cv::imwrite((dir.path() / "frames" / "000000.png").string(), sbs);
  const auto capture = Capture::Open(dir.str());
  EXPECT_EQ(capture->format(), "side-by-side+zed-conf");
  EXPECT_EQ(capture->calibration().left.width, 1280);
  EXPECT_DOUBLE_EQ(capture->calibration().left.fx, 700.819);  // [LEFT_CAM_HD]
  const StereoFrame f = capture->Read(0);
  EXPECT_EQ(f.right.at<uint8_t>(0, 0), 105);
}

TEST(Capture, ReadsTheRealEurocFolder) {
  REQUIRE_SHARED_DATA("euroc_v1_01_micro");
  const auto capture = Capture::Open((SharedData() / "euroc_v1_01_micro").string());
  EXPECT_EQ(capture->format(), "euroc");
  ASSERT_EQ(capture->size(), 95u);  // cam1/data.csv lists 4 more rows whose images are absent.
  EXPECT_EQ(capture->frame_name(0), "1403715273262142976.png");
  EXPECT_EQ(capture->frame_name(94), "1403715277962142976.png");
  EXPECT_EQ(capture->LeftImageName(0), "mav0/cam0/data/1403715273262142976.png");
  EXPECT_EQ(capture->RightImageName(0), "mav0/cam1/data/1403715273262142976.png");
  ASSERT_EQ(capture->warnings().size(), 1u);
  EXPECT_NE(capture->warnings()[0].find("4 data.csv rows"), std::string::npos);
  EXPECT_DOUBLE_EQ(capture->calibration().left.fx, 458.654);
  const StereoFrame f = capture->Read(94);
  EXPECT_EQ(f.left.size(), cv::Size(752, 480));
  EXPECT_EQ(f.right.type(), CV_8UC1);
}

// A copy of the EuRoC layout with the real first frames, for layouts and failures.
void WriteEurocCopy(const fs::path& root, int n) {
  const fs::path src = SharedData() / "euroc_v1_01_micro/mav0";
  for (const char* cam : {"cam0", "cam1"}) {
    fs::create_directories(root / "mav0" / cam / "data");
    fs::copy_file(src / cam / "sensor.yaml", root / "mav0" / cam / "sensor.yaml");
    std::ifstream in(src / cam / "data.csv");
    std::ofstream out(root / "mav0" / cam / "data.csv");
    std::string line;
    int rows = 0;
    while (std::getline(in, line) && rows <= n) {
      out << line << "\n";
      if (line[0] == '#') continue;
      const std::string file = line.substr(line.find(',') + 1);
      fs::copy_file(src / cam / "data" / file, root / "mav0" / cam / "data" / file);
      ++rows;
      if (rows == n) break;
    }
  }
}

// Found by tests/fuzz: data.csv stamps at int64's limits pair without overflowing the 1 ms window
// (the arithmetic was undefined).
TEST(Capture, PairsEurocStampsAtTheInt64Limits) {
  TempDir dir;
  const std::string cam =
      "  camera_model: pinhole\n  distortion_coeffs: [0, 0, 0, 0]\n  distortion_model: radtan\n"
      "  intrinsics: [60, 60, 32, 24]\n  resolution: [64, 48]\n";
  dir.Write("camchain.yaml", "cam0:\n" + cam + "cam1:\n" + cam +
                                 "  T_cn_cnm1:\n  - [1, 0, 0, -0.1]\n  - [0, 1, 0, 0]\n"
                                 "  - [0, 0, 1, 0]\n  - [0, 0, 0, 1]\n");
  for (int c = 0; c < 2; ++c) {
    const fs::path data = dir.path() / "mav0" / ("cam" + std::to_string(c)) / "data";
    fs::create_directories(data);
    cv::imwrite((data / "a.png").string(), Level(64, 48, 0, c));
    cv::imwrite((data / "b.png").string(), Level(64, 48, 1, c));
    std::ofstream(data.parent_path() / "data.csv")
        << "#timestamp [ns],filename\n-9223372036854775808,a.png\n9223372036854775807,b.png\n";
  }
  const auto capture = Capture::Open(dir.str());
  ASSERT_EQ(capture->size(), 2u);
  EXPECT_EQ(capture->frame_name(0), "a.png");
  EXPECT_EQ(capture->frame_name(1), "b.png");
}

TEST(Capture, ReadsEurocWithAKalibrCamchainAndRejectsBrokenOnes) {
  REQUIRE_SHARED_DATA("euroc_v1_01_micro");
  REQUIRE_SHARED_DATA("calibration/kalibr_camchain");
  {
    TempDir dir;
    WriteEurocCopy(dir.path(), 3);
    fs::copy_file(SharedData() / "calibration/kalibr_camchain/euroc_camchain.yaml",
                  dir.path() / "camchain-euroc.yaml");
    const auto capture = Capture::Open(dir.str());
    EXPECT_EQ(capture->format(), "euroc+kalibr-camchain");
    EXPECT_EQ(capture->size(), 3u);
    EXPECT_DOUBLE_EQ(capture->calibration().left.fx, 461.3418503026154);
    // Opening mav0 itself works too.
    EXPECT_EQ(Capture::Open((dir.path() / "mav0").string())->size(), 3u);
  }
  {  // Without data.csv the file names are the timestamps.
    TempDir dir;
    WriteEurocCopy(dir.path(), 3);
    fs::remove(dir.path() / "mav0/cam0/data.csv");
    fs::remove(dir.path() / "mav0/cam1/data.csv");
    const auto capture = Capture::Open(dir.str());
    EXPECT_EQ(capture->size(), 3u);
    EXPECT_EQ(capture->frame_name(1), "1403715273312143104.png");
  }
  {  // An image listed in data.csv is missing while its partner exists.
    TempDir dir;
    WriteEurocCopy(dir.path(), 3);
    fs::remove(dir.path() / "mav0/cam1/data/1403715273312143104.png");
    ExpectError([&] { Capture::Open(dir.str()); },
                {"mav0/cam1/data/1403715273312143104.png", "missing"});
  }
  {  // An unpaired image.
    TempDir dir;
    WriteEurocCopy(dir.path(), 3);
    std::ofstream(dir.path() / "mav0/cam0/data.csv", std::ios::app)
        << "1403715279000000000,1403715279000000000.png\n";
    fs::copy_file(dir.path() / "mav0/cam0/data/1403715273262142976.png",
                  dir.path() / "mav0/cam0/data/1403715279000000000.png");
    ExpectError([&] { Capture::Open(dir.str()); }, {"unpaired", "1403715279000000000.png"});
  }
  {  // Malformed data.csv and sensor.yaml.
    TempDir dir;
    WriteEurocCopy(dir.path(), 2);
    std::ofstream(dir.path() / "mav0/cam1/data.csv", std::ios::app) << "garbage line\n";
    ExpectError([&] { Capture::Open(dir.str()); }, {"cam1/data.csv:4", "timestamp_ns,filename"});
    std::ofstream(dir.path() / "mav0/cam1/sensor.yaml") << "%YAML:1.0\nsensor_type: camera\n";
    ExpectError([&] { Capture::Open(dir.str()); },
                {"cam1/sensor.yaml", "missing field 'intrinsics'"});
  }
}

}  // namespace
}  // namespace aerograsp
