// The fast SIFT descriptor against OpenCV's cv::SIFT::compute on the same keypoints of real
// photographs (samples/textures): element-wise agreement (cosine similarity), agreement on an
// image view and near the border, the matching score between two views related by a known
// homography (each descriptor on its own and across the two implementations), and the factory's
// choice of descriptor for "fast+sift" and "sift+sift".
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "io/error.h"
#include "modeling/features/features.h"
#include "modeling/features/sift_fast.h"

namespace aerograsp {
namespace {

cv::Mat LoadGray(const std::string& name) {
  const char* root = std::getenv("AEROGRASP_SOURCE_DIR");
  const std::string path = std::string(root ? root : ".") + "/samples/textures/" + name;
  cv::Mat gray = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (gray.empty()) ADD_FAILURE() << "cannot read " << path;
  return gray;
}

// FAST corners as FeatureExtractor hands them to a descriptor (octave 0, size 7), evenly spread,
// with random angles.
std::vector<cv::KeyPoint> FastKeypoints(const cv::Mat& gray, int count, uint64_t seed) {
  std::vector<cv::KeyPoint> kp;
  cv::FastFeatureDetector::create(20, true)->detect(gray, kp);
  SelectEvenly(&kp, gray.size(), 8, count);
  cv::RNG rng(seed);
  for (auto& k : kp) {
    k.octave = 0;
    k.size = 7.f;
    k.angle = rng.uniform(0.f, 360.f);
  }
  return kp;
}

double Cosine(const cv::Mat& a, const cv::Mat& b) {
  const double na = cv::norm(a), nb = cv::norm(b);
  if (na == 0 && nb == 0) return 1;
  if (na == 0 || nb == 0) return 0;
  return a.dot(b) / (na * nb);
}

struct Agreement {
  double mean_cosine = 0, min_cosine = 1;
  double equal_elements = 0;  // Fraction of elements with the same integer value.
};

Agreement Compare(const cv::Mat& ours, const cv::Mat& theirs) {
  Agreement a;
  int equal = 0;
  for (int i = 0; i < ours.rows; ++i) {
    const double c = Cosine(ours.row(i), theirs.row(i));
    a.mean_cosine += c / ours.rows;
    a.min_cosine = std::min(a.min_cosine, c);
    for (int k = 0; k < ours.cols; ++k) equal += ours.at<float>(i, k) == theirs.at<float>(i, k);
  }
  a.equal_elements = double(equal) / (double(ours.rows) * ours.cols);
  return a;
}

TEST(SiftFast, AgreesWithOpenCvOnFastKeypointsWithRandomAngles) {
  for (const char* file : {"scikit-image_astronaut.png", "scikit-image_gravel.png"}) {
    const std::string name = file;
    SCOPED_TRACE(name);
    const cv::Mat gray = LoadGray(name);
    ASSERT_FALSE(gray.empty());
    std::vector<cv::KeyPoint> kp = FastKeypoints(gray, 1000, 7);
    // Keypoints whose windows leave the image (the outermost row and column have no gradient).
    kp.emplace_back(2.f, 3.f, 7.f, 20.f);
    kp.emplace_back(gray.cols - 1.f, 100.f, 7.f, 300.f);
    kp.emplace_back(250.f, gray.rows - 4.f, 7.f, 135.f);
    ASSERT_GT(kp.size(), 900u);
    std::vector<cv::KeyPoint> kp_cv = kp;
    cv::Mat ours, theirs;
    SiftFastDescriptor::create()->compute(gray, kp, ours);
    cv::SIFT::create()->compute(gray, kp_cv, theirs);
    ASSERT_EQ(kp.size(), kp_cv.size());  // Both keep every keypoint.
    ASSERT_EQ(ours.size(), theirs.size());
    ASSERT_EQ(ours.type(), CV_32F);
    const Agreement a = Compare(ours, theirs);
    std::printf("%s: %d keypoints, mean cosine %.8f, min %.8f, equal elements %.6f\n", name.c_str(),
                ours.rows, a.mean_cosine, a.min_cosine, a.equal_elements);
    // Measured: mean cosine 0.99999999 or better, min 0.999998, 99.998% of the elements
    // identical (the rest one level apart: a different order of float additions).
    EXPECT_GT(a.mean_cosine, 0.99999);
    EXPECT_GT(a.min_cosine, 0.9999);
    EXPECT_GT(a.equal_elements, 0.999);
    // Same integer levels, norm about 512 after the clamp.
    double max_value = 0;
    cv::minMaxLoc(ours, nullptr, &max_value);
    EXPECT_LE(max_value, 255.0);
    EXPECT_NEAR(cv::norm(ours.row(0)), 512, 10);
  }
}

TEST(SiftFast, AgreesOnAViewAndInParallel) {
  // FeatureExtractor describes inside a region of interest: the view is the image (its border
  // is reflected, not read from the surrounding pixels), as cv::SIFT's private copy does.
  const cv::Mat gray = LoadGray("scikit-image_astronaut.png");
  ASSERT_FALSE(gray.empty());
  const cv::Mat view = gray(cv::Rect(101, 57, 300, 240));
  std::vector<cv::KeyPoint> kp = FastKeypoints(view, 400, 11);
  kp.emplace_back(1.f, 1.f, 7.f, 45.f);
  kp.emplace_back(view.cols - 2.f, view.rows - 2.f, 7.f, 200.f);
  kp.emplace_back(150.f, 120.f, 12.f, 10.f);  // Another size: another window.
  std::vector<cv::KeyPoint> kp_cv = kp;
  cv::Mat ours, theirs, parallel;
  SiftFastDescriptor::create()->compute(view, kp, ours);
  cv::SIFT::create()->compute(view, kp_cv, theirs);
  const Agreement a = Compare(ours, theirs);
  std::printf("view: %d keypoints, mean cosine %.8f, min %.8f, equal elements %.6f\n", ours.rows,
              a.mean_cosine, a.min_cosine, a.equal_elements);
  EXPECT_GT(a.mean_cosine, 0.99999);
  EXPECT_GT(a.min_cosine, 0.9999);
  EXPECT_GT(a.equal_elements, 0.999);
  for (int i = ours.rows - 3; i < ours.rows; ++i) {
    EXPECT_GT(Cosine(ours.row(i), theirs.row(i)), 0.999) << "keypoint " << i;
  }
  // Compared with the descriptors of the same points computed in the whole image, the ones at the
  // view's border differ (reflected border), the inner ones do not.
  std::vector<cv::KeyPoint> kp_full = kp;
  for (auto& k : kp_full) k.pt += cv::Point2f(101, 57);
  cv::Mat full;
  SiftFastDescriptor::create()->compute(gray, kp_full, full);
  EXPECT_LT(Cosine(ours.row(ours.rows - 3), full.row(ours.rows - 3)), 0.99);
  EXPECT_GT(Cosine(ours.row(ours.rows - 1), full.row(ours.rows - 1)), 0.9999);

  SiftFastOptions o;
  o.parallel = true;
  SiftFastDescriptor::create(o)->compute(view, kp, parallel);
  EXPECT_EQ(cv::norm(ours, parallel, cv::NORM_INF), 0);
}

// Two views of a photograph: the second rotated by 30 degrees about the centre and zoomed 1.2x,
// with Gaussian noise of 2 levels; `valid` marks the pixels holding image content.
void SecondView(const cv::Mat& gray, double degrees, double zoom, cv::Mat* out, cv::Mat* valid,
                cv::Matx33d* H) {
  const cv::Mat a =
      cv::getRotationMatrix2D(cv::Point2f(gray.cols / 2.f, gray.rows / 2.f), degrees, zoom);
  *H = cv::Matx33d(a.at<double>(0, 0), a.at<double>(0, 1), a.at<double>(0, 2), a.at<double>(1, 0),
                   a.at<double>(1, 1), a.at<double>(1, 2), 0, 0, 1);
  cv::Mat warped;
  cv::warpAffine(gray, warped, a, gray.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
  cv::Mat noise(gray.size(), CV_16S), sum;
  cv::RNG rng(3);
  rng.fill(noise, cv::RNG::NORMAL, 0, 2);
  warped.convertTo(sum, CV_16S);
  sum += noise;
  sum.convertTo(*out, CV_8U);
  cv::Mat ones(gray.size(), CV_8U, cv::Scalar(255));
  cv::warpAffine(ones, *valid, a, gray.size(), cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
  cv::erode(*valid, *valid, cv::Mat(), cv::Point(-1, -1), 16);
}

// Correct cross-checked nearest-neighbour matches / keypoints of view 1 visible in view 2.
double MatchingScore(const std::vector<cv::KeyPoint>& kp1, const cv::Mat& d1,
                     const std::vector<cv::KeyPoint>& kp2, const cv::Mat& d2, const cv::Matx33d& H,
                     const cv::Mat& valid2) {
  std::vector<cv::DMatch> matches;
  cv::BFMatcher(cv::NORM_L2, true).match(d1, d2, matches);
  int visible = 0, correct = 0;
  auto project = [&](const cv::Point2f& p) {
    const cv::Vec3d q = H * cv::Vec3d(p.x, p.y, 1);
    return cv::Point2f(static_cast<float>(q[0] / q[2]), static_cast<float>(q[1] / q[2]));
  };
  for (const auto& k : kp1) {
    const cv::Point p(project(k.pt));
    visible += cv::Rect(0, 0, valid2.cols, valid2.rows).contains(p) && valid2.at<uint8_t>(p);
  }
  for (const cv::DMatch& m : matches) {
    correct += cv::norm(kp2[m.trainIdx].pt - project(kp1[m.queryIdx].pt)) < 3;
  }
  return visible ? double(correct) / visible : 0;
}

TEST(SiftFast, MatchesTwoViewsAsWellAsOpenCv) {
  FeatureOptions fo;
  fo.type = "fast+sift";
  fo.max_features = 1000;
  const FeatureExtractor extractor(fo);
  const auto sift = cv::SIFT::create();
  for (const char* file : {"scikit-image_astronaut.png", "scikit-image_gravel.png"}) {
    const std::string name = file;
    const cv::Mat gray = LoadGray(name);
    ASSERT_FALSE(gray.empty());
    for (const double degrees : {0.0, 30.0}) {
      SCOPED_TRACE(name + " rotated " + std::to_string(degrees));
      cv::Mat view2, valid2;
      cv::Matx33d H;
      SecondView(gray, degrees, 1.0, &view2, &valid2, &H);
      // FAST keypoints with intensity-centroid angles, described by the factory's fast+sift.
      std::vector<cv::KeyPoint> kp1, kp2;
      cv::Mat ours1, ours2, cv1, cv2;
      extractor.Extract(gray, cv::Rect(), &kp1, &ours1);
      extractor.Extract(view2, cv::Rect(), &kp2, &ours2);
      ASSERT_GT(kp1.size(), 500u);
      std::vector<cv::KeyPoint> c1 = kp1, c2 = kp2;
      sift->compute(gray, c1, cv1);
      sift->compute(view2, c2, cv2);
      ASSERT_EQ(c1.size(), kp1.size());
      ASSERT_EQ(c2.size(), kp2.size());
      const double ms_ours = MatchingScore(kp1, ours1, kp2, ours2, H, valid2);
      const double ms_cv = MatchingScore(kp1, cv1, kp2, cv2, H, valid2);
      const double ms_mixed = MatchingScore(kp1, ours1, kp2, cv2, H, valid2);
      std::printf("%s rot %.0f: matching score ours %.4f, OpenCV %.4f, ours vs OpenCV %.4f\n",
                  name.c_str(), degrees, ms_ours, ms_cv, ms_mixed);
      EXPECT_GT(ms_cv, 0.3);  // The views are matchable at all.
      EXPECT_NEAR(ms_ours, ms_cv, 0.01);
      EXPECT_NEAR(ms_mixed, ms_cv, 0.01);  // Interchangeable: a model of one, a scene of the other.
    }
  }
}

TEST(SiftFast, FactoryAndErrors) {
  const cv::Mat gray = LoadGray("scikit-image_astronaut.png");
  ASSERT_FALSE(gray.empty());
  FeatureOptions fo;
  fo.type = "fast+sift";
  fo.max_features = 300;
  std::vector<cv::KeyPoint> kp;
  cv::Mat d;
  FeatureExtractor(fo).Extract(gray, cv::Rect(), &kp, &d);
  ASSERT_EQ(d.rows, static_cast<int>(kp.size()));
  EXPECT_EQ(d.cols, 128);
  EXPECT_FALSE(FeatureExtractor(fo).binary());
  // fast+sift is this descriptor (bit for bit), not OpenCV's.
  cv::Mat again;
  SiftFastDescriptor::create()->compute(gray, kp, again);
  EXPECT_EQ(cv::norm(d, again, cv::NORM_INF), 0);
  // sift+sift keeps OpenCV's detectAndCompute (multi-octave keypoints).
  fo.type = "sift+sift";
  FeatureExtractor(fo).Extract(gray, cv::Rect(), &kp, &d);
  ASSERT_GT(kp.size(), 100u);
  EXPECT_TRUE(std::any_of(kp.begin(), kp.end(), [](const auto& k) { return k.octave != 0; }));
  // This descriptor refuses keypoints of other octaves and detection.
  cv::Mat none;
  EXPECT_THROW(SiftFastDescriptor::create()->compute(gray, kp, none), Error);
  EXPECT_THROW(SiftFastDescriptor::create()->detect(gray, kp), Error);
  std::vector<cv::KeyPoint> empty;
  SiftFastDescriptor::create()->compute(gray, empty, none);
  EXPECT_EQ(none.rows, 0);
}

}  // namespace
}  // namespace aerograsp
