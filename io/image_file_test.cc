#include "io/image_file.h"

#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "io/testing/test_util.h"

namespace aerograsp {
namespace {

namespace fs = std::filesystem;
using testing_util::ExpectError;
using testing_util::SharedData;
using testing_util::TempDir;

std::string Encode(const cv::Mat& image, const std::string& ext, const std::vector<int>& params) {
  std::vector<uchar> bytes;
  EXPECT_TRUE(cv::imencode(ext, image, bytes, params));
  return std::string(bytes.begin(), bytes.end());
}

cv::Mat Texture() {
  cv::Mat image(240, 320, CV_8UC3);
  cv::randu(image, 0, 255);
  cv::GaussianBlur(image, image, cv::Size(5, 5), 1.0);
  return image;
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Baseline, progressive and restart-marker JPEGs and PNGs are complete; every cut of them is
// found (the file ends in the header, a scan, between scans or just before the last marker).
TEST(ImageFile, EveryTruncationOfJpegAndPngIsFound) {
  const cv::Mat image = Texture();
  const std::vector<std::pair<std::string, std::string>> files = {
      {"baseline jpeg", Encode(image, ".jpg", {cv::IMWRITE_JPEG_QUALITY, 90})},
      {"progressive jpeg", Encode(image, ".jpg", {cv::IMWRITE_JPEG_PROGRESSIVE, 1})},
      {"restart jpeg", Encode(image, ".jpg", {cv::IMWRITE_JPEG_RST_INTERVAL, 4})},
      {"png", Encode(image, ".png", {})},
  };
  for (const auto& [what, bytes] : files) {
    EXPECT_EQ(ImageFileDamage(bytes), "") << what;
    int found = 0, cuts = 0;
    for (size_t cut = 8; cut < bytes.size(); cut += 1 + bytes.size() / 97) {
      ++cuts;
      found += !ImageFileDamage(bytes.substr(0, cut)).empty();
    }
    EXPECT_EQ(found, cuts) << what;
    EXPECT_NE(ImageFileDamage(bytes.substr(0, bytes.size() - 1)), "") << what;
  }
  // Trailing bytes after the end marker (some cameras append data) are no damage.
  EXPECT_EQ(ImageFileDamage(files[0].second + std::string(100, '\0')), "");
}

// A thumbnail inside an APP1 (EXIF) segment has its own end-of-image marker: it must not make a
// truncated main image look complete.
TEST(ImageFile, ThumbnailEndMarkerDoesNotHideTruncation) {
  const std::string main = Encode(Texture(), ".jpg", {});
  const std::string thumb = Encode(Texture()(cv::Rect(0, 0, 32, 32)).clone(), ".jpg", {});
  std::string app1 = "Exif";
  app1 += std::string(2, '\0') + thumb;
  const size_t length = app1.size() + 2;
  std::string with_exif = main.substr(0, 2) + "\xFF\xE1" + char(length >> 8) + char(length & 0xFF) +
                          app1 + main.substr(2);
  EXPECT_EQ(ImageFileDamage(with_exif), "");
  EXPECT_NE(ImageFileDamage(with_exif.substr(0, with_exif.size() / 2)), "");
}

TEST(ImageFile, ReadImageFileNamesTheDamagedFile) {
  TempDir dir;
  const std::string jpeg = Encode(Texture(), ".jpg", {});
  const std::string good = dir.Write("good.jpg", jpeg);
  EXPECT_EQ(ReadImageFile(good, cv::IMREAD_ANYCOLOR).size(), cv::Size(320, 240));
  const std::string cut = dir.Write("cut.jpg", jpeg.substr(0, jpeg.size() / 2));
  ExpectError([&] { ReadImageFile(cut, cv::IMREAD_ANYCOLOR); },
              {cut, "damaged image", "truncated JPEG"});
  const std::string mask = dir.Write("m.png", Encode(Texture(), ".png", {}).substr(0, 500));
  ExpectError([&] { ReadImageFile(mask, cv::IMREAD_GRAYSCALE, "mask"); },
              {mask, "damaged mask", "truncated PNG"});
  const std::string empty = dir.Write("empty.png", "");
  ExpectError([&] { ReadImageFile(empty, cv::IMREAD_ANYCOLOR); }, {empty, "the file is empty"});
  ExpectError([&] { ReadImageFile(dir.str() + "/none.png", cv::IMREAD_ANYCOLOR); },
              {"none.png", "image is missing"});
  const std::string text = dir.Write("text.png", "not an image at all");
  ExpectError([&] { ReadImageFile(text, cv::IMREAD_ANYCOLOR); }, {text, "not a valid image"});
}

// Real camera files: EuRoC's PNGs and the photo textures (JPEG and PNG from other tools) pass;
// each cut in half is refused.
TEST(ImageFile, RealFilesPassAndTheirTruncationsAreFound) {
  REQUIRE_SHARED_DATA("euroc_v1_01_micro");
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(SharedData() / "euroc_v1_01_micro/mav0/cam0/data")) {
    files.push_back(e.path());
    if (files.size() == 5) break;
  }
  if (fs::exists(SharedData() / "textures")) {
    for (const auto& e : fs::directory_iterator(SharedData() / "textures")) {
      const std::string ext = e.path().extension().string();
      if (ext == ".jpg" || ext == ".png") files.push_back(e.path());
    }
  }
  ASSERT_GE(files.size(), 5u);
  for (const fs::path& f : files) {
    const std::string bytes = Slurp(f);
    EXPECT_EQ(ImageFileDamage(bytes), "") << f;
    EXPECT_NE(ImageFileDamage(bytes.substr(0, bytes.size() / 2)), "") << f;
    EXPECT_NE(ImageFileDamage(bytes.substr(0, bytes.size() - 16)), "") << f;
  }
}

TEST(Gray, OneThreeAndFourChannels) {
  const cv::Mat grey(2, 3, CV_8UC1, cv::Scalar(7));
  EXPECT_EQ(Gray(grey).data, grey.data);  // itself, not a copy
  const cv::Mat bgr(2, 3, CV_8UC3, cv::Scalar(10, 100, 200));
  const cv::Mat bgra(2, 3, CV_8UC4, cv::Scalar(10, 100, 200, 0));
  cv::Mat expected;
  cv::cvtColor(bgr, expected, cv::COLOR_BGR2GRAY);
  for (const cv::Mat& image : {bgr, bgra}) {
    const cv::Mat g = Gray(image);
    ASSERT_EQ(g.type(), CV_8UC1);
    EXPECT_EQ(cv::countNonZero(g != expected), 0);
  }
}

}  // namespace
}  // namespace aerograsp
