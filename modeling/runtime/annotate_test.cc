#include "modeling/runtime/annotate.h"

#include <gtest/gtest.h>

namespace aerograsp {
namespace {

// A found box 0.5 m in front of a 640x480 rectified camera (f 500), drawn with its key.
class AnnotateTest : public ::testing::Test {
 protected:
  void SetUp() override {
    rectified_.f = 500;
    rectified_.cx = 320;
    rectified_.cy = 240;
    model_.name = "box";
    model_.bbox_min_in_object = {-0.08, -0.05, 0};
    model_.bbox_max_in_object = {0.08, 0.05, 0.07};
    detection_.model = "box";
    detection_.found = true;
    detection_.left_rect_from_object.setIdentity();
    detection_.left_rect_from_object(2, 3) = 0.5;
    detection_.camera_from_object = detection_.left_rect_from_object;
    detection_.window = cv::Rect(150, 120, 340, 240);
    image_ = cv::Mat(480, 640, CV_8UC1, cv::Scalar(128));
  }
  cv::Point Project(const Eigen::Vector3d& p) const {
    const double z = p.z() + 0.5;
    return cv::Point(static_cast<int>(std::lround(500 * p.x() / z + 320)),
                     static_cast<int>(std::lround(500 * p.y() / z + 240)));
  }
  RectifiedStereo rectified_;
  Model model_;
  Detection detection_;
  cv::Mat image_;
};

TEST_F(AnnotateTest, TheModelBoxCaptionAndKeyAreDrawn) {
  DrawDetection(detection_, model_, rectified_, &image_);
  ASSERT_EQ(image_.type(), CV_8UC3);
  // The box's near bottom edge (z = 0, y = +0.05): cyan (blue and green, no red) at its middle.
  const cv::Vec3b edge = image_.at<cv::Vec3b>(Project({0.0, 0.05, 0.0}));
  EXPECT_GT(edge[0], 180);
  EXPECT_GT(edge[1], 180);
  EXPECT_LT(edge[2], 120);
  // The caption band darkens the top rows; its last pixels hold no text.
  EXPECT_LT(image_.at<cv::Vec3b>(2, 636)[1], 70);
  EXPECT_EQ(image_.at<cv::Vec3b>(470, 630), cv::Vec3b(128, 128, 128));  // No key yet.
  DrawLegend(&image_);
  EXPECT_LT(image_.at<cv::Vec3b>(470, 12)[1], 70);  // The key's dark panel, lower left.
  // A second model's caption goes one row lower.
  AnnotateOptions second;
  second.caption_row = 1;
  cv::Mat other(480, 640, CV_8UC3, cv::Scalar(128, 128, 128));
  DrawDetection(detection_, model_, rectified_, &other, second);
  EXPECT_EQ(other.at<cv::Vec3b>(2, 636), cv::Vec3b(128, 128, 128));
  EXPECT_LT(other.at<cv::Vec3b>(40, 636)[1], 70);
}

TEST_F(AnnotateTest, TextGrowsWithTheImageAndTinyImagesGetNoKey) {
  EXPECT_DOUBLE_EQ(CaptionScale(640), 0.6);
  EXPECT_DOUBLE_EQ(CaptionScale(1280), 1.2);
  EXPECT_DOUBLE_EQ(CaptionScale(320), 0.6);
  cv::Mat tiny(60, 80, CV_8UC3, cv::Scalar(128, 128, 128));
  DrawLegend(&tiny);
  EXPECT_EQ(cv::countNonZero(tiny.reshape(1) != 128), 0);
}

}  // namespace
}  // namespace aerograsp
