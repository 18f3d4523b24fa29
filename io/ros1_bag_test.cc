// Tests of ROS 1 bags as captures (io/ros1_bag.h): bags written with the rosbag storage library
// from samples/box_orbit as raw Image and as CompressedImage messages must give the folder
// capture's frames and calibration; bad bags give clear errors.
#include "io/ros1_bag.h"

#include <cstring>
#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "io/capture.h"
#include "io/error.h"
#include "io/testing/ros1_bag_writer.h"
#include "io/testing/test_util.h"

namespace aerograsp {
namespace {

namespace fs = std::filesystem;
using testing_util::ExpectError;
using testing_util::ExpectSameCalibration;
using testing_util::Ros1BagSpec;
using testing_util::TempDir;

fs::path BoxOrbit() {
  const char* root = std::getenv("AEROGRASP_SOURCE_DIR");
  return fs::path(root ? root : ".") / "samples" / "box_orbit";
}

std::unique_ptr<Capture> Folder() { return Capture::Open(BoxOrbit().string()); }

void Write(const fs::path& bag, const Ros1BagSpec& spec) {
  testing_util::WriteRos1Bag(*Folder(), bag.string(), spec);
}

void ExpectSameAsFolder(const Capture& bag, const Ros1BagSpec& spec) {
  const auto folder = Folder();
  ASSERT_EQ(bag.size(), folder->size());
  ExpectSameCalibration(bag.calibration(), folder->calibration());
  for (size_t i = 0; i < bag.size(); ++i) {
    const int64_t stamp = spec.start_ns + static_cast<int64_t>(i) * spec.period_ns;
    EXPECT_EQ(bag.frame_name(i), std::to_string(stamp) + ".png");
    EXPECT_EQ(bag.stamp_ns(i), stamp);
    EXPECT_EQ(bag.LeftImageName(i), "left/" + std::to_string(stamp) + ".png");
    const StereoFrame a = bag.Read(i), b = folder->Read(i);
    ASSERT_EQ(a.left.type(), b.left.type());
    ASSERT_EQ(a.left.size(), b.left.size());
    EXPECT_EQ(cv::norm(a.left, b.left, cv::NORM_INF), 0) << i;
    EXPECT_EQ(cv::norm(a.right, b.right, cv::NORM_INF), 0) << i;
  }
}

TEST(Ros1Bag, Supported) { EXPECT_TRUE(RosbagSupported()); }

TEST(Ros1Bag, RawImagesMatchTheFolderCapture) {
  TempDir dir;
  Ros1BagSpec spec;
  Write(dir.path() / "flight.bag", spec);
  EXPECT_TRUE(IsRos1Bag((dir.path() / "flight.bag").string()));
  const auto bag = Capture::Open((dir.path() / "flight.bag").string());
  EXPECT_EQ(bag->layout(), "ros1-bag");
  EXPECT_EQ(bag->format(), "ros1-bag");
  EXPECT_EQ(bag->calibration_format(), "camera-info");
  EXPECT_EQ(bag->path(), dir.str());
  EXPECT_EQ(bag->camera_frame_id(), "left_camera_optical_frame");
  EXPECT_NE(bag->calibration().source.find("/zed/zed_node/left/camera_info"), std::string::npos);
  EXPECT_TRUE(bag->warnings().empty()) << bag->warnings().front();
  ExpectSameAsFolder(*bag, spec);
}

TEST(Ros1Bag, CompressedImagesInAnLz4BagMatchTheFolderCapture) {
  TempDir dir;
  Ros1BagSpec spec;
  spec.compressed = true;
  spec.lz4 = true;
  spec.left_topic = "/stereo/left/image_raw/compressed";
  spec.right_topic = "/stereo/right/image_raw/compressed";
  // Not named .bag: found by its first line.
  Write(dir.path() / "flight.rosbag", spec);
  const auto bag = Capture::Open((dir.path() / "flight.rosbag").string());
  EXPECT_EQ(bag->format(), "ros1-bag");
  EXPECT_NE(bag->calibration().source.find("/stereo/left/camera_info"), std::string::npos);
  ExpectSameAsFolder(*bag, spec);
}

TEST(Ros1Bag, TopicsMissingOrGiven) {
  TempDir dir;
  Ros1BagSpec spec;
  spec.compressed = true;
  spec.frames = 2;
  spec.left_topic = "/a/image";
  spec.right_topic = "/b/image";
  Write(dir.path() / "f.bag", spec);
  const std::string bag = (dir.path() / "f.bag").string();
  ExpectError([&] { Capture::Open(bag); },
              {bag, "no stereo image topics", "/cam0/image_raw",
               "/a/image (sensor_msgs/CompressedImage)", "--capture.left_topic"});
  CaptureOptions o;
  o.left_topic = "/a/image";
  o.right_topic = "/b/image";
  EXPECT_EQ(Capture::Open(bag, o)->size(), 2u);
  o.right_topic = "/nope";
  ExpectError([&] { Capture::Open(bag, o); }, {"/nope", "not in the bag", "/b/image"});
  o.right_topic = "/a/camera_info";
  ExpectError([&] { Capture::Open(bag, o); },
              {"/a/camera_info", "sensor_msgs/CameraInfo", "not a sensor_msgs Image"});
}

TEST(Ros1Bag, NoCameraInfoNeedsACalibrationFile) {
  TempDir dir;
  Ros1BagSpec spec;
  spec.frames = 3;
  spec.left_topic = "/cam0/image_raw";
  spec.right_topic = "/cam1/image_raw";
  spec.camera_info = false;
  Write(dir.path() / "f.bag", spec);
  const std::string bag = (dir.path() / "f.bag").string();
  ExpectError([&] { Capture::Open(bag); }, {"no calibration", "/cam0/camera_info is absent",
                                            "/cam1/camera_info", "--capture.calibration"});
  CaptureOptions o;
  o.calibration = (BoxOrbit() / "calibration.yaml").string();
  const auto capture = Capture::Open(bag, o);
  EXPECT_EQ(capture->format(), "ros1-bag+calibration.yaml");
  EXPECT_EQ(capture->size(), 3u);
  ExpectSameCalibration(capture->calibration(), Folder()->calibration());
}

TEST(Ros1Bag, ImageSizeDiffersFromCameraInfo) {
  TempDir dir;
  Ros1BagSpec spec;
  spec.frames = 2;
  spec.info_width = 1280;
  Write(dir.path() / "f.bag", spec);
  ExpectError([&] { Capture::Open((dir.path() / "f.bag").string()); },
              {"topic /zed/zed_node/left/image_rect_color message 0", "received",
               "image is 960x540", "describes 1280x540"});
}

TEST(Ros1Bag, UnpairedMessagesAreCountedInAWarning) {
  TempDir dir;
  Ros1BagSpec spec;
  spec.compressed = true;
  spec.frames = 3;
  spec.extra_left = 2;
  spec.right_offset_ns = 4000000;  // Within the default 5 ms.
  Write(dir.path() / "f.bag", spec);
  const auto bag = Capture::Open((dir.path() / "f.bag").string());
  EXPECT_EQ(bag->size(), 3u);
  ASSERT_EQ(bag->warnings().size(), 1u);
  EXPECT_NE(bag->warnings()[0].find("2 /zed/zed_node/left/image_rect_color and 0"),
            std::string::npos)
      << bag->warnings()[0];
  CaptureOptions o;
  o.stamp_tolerance_ms = 2;
  ExpectError([&] { Capture::Open((dir.path() / "f.bag").string(), o); },
              {"no stereo pairs", "capture.stamp_tolerance_ms"});
}

TEST(Ros1Bag, Rgb8AndMono8AreConverted) {
  const StereoFrame ref = Folder()->Read(0);
  TempDir dir;
  const std::string path = (dir.path() / "f.bag").string();
  cv::Mat rgb, grey;
  cv::cvtColor(ref.left, rgb, cv::COLOR_BGR2RGB);
  cv::cvtColor(ref.right, grey, cv::COLOR_BGR2GRAY);
  {
    rosbag::Bag bag(path, rosbag::bagmode::Write);
    const int64_t t = 1700000000LL * 1000000000LL;
    bag.write("/cam0/image_raw", testing_util::RosTime(t),
              testing_util::Ros1Image(t, rgb, "cam0", "rgb8"));
    bag.write("/cam1/image_raw", testing_util::RosTime(t),
              testing_util::Ros1Image(t, grey, "cam1"));
  }
  CaptureOptions o;
  o.calibration = (BoxOrbit() / "calibration.yaml").string();
  const auto bag = Capture::Open(path, o);
  ASSERT_EQ(bag->size(), 1u);
  EXPECT_EQ(bag->camera_frame_id(), "cam0");
  const StereoFrame f = bag->Read(0);
  ASSERT_EQ(f.left.type(), CV_8UC3);
  ASSERT_EQ(f.right.type(), CV_8UC1);
  EXPECT_EQ(cv::norm(f.left, ref.left, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(f.right, grey, cv::NORM_INF), 0);
}

TEST(Ros1Bag, UnsupportedEncodingIsNamed) {
  TempDir dir;
  Ros1BagSpec spec;
  spec.frames = 1;
  spec.encoding = "yuv422";
  Write(dir.path() / "f.bag", spec);
  ExpectError([&] { Capture::Open((dir.path() / "f.bag").string()); },
              {"image encoding 'yuv422'", "/zed/zed_node/left/image_rect_color message 0"});
}

TEST(Ros1Bag, TruncatedBagNamesTheOffsets) {
  TempDir dir;
  Ros1BagSpec spec;
  spec.compressed = true;
  spec.frames = 10;
  const fs::path bag = dir.path() / "f.bag";
  Write(bag, spec);
  const uintmax_t size = fs::file_size(bag);
  fs::resize_file(bag, size / 2);
  ExpectError([&] { Capture::Open(bag.string()); },
              {bag.string(), "truncated at byte " + std::to_string(size / 2),
               "the index should start at byte"});
  // Cut in the index (the file's last bytes): the record cut short.
  Write(bag, spec);
  fs::resize_file(bag, size - 10);
  ExpectError([&] { Capture::Open(bag.string()); },
              {bag.string(), "truncated at byte " + std::to_string(size - 10), "the record ("});
  // Cut in the file header.
  fs::resize_file(bag, 20);
  ExpectError([&] { Capture::Open(bag.string()); },
              {bag.string(), "truncated at byte 20", "starts at byte 13"});
  fs::resize_file(bag, 5);
  ExpectError([&] { Capture::Open(bag.string()); }, {bag.string(), "not a ROS 1 bag"});
}

TEST(Ros1Bag, EveryTruncationIsAnError) {
  TempDir dir;
  Ros1BagSpec spec;
  spec.compressed = true;
  spec.frames = 2;
  const fs::path bag = dir.path() / "f.bag";
  Write(bag, spec);
  const uintmax_t size = fs::file_size(bag);
  const std::string bytes = testing_util::ReadFileBytes(bag);
  // Every cut of the file either opens (never: the index is at the end) or throws Error.
  const uintmax_t step = std::max<uintmax_t>(1, size / 97);
  for (uintmax_t n = 13; n < size; n += step) {
    const std::string cut = dir.Write("cut.bag", bytes.substr(0, n));
    EXPECT_THROW(Capture::Open(cut), Error) << n;
  }
}

TEST(Ros1Bag, CorruptedBytesGiveErrorsNotCrashes) {
  TempDir dir;
  Ros1BagSpec spec;
  spec.frames = 2;
  spec.compressed = true;
  const fs::path bag = dir.path() / "f.bag";
  Write(bag, spec);
  const std::string bytes = testing_util::ReadFileBytes(bag);
  // Each of ~60 positions set to 0xff and to 0x7f in turn: the bag opens and reads, or Error.
  size_t errors = 0, opened = 0;
  for (size_t pos = 13; pos < bytes.size(); pos += std::max<size_t>(1, bytes.size() / 60)) {
    for (const char value : {'\xff', '\x7f'}) {
      std::string corrupt = bytes;
      corrupt[pos] = value;
      const std::string file = dir.Write("corrupt.bag", corrupt);
      try {
        CaptureOptions o;
        o.calibration = (BoxOrbit() / "calibration.yaml").string();
        const auto capture = Capture::Open(file, o);
        for (size_t i = 0; i < capture->size(); ++i) capture->Read(i);
        ++opened;
      } catch (const Error&) {
        ++errors;
      }
    }
  }
  EXPECT_GT(errors, 0u);
  EXPECT_GT(opened, 0u);  // Bytes inside the JPEG data, say.
}

// A record inside a chunk whose header length runs past the chunk: the library would read past
// its buffer (found by fuzz_ros1_bag); the check before it refuses the bag, naming the chunk.
TEST(Ros1Bag, ChunkRecordRunningPastTheChunkIsRefused) {
  TempDir dir;
  Ros1BagSpec spec;
  spec.frames = 2;
  const fs::path bag = dir.path() / "f.bag";
  Write(bag, spec);
  std::string bytes = testing_util::ReadFileBytes(bag);
  auto u32 = [&](size_t at) {
    uint32_t v = 0;
    std::memcpy(&v, bytes.data() + at, 4);
    return v;
  };
  // The file header record at byte 13, then the first chunk: its data starts after its header.
  const size_t chunk = 13 + 8 + u32(13) + u32(13 + 4 + u32(13));
  const size_t chunk_data = chunk + 4 + u32(chunk) + 4;
  const uint32_t huge = 0x40000000;
  std::memcpy(&bytes[chunk_data], &huge, 4);  // The chunk's first record's header length.
  const std::string file = dir.Write("bad_chunk.bag", bytes);
  ExpectError([&] { Capture::Open(file); },
              {file, "the chunk at byte " + std::to_string(chunk),
               "the record at byte 0 (header of 1073741824 bytes) runs past it"});
}

}  // namespace
}  // namespace aerograsp
