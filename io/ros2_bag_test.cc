// Tests of ROS 2 bags as captures (io/ros2_bag.h): bags written from samples/box_orbit as raw
// Image and as CompressedImage messages must give the folder capture's frames and calibration;
// the CameraInfo conversion round-trips; bad bags give clear errors.
#include "io/ros2_bag.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "io/capture.h"
#include "io/error.h"
#include "io/testing/ros2_bag_writer.h"
#include "io/testing/test_util.h"

namespace aerograsp {
namespace {

namespace fs = std::filesystem;
using testing_util::ExpectError;
using testing_util::ExpectSameCalibration;
using testing_util::Ros2BagWriter;
using testing_util::TempDir;

fs::path BoxOrbit() {
  const char* root = std::getenv("AEROGRASP_SOURCE_DIR");
  return fs::path(root ? root : ".") / "samples" / "box_orbit";
}

std::string ReadBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

constexpr int64_t kStart = 1700000000LL * 1000000000LL;
constexpr int64_t kPeriod = 100000000;  // 100 ms

struct BagSpec {
  bool compressed = false;
  size_t frames = 0;  // 0 = all
  std::string left_topic = "/zed/zed_node/left/image_rect_color";
  std::string right_topic = "/zed/zed_node/right/image_rect_color";
  bool camera_info = true;
  int info_width = 0;                 // != 0: CameraInfo width (a wrong size)
  int64_t right_offset_ns = 1000000;  // right stamp - left stamp
  size_t extra_left = 0;              // left messages without a partner, at the end
  std::string encoding;               // raw images: the encoding field ("" = bgr8)
};

// The CameraInfo topic of an image topic (as the reader derives it).
std::string InfoTopic(std::string t) {
  if (t.size() > 11 && t.compare(t.size() - 11, 11, "/compressed") == 0) t.resize(t.size() - 11);
  return t.substr(0, t.rfind('/')) + "/camera_info";
}

void WriteBag(const fs::path& dir, const BagSpec& spec) {
  const auto folder = Capture::Open(BoxOrbit().string());
  Ros2BagWriter w(dir);
  const std::string type =
      spec.compressed ? "sensor_msgs/msg/CompressedImage" : "sensor_msgs/msg/Image";
  const int left = w.AddTopic(spec.left_topic, type);
  const int right = w.AddTopic(spec.right_topic, type);
  if (spec.camera_info) {
    RosCameraInfo li, ri;
    CameraInfosFromCalibration(folder->calibration(), &li, &ri);
    if (spec.info_width) li.width = ri.width = spec.info_width;
    const int lt = w.AddTopic(InfoTopic(spec.left_topic), "sensor_msgs/msg/CameraInfo");
    const int rt = w.AddTopic(InfoTopic(spec.right_topic), "sensor_msgs/msg/CameraInfo");
    w.Write(lt, kStart, testing_util::CameraInfoMessage(kStart, li));
    w.Write(rt, kStart, testing_util::CameraInfoMessage(kStart, ri));
  }
  const size_t n = spec.frames ? spec.frames : folder->size();
  for (size_t i = 0; i < n + spec.extra_left; ++i) {
    const size_t k = std::min(i, folder->size() - 1);
    const int64_t stamp = kStart + static_cast<int64_t>(i) * kPeriod;
    const fs::path lf = BoxOrbit() / folder->LeftImageName(k);
    const fs::path rf = BoxOrbit() / folder->RightImageName(k);
    for (int side = 0; side < 2; ++side) {
      if (side == 1 && i >= n) break;
      const int64_t s = side == 0 ? stamp : stamp + spec.right_offset_ns;
      const fs::path& f = side == 0 ? lf : rf;
      std::vector<uint8_t> msg;
      if (spec.compressed) {
        msg = testing_util::CompressedImageMessage(s, "jpeg", ReadBytes(f));
      } else {
        msg = testing_util::ImageMessage(s, cv::imread(f.string(), cv::IMREAD_ANYCOLOR),
                                         spec.encoding);
      }
      w.Write(side == 0 ? left : right, s + 3000000, msg);  // received 3 ms later
    }
  }
}

// The two full bags are written once for the suite.
class Ros2BagSamples : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    BagSpec raw;
    WriteBag(dir_->path() / "raw", raw);
    BagSpec compressed;
    compressed.compressed = true;
    compressed.left_topic = "/stereo/left/image_raw/compressed";
    compressed.right_topic = "/stereo/right/image_raw/compressed";
    WriteBag(dir_->path() / "compressed", compressed);
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }

  static void ExpectSameAsFolder(const Capture& bag) {
    const auto folder = Capture::Open(BoxOrbit().string());
    ASSERT_EQ(bag.size(), folder->size());
    ExpectSameCalibration(bag.calibration(), folder->calibration());
    for (size_t i = 0; i < bag.size(); ++i) {
      const int64_t stamp = kStart + static_cast<int64_t>(i) * kPeriod;
      EXPECT_EQ(bag.frame_name(i), std::to_string(stamp) + ".png");
      EXPECT_EQ(bag.stamp_ns(i), stamp);
      EXPECT_EQ(bag.LeftImageName(i), "left/" + std::to_string(stamp) + ".png");
      EXPECT_EQ(bag.RightImageName(i), "right/" + std::to_string(stamp) + ".png");
      const StereoFrame a = bag.Read(i), b = folder->Read(i);
      ASSERT_EQ(a.left.type(), b.left.type());
      ASSERT_EQ(a.right.type(), b.right.type());
      ASSERT_EQ(a.left.size(), b.left.size());
      EXPECT_EQ(cv::norm(a.left, b.left, cv::NORM_INF), 0) << i;
      EXPECT_EQ(cv::norm(a.right, b.right, cv::NORM_INF), 0) << i;
    }
  }

  static inline TempDir* dir_ = nullptr;
};

TEST(Ros2Bag, CameraInfoRoundTrip) {
  const auto folder = Capture::Open(BoxOrbit().string());
  RosCameraInfo left, right;
  CameraInfosFromCalibration(folder->calibration(), &left, &right);
  EXPECT_EQ(left.distortion_model, "plumb_bob");
  EXPECT_EQ(left.p[3], 0.0);
  // Right P: Tx = -fx' * B with B the baseline.
  EXPECT_NEAR(right.p[3], -right.p[0] * folder->calibration().BaselineM(), 1e-9);
  const StereoCalibration back = CalibrationFromCameraInfos(left, right, "test");
  ExpectSameCalibration(back, folder->calibration());
}

TEST_F(Ros2BagSamples, RawImagesMatchTheFolderCapture) {
  const auto bag = Capture::Open((dir_->path() / "raw").string());
  EXPECT_EQ(bag->layout(), "ros2-bag");
  EXPECT_EQ(bag->format(), "ros2-bag");
  EXPECT_EQ(bag->calibration_format(), "camera-info");
  EXPECT_NE(bag->calibration().source.find("/zed/zed_node/left/camera_info"), std::string::npos);
  EXPECT_TRUE(bag->warnings().empty()) << bag->warnings().front();
  EXPECT_EQ(bag->camera_frame_id(), "camera");  // The writer's header.frame_id.
  ExpectSameAsFolder(*bag);
}

TEST_F(Ros2BagSamples, CompressedImagesMatchTheFolderCapture) {
  const auto bag = Capture::Open((dir_->path() / "compressed").string());
  EXPECT_EQ(bag->format(), "ros2-bag");
  EXPECT_NE(bag->calibration().source.find("/stereo/left/camera_info"), std::string::npos);
  ExpectSameAsFolder(*bag);
}

TEST_F(Ros2BagSamples, OpensTheDb3FileToo) {
  const auto bag = Capture::Open((dir_->path() / "compressed" / "bag_0.db3").string());
  EXPECT_EQ(bag->size(), 36u);
  EXPECT_EQ(bag->path(), (dir_->path() / "compressed").string());
}

TEST_F(Ros2BagSamples, ExplicitTopicsAndMissingTopics) {
  CaptureOptions o;
  o.left_topic = "/stereo/left/image_raw/compressed";
  o.right_topic = "/stereo/right/image_raw/compressed";
  EXPECT_EQ(Capture::Open((dir_->path() / "compressed").string(), o)->size(), 36u);
  o.left_topic = "/nope/left";
  ExpectError([&] { Capture::Open((dir_->path() / "compressed").string(), o); },
              {"/nope/left", "not in the bag", "/stereo/left/image_raw/compressed",
               "sensor_msgs/msg/CompressedImage"});
  o.right_topic.clear();
  ExpectError([&] { Capture::Open((dir_->path() / "compressed").string(), o); },
              {"capture.left_topic and capture.right_topic"});
}

TEST(Ros2Bag, NoKnownTopicsListsThePresentOnes) {
  TempDir dir;
  BagSpec spec;
  spec.compressed = true;
  spec.frames = 2;
  spec.left_topic = "/a/image";
  spec.right_topic = "/b/image";
  WriteBag(dir.path() / "bag", spec);
  ExpectError([&] { Capture::Open((dir.path() / "bag").string()); },
              {"no stereo image topics", "/cam0/image_raw",
               "/a/image (sensor_msgs/msg/"
               "CompressedImage)",
               "/b/image", "--capture.left_topic"});
  CaptureOptions o;
  o.left_topic = "/a/image";
  o.right_topic = "/b/image";
  EXPECT_EQ(Capture::Open((dir.path() / "bag").string(), o)->size(), 2u);
}

TEST(Ros2Bag, CalibrationFileOrNone) {
  TempDir dir;
  BagSpec spec;
  spec.compressed = true;
  spec.frames = 3;
  spec.left_topic = "/cam0/image_raw/compressed";
  spec.right_topic = "/cam1/image_raw/compressed";
  spec.camera_info = false;
  WriteBag(dir.path() / "bag", spec);
  ExpectError([&] { Capture::Open((dir.path() / "bag").string()); },
              {"no calibration", "/cam0/camera_info is absent", "/cam1/camera_info",
               "--capture.calibration"});
  CaptureOptions o;
  o.calibration = (BoxOrbit() / "calibration.yaml").string();
  const auto bag = Capture::Open((dir.path() / "bag").string(), o);
  EXPECT_EQ(bag->format(), "ros2-bag+calibration.yaml");
  EXPECT_EQ(bag->size(), 3u);
  ExpectSameCalibration(bag->calibration(), Capture::Open(BoxOrbit().string())->calibration());
  o.calibration = "missing.yaml";
  ExpectError([&] { Capture::Open((dir.path() / "bag").string(), o); },
              {"capture.calibration", "missing.yaml"});
  // Not a bag: the option is refused rather than ignored.
  o.calibration = (BoxOrbit() / "calibration.yaml").string();
  ExpectError([&] { Capture::Open(BoxOrbit().string(), o); }, {"ROS bags only"});
}

TEST(Ros2Bag, ImageSizeDiffersFromCameraInfo) {
  TempDir dir;
  BagSpec spec;
  spec.compressed = true;
  spec.frames = 2;
  spec.info_width = 1280;
  WriteBag(dir.path() / "bag", spec);
  ExpectError([&] { Capture::Open((dir.path() / "bag").string()); },
              {"topic /zed/zed_node/left/image_rect_color message 0", "image is 960x540",
               "describes 1280x540"});
}

TEST(Ros2Bag, UnpairedMessagesAreCountedInAWarning) {
  TempDir dir;
  BagSpec spec;
  spec.compressed = true;
  spec.frames = 3;
  spec.extra_left = 2;
  spec.right_offset_ns = 4000000;  // within the default 5 ms
  WriteBag(dir.path() / "bag", spec);
  const auto bag = Capture::Open((dir.path() / "bag").string());
  EXPECT_EQ(bag->size(), 3u);
  ASSERT_EQ(bag->warnings().size(), 1u);
  EXPECT_NE(bag->warnings()[0].find("2 /zed/zed_node/left/image_rect_color and 0"),
            std::string::npos)
      << bag->warnings()[0];
  CaptureOptions o;
  o.stamp_tolerance_ms = 2;
  ExpectError([&] { Capture::Open((dir.path() / "bag").string(), o); },
              {"no stereo pairs", "capture.stamp_tolerance_ms"});
}

TEST(Ros2Bag, Rgb8AndMono8AreConverted) {
  const auto folder = Capture::Open(BoxOrbit().string());
  const StereoFrame ref = folder->Read(0);
  TempDir dir;
  Ros2BagWriter w(dir.path() / "bag");
  const int left = w.AddTopic("/cam0/image_raw", "sensor_msgs/msg/Image");
  const int right = w.AddTopic("/cam1/image_raw", "sensor_msgs/msg/Image");
  cv::Mat rgb, grey;
  cv::cvtColor(ref.left, rgb, cv::COLOR_BGR2RGB);
  cv::cvtColor(ref.right, grey, cv::COLOR_BGR2GRAY);
  w.Write(left, kStart, testing_util::ImageMessage(kStart, rgb, "rgb8"));
  w.Write(right, kStart, testing_util::ImageMessage(kStart, grey, "mono8"));
  w.Close();
  CaptureOptions o;
  o.calibration = (BoxOrbit() / "calibration.yaml").string();
  const auto bag = Capture::Open((dir.path() / "bag").string(), o);
  ASSERT_EQ(bag->size(), 1u);
  const StereoFrame f = bag->Read(0);
  ASSERT_EQ(f.left.type(), CV_8UC3);
  ASSERT_EQ(f.right.type(), CV_8UC1);
  EXPECT_EQ(cv::norm(f.left, ref.left, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(f.right, grey, cv::NORM_INF), 0);
}

TEST(Ros2Bag, BigEndianCdrIsRead) {
  const auto folder = Capture::Open(BoxOrbit().string());
  RosCameraInfo li, ri;
  CameraInfosFromCalibration(folder->calibration(), &li, &ri);
  TempDir dir;
  Ros2BagWriter w(dir.path() / "bag");
  const int left = w.AddTopic("/cam0/image_raw/compressed", "sensor_msgs/msg/CompressedImage");
  const int right = w.AddTopic("/cam1/image_raw/compressed", "sensor_msgs/msg/CompressedImage");
  const int left_info = w.AddTopic("/cam0/camera_info", "sensor_msgs/msg/CameraInfo");
  const int right_info = w.AddTopic("/cam1/camera_info", "sensor_msgs/msg/CameraInfo");
  w.Write(left_info, kStart, testing_util::CameraInfoMessage(kStart, li, true));
  w.Write(right_info, kStart, testing_util::CameraInfoMessage(kStart, ri, true));
  w.Write(left, kStart,
          testing_util::CompressedImageMessage(
              kStart, "jpeg", ReadBytes(BoxOrbit() / folder->LeftImageName(0)), true));
  w.Write(right, kStart,
          testing_util::CompressedImageMessage(
              kStart, "jpeg", ReadBytes(BoxOrbit() / folder->RightImageName(0)), true));
  w.Close();
  const auto bag = Capture::Open((dir.path() / "bag").string());
  ASSERT_EQ(bag->size(), 1u);
  EXPECT_EQ(bag->frame_name(0), std::to_string(kStart) + ".png");
  ExpectSameCalibration(bag->calibration(), folder->calibration());
  EXPECT_EQ(cv::norm(bag->Read(0).left, folder->Read(0).left, cv::NORM_INF), 0);
}

TEST(Ros2Bag, UnsupportedEncodingIsNamed) {
  TempDir dir;
  BagSpec spec;
  spec.frames = 1;
  spec.encoding = "yuv422";
  WriteBag(dir.path() / "bag", spec);
  ExpectError([&] { Capture::Open((dir.path() / "bag").string()); },
              {"image encoding 'yuv422'", "/zed/zed_node/left/image_rect_color message 0"});
}

TEST(Ros2Bag, TruncatedMessageNamesTopicAndMessage) {
  TempDir dir;
  BagSpec spec;
  spec.compressed = true;
  spec.frames = 3;
  WriteBag(dir.path() / "bag", spec);
  // Cut the second right image message's data short.
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((dir.path() / "bag" / "bag_0.db3").string().c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db,
                         "UPDATE messages SET data = substr(data, 1, 40) WHERE id = (SELECT id "
                         "FROM messages WHERE topic_id = 2 ORDER BY timestamp LIMIT 1 OFFSET 1)",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(db);
  const auto bag = Capture::Open((dir.path() / "bag").string());
  ASSERT_EQ(bag->size(), 3u);
  bag->Read(0);
  ExpectError([&] { bag->Read(1); },
              {"bag_0.db3", "topic /zed/zed_node/right/image_rect_color message 1", "truncated",
               "'data'", "offset"});
}

TEST(Ros2Bag, TruncatedDb3NamesTheFile) {
  TempDir dir;
  BagSpec spec;
  spec.compressed = true;
  spec.frames = 20;
  WriteBag(dir.path() / "bag", spec);
  const fs::path db3 = dir.path() / "bag" / "bag_0.db3";
  fs::resize_file(db3, fs::file_size(db3) / 2);
  ExpectError([&] { Capture::Open((dir.path() / "bag").string()); }, {db3.string(), "SQLite"});
  ExpectError([&] { Capture::Open(db3.string()); }, {db3.string()});
}

TEST(Ros2Bag, NotABagFile) {
  TempDir dir;
  const std::string junk = dir.Write("junk.db3", "this is not an SQLite database at all......");
  ExpectError([&] { Capture::Open(junk); }, {junk, "SQLite"});
  dir.Write("metadata.yaml", "rosbag2_bagfile_information:\n  storage_identifier: mcap\n");
  dir.Write("bag_0.mcap", "x");
  fs::remove(junk);
  ExpectError([&] { Capture::Open(dir.str()); }, {"without .db3", "MCAP"});
}

}  // namespace
}  // namespace aerograsp
