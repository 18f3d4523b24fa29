// What BRIEF, SURF and DAISY promise on images whose answer is known: BRIEF's fixed pattern and
// shift behaviour, SURF's blob position/scale/sign on Gaussian blobs and its orientation under an
// exact 90-degree rotation, DAISY's rotation to the keypoint angle; and every detector x
// descriptor pair through FeatureExtractor.
#include <algorithm>
#include <cmath>
#include <numeric>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "io/error.h"
#include "modeling/features/brief.h"
#include "modeling/features/daisy.h"
#include "modeling/features/features.h"
#ifdef AEROGRASP_WITH_SURF
#include "modeling/features/surf.h"
#endif

namespace aerograsp {
namespace {

// Blurred uniform noise: blob-like texture with corners and blobs at many places.
cv::Mat NoiseTexture(int width, int height, double sigma, uint64_t seed) {
  cv::Mat noise(height, width, CV_8U);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
  cv::Mat out;
  cv::GaussianBlur(noise, out, cv::Size(), sigma);
  cv::normalize(out, out, 0, 255, cv::NORM_MINMAX);
  return out;
}

// A Gaussian blob of sigma `s` centred at (cx, cy): dark on bright when `dark`.
cv::Mat BlobImage(double cx, double cy, double s, bool dark) {
  cv::Mat img(200, 240, CV_8U);
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      const double g = std::exp(-((x - cx) * (x - cx) + (y - cy) * (y - cy)) / (2 * s * s));
      img.at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(dark ? 220 - 180 * g : 40 + 180 * g);
    }
  }
  return img;
}

// Position of (x, y) after cv::rotate(..., ROTATE_90_CLOCKWISE) of an image `rows` high.
cv::Point2f Rotated90(const cv::Point2f& p, int rows) {
  return {static_cast<float>(rows - 1) - p.y, p.x};
}

double AngleDifference(double a, double b) {
  double d = std::fmod(std::abs(a - b), 360.0);
  return d > 180 ? 360 - d : d;
}

TEST(Brief, PatternIsFixedGaussianAndInsideThePatch) {
  const BriefDescriptor a, b;
  ASSERT_EQ(a.pairs().size(), 512u);
  EXPECT_EQ(a.pairs(), b.pairs());
  double sum2 = 0;
  for (const cv::Point& p : a.pairs()) {
    EXPECT_LE(std::abs(p.x), 23);
    EXPECT_LE(std::abs(p.y), 23);
    sum2 += p.x * p.x + p.y * p.y;
  }
  // Isotropic Gaussian, sigma = S/5 = 9.6 per axis (a little less after truncation at 2.4 sigma).
  const double sigma = std::sqrt(sum2 / (2.0 * a.pairs().size()));
  EXPECT_GT(sigma, 8.0);
  EXPECT_LT(sigma, 10.5);
}

TEST(Brief, DescribesShiftedPatchesIdenticallyAndDropsBorderKeypoints) {
  const cv::Mat img = NoiseTexture(200, 160, 2.0, 7);
  const cv::Mat shifted = img(cv::Rect(7, 5, 180, 150)).clone();
  auto brief = BriefDescriptor::create();
  std::vector<cv::KeyPoint> kp = {cv::KeyPoint(60, 50, 7), cv::KeyPoint(120, 90, 7),
                                  cv::KeyPoint(10, 50, 7)};  // The last is too near the border.
  cv::Mat d;
  brief->compute(img, kp, d);
  ASSERT_EQ(kp.size(), 2u);
  ASSERT_EQ(d.cols, 32);
  std::vector<cv::KeyPoint> kp2 = {cv::KeyPoint(53, 45, 7), cv::KeyPoint(113, 85, 7)};
  cv::Mat d2;
  brief->compute(shifted, kp2, d2);
  ASSERT_EQ(kp2.size(), 2u);
  // The smoothing uses the border-free interior, so equal patches give equal bits.
  EXPECT_EQ(cv::norm(d.row(0), d2.row(0), cv::NORM_HAMMING), 0);
  EXPECT_EQ(cv::norm(d.row(1), d2.row(1), cv::NORM_HAMMING), 0);
  // Unrelated patches: about half the 256 bits differ.
  EXPECT_GT(cv::norm(d.row(0), d.row(1), cv::NORM_HAMMING), 80);
  EXPECT_THROW(brief->detect(img, kp), Error);
}

#ifdef AEROGRASP_WITH_SURF
TEST(Surf, FindsGaussianBlobsAtTheirPositionScaleAndSign) {
  std::vector<double> ratios;
  for (const double sigma : {3.0, 4.5, 8.0}) {
    for (const bool dark : {true, false}) {
      const cv::Mat img = BlobImage(117.3, 96.6, sigma, dark);
      SurfOptions o;
      o.hessian_threshold = 50;
      std::vector<cv::KeyPoint> kp;
      Surf::create(o)->detect(img, kp);
      ASSERT_FALSE(kp.empty()) << "sigma " << sigma;
      const auto best = *std::max_element(kp.begin(), kp.end(), [](const auto& a, const auto& b) {
        return a.response < b.response;
      });
      SCOPED_TRACE("sigma " + std::to_string(sigma) + (dark ? " dark" : " bright"));
      EXPECT_NEAR(best.pt.x, 117.3, 0.12 * sigma + 0.3);
      EXPECT_NEAR(best.pt.y, 96.6, 0.12 * sigma + 0.3);
      // size = 2 s with Bay's s = 1.2 L / 9: box filters put a Gaussian blob's strongest
      // response at s of about 0.7 sigma; what matching needs is s proportional to sigma.
      ratios.push_back(best.size / 2 / sigma);
      EXPECT_EQ(best.class_id, dark ? 1 : -1);
    }
  }
  const auto [lo, hi] = std::minmax_element(ratios.begin(), ratios.end());
  EXPECT_GT(*lo, 0.6);
  EXPECT_LT(*hi, 0.85);
  EXPECT_LT(*hi / *lo, 1.12);  // Scale covariance across a 2.7x range of blob sizes.
}

TEST(Surf, OrientationAndDescriptorFollowAnExactRotation) {
  const cv::Mat img = NoiseTexture(320, 240, 3.0, 11);
  cv::Mat rot;
  cv::rotate(img, rot, cv::ROTATE_90_CLOCKWISE);
  for (const bool upright : {false, true}) {
    SurfOptions o;
    o.upright = upright;
    auto surf = Surf::create(o);
    std::vector<cv::KeyPoint> kp, kp_rot;
    cv::Mat d, d_rot;
    surf->detectAndCompute(img, cv::noArray(), kp, d);
    surf->detectAndCompute(rot, cv::noArray(), kp_rot, d_rot);
    ASSERT_GT(kp.size(), 50u);
    std::vector<double> angle_errors, distances;
    for (size_t i = 0; i < kp.size(); ++i) {
      const cv::Point2f p = Rotated90(kp[i].pt, img.rows);
      for (size_t j = 0; j < kp_rot.size(); ++j) {
        if (cv::norm(kp_rot[j].pt - p) < 0.3 && std::abs(kp_rot[j].size - kp[i].size) < 0.5) {
          angle_errors.push_back(AngleDifference(kp_rot[j].angle, kp[i].angle + 90));
          distances.push_back(cv::norm(d.row(static_cast<int>(i)), d_rot.row(static_cast<int>(j))));
          break;
        }
      }
    }
    SCOPED_TRACE(upright ? "upright" : "oriented");
    ASSERT_GT(angle_errors.size(), kp.size() / 2);  // The detector itself is rotation-covariant.
    std::nth_element(distances.begin(), distances.begin() + distances.size() / 2, distances.end());
    const double median_distance = distances[distances.size() / 2];
    if (upright) {
      EXPECT_GT(median_distance, 0.5);  // U-SURF describes in image axes.
    } else {
      std::nth_element(angle_errors.begin(), angle_errors.begin() + angle_errors.size() / 2,
                       angle_errors.end());
      EXPECT_LT(angle_errors[angle_errors.size() / 2], 6.0);  // Window slides in 5 deg steps.
      EXPECT_LT(median_distance, 0.2);
    }
  }
}
#endif

TEST(Daisy, Is200DimensionalUnitAndRotatesWithTheKeypoint) {
  const cv::Mat img = NoiseTexture(240, 200, 2.0, 3);
  cv::Mat rot;
  cv::rotate(img, rot, cv::ROTATE_90_CLOCKWISE);
  auto daisy = DaisyDescriptor::create();
  EXPECT_EQ(daisy->descriptorSize(), 200);
  std::vector<cv::KeyPoint> kp = {cv::KeyPoint(100, 90, 7, 30.f), cv::KeyPoint(150, 120, 7, 200.f),
                                  cv::KeyPoint(3, 4, 7, 0.f)};
  std::vector<cv::KeyPoint> kp_rot, kp_wrong;
  for (const auto& k : kp) {
    kp_rot.emplace_back(Rotated90(k.pt, img.rows), 7.f, std::fmod(k.angle + 90.f, 360.f));
    kp_wrong.emplace_back(Rotated90(k.pt, img.rows), 7.f, k.angle);
  }
  cv::Mat d, d_rot, d_wrong;
  daisy->compute(img, kp, d);
  daisy->compute(rot, kp_rot, d_rot);
  daisy->compute(rot, kp_wrong, d_wrong);
  ASSERT_EQ(d.rows, 3);  // Border keypoints are kept (clamped sampling).
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(cv::norm(d.row(i)), 1.0, 1e-4);
    EXPECT_LT(cv::norm(d.row(i), d_rot.row(i)), 0.08) << "keypoint " << i;
    EXPECT_GT(cv::norm(d.row(i), d_wrong.row(i)), 0.3) << "keypoint " << i;
  }
  EXPECT_GT(cv::norm(d.row(0), d.row(1)), 0.3);
  EXPECT_THROW(daisy->detect(img, kp), Error);
}

TEST(FeatureFactory, EveryDetectorRunsWithEveryDescriptor) {
  const cv::Mat img = NoiseTexture(240, 200, 2.5, 5);
  const cv::Rect roi(12, 8, 220, 184);
  // OpenCV's BRISK is left out: each instance costs about 0.3 s to build its pattern.
  std::vector<std::string> detectors = {"fast", "sift", "orb", "akaze", "gftt"};
  std::vector<std::string> descriptors = {"sift", "brief", "orb", "daisy"};
#ifdef AEROGRASP_WITH_SURF
  detectors.insert(detectors.end(), {"surf", "surf_upright"});
  descriptors.insert(descriptors.end(), {"surf", "surf_upright"});
#endif
  for (const std::string& name : detectors) {
    EXPECT_NE(std::find(DetectorNames().begin(), DetectorNames().end(), name),
              DetectorNames().end());
  }
  for (const std::string& name : descriptors) {
    EXPECT_NE(std::find(DescriptorNames().begin(), DescriptorNames().end(), name),
              DescriptorNames().end());
  }
  for (const std::string& det : detectors) {
    for (const std::string& desc : descriptors) {
      FeatureOptions o;
      o.type = det + "+" + desc;
      o.max_features = 150;
      SCOPED_TRACE(o.type);
      const FeatureExtractor extractor(o);
      std::vector<cv::KeyPoint> kp;
      cv::Mat d;
      extractor.Extract(img, roi, &kp, &d);
      EXPECT_GT(kp.size(), 20u);
      EXPECT_EQ(d.rows, static_cast<int>(kp.size()));
      const bool binary = desc == "brief" || desc == "orb";
      EXPECT_EQ(extractor.binary(), binary);
      if (desc == "brief") {
        EXPECT_EQ(d.cols, 32);
      } else if (desc == "daisy") {
        EXPECT_EQ(d.cols, 200);
      } else if (desc.rfind("surf", 0) == 0) {
        EXPECT_EQ(d.cols, 64);
      }
      for (const auto& k : kp) {
        EXPECT_TRUE(roi.contains(cv::Point(k.pt)));
      }
    }
  }
  FeatureOptions bad;
  bad.type = "fast+daisyy";
  std::string error;
  EXPECT_FALSE(bad.Check(&error));
  EXPECT_NE(error.find("daisy"), std::string::npos) << error;
  bad.type = "brief";  // A descriptor only.
  EXPECT_FALSE(bad.Check(&error));
}

}  // namespace
}  // namespace aerograsp
