// Feature quality on real photographs (../shared/data/textures) warped by known homographies:
// detector repeatability and descriptor matching score under noise only, a 30-degree rotation, a
// 1.5x zoom and a Gaussian blur, for the project's BRIEF, SURF, U-SURF and DAISY side by side with
// OpenCV's FAST, ORB (rBRIEF) and SIFT. It confirms the paper's observations as measured
// inequalities with margins: SURF and SIFT hold up under scale where BRIEF does not, rBRIEF (ORB)
// under rotation where BRIEF does not. Extraction speed is printed, not asserted.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "modeling/features/features.h"

namespace aerograsp {
namespace {

namespace fs = std::filesystem;

fs::path TexturesDir() {
  const char* root = std::getenv("AEROGRASP_SOURCE_DIR");
  return fs::path(root ? root : ".") / ".." / "shared" / "data" / "textures";
}

struct Condition {
  std::string name;
  cv::Matx33d H;  // image2_from_image1.
  double blur_sigma = 0;
};

cv::Matx33d AboutCentre(const cv::Size& size, double degrees, double scale) {
  const cv::Mat a =
      cv::getRotationMatrix2D(cv::Point2f(size.width / 2.f, size.height / 2.f), degrees, scale);
  return {a.at<double>(0, 0),
          a.at<double>(0, 1),
          a.at<double>(0, 2),
          a.at<double>(1, 0),
          a.at<double>(1, 1),
          a.at<double>(1, 2),
          0,
          0,
          1};
}

// The warped image, with Gaussian noise (sigma 2 levels) so that "no change" is not identity, and
// the mask of pixels that hold image content (eroded away from the warp's border).
void Warp(const cv::Mat& gray, const Condition& c, uint64_t seed, cv::Mat* out, cv::Mat* valid) {
  cv::Mat warped, blurred;
  cv::warpPerspective(gray, warped, cv::Mat(c.H), gray.size(), cv::INTER_LINEAR,
                      cv::BORDER_CONSTANT, 0);
  if (c.blur_sigma > 0) cv::GaussianBlur(warped, warped, cv::Size(), c.blur_sigma);
  cv::Mat noise(gray.size(), CV_16S);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0, 2);
  cv::Mat sum;
  warped.convertTo(sum, CV_16S);
  sum += noise;
  sum.convertTo(*out, CV_8U);
  cv::Mat ones(gray.size(), CV_8U, cv::Scalar(255));
  cv::warpPerspective(ones, *valid, cv::Mat(c.H), gray.size(), cv::INTER_NEAREST,
                      cv::BORDER_CONSTANT, 0);
  cv::erode(*valid, *valid, cv::Mat(), cv::Point(-1, -1), 16);
}

cv::Point2f Apply(const cv::Matx33d& H, const cv::Point2f& p) {
  const cv::Vec3d q = H * cv::Vec3d(p.x, p.y, 1);
  return {static_cast<float>(q[0] / q[2]), static_cast<float>(q[1] / q[2])};
}

struct Score {
  double repeatability = 0;   // Keypoints found again within the tolerance / visible keypoints.
  double matching_score = 0;  // Correct mutual nearest-neighbour matches / visible keypoints.
};

Score Measure(const FeatureExtractor& extractor, const std::vector<cv::KeyPoint>& kp1,
              const cv::Mat& d1, const std::vector<cv::KeyPoint>& kp2, const cv::Mat& d2,
              const cv::Matx33d& H, const cv::Mat& valid2, double scale) {
  // Keypoints of image 1 visible in image 2, and their positions there.
  // A keypoint is found again within 3 px or 15% of its size (scaled into image 2), whichever is
  // larger: detectors report coarse-scale points with coarse positions.
  std::vector<int> vis1;
  std::vector<cv::Point2f> proj1;
  std::vector<double> tol1;
  for (size_t i = 0; i < kp1.size(); ++i) {
    const cv::Point2f p = Apply(H, kp1[i].pt);
    const cv::Point ip(cvRound(p.x), cvRound(p.y));
    if (cv::Rect(0, 0, valid2.cols, valid2.rows).contains(ip) && valid2.at<uint8_t>(ip)) {
      vis1.push_back(static_cast<int>(i));
      proj1.push_back(p);
      tol1.push_back(scale * std::max(3.0, 0.15 * kp1[i].size));
    }
  }
  std::vector<int> vis2;
  for (size_t j = 0; j < kp2.size(); ++j) {
    const cv::Point ip(cvRound(kp2[j].pt.x), cvRound(kp2[j].pt.y));
    if (valid2.at<uint8_t>(ip)) vis2.push_back(static_cast<int>(j));
  }
  Score s;
  const double denom = static_cast<double>(std::min(vis1.size(), vis2.size()));
  if (denom == 0) return s;
  int repeated = 0;
  for (size_t i = 0; i < proj1.size(); ++i) {
    for (int j : vis2) {
      if (cv::norm(kp2[j].pt - proj1[i]) < tol1[i]) {
        ++repeated;
        break;
      }
    }
  }
  s.repeatability = std::min(1.0, repeated / denom);
  cv::Mat a, b;
  for (int i : vis1) a.push_back(d1.row(i));
  for (int j : vis2) b.push_back(d2.row(j));
  cv::BFMatcher matcher(extractor.norm_type(), /*crossCheck=*/true);
  std::vector<cv::DMatch> matches;
  matcher.match(a, b, matches);
  int correct = 0;
  for (const cv::DMatch& m : matches) {
    if (cv::norm(kp2[vis2[m.trainIdx]].pt - proj1[m.queryIdx]) < tol1[m.queryIdx]) ++correct;
  }
  s.matching_score = correct / denom;
  return s;
}

TEST(FeatureQuality, PaperFindingsOnWarpedPhotographs) {
  const std::vector<std::string> files = {"scikit-image_astronaut.png",
                                          "imageio-binaries_kodim03.png"};
  for (const std::string& f : files) {
    if (!fs::exists(TexturesDir() / f)) {
      GTEST_SKIP() << "shared texture photographs not found at " << TexturesDir()
                   << " (needs ../shared/data/textures beside the repository)";
    }
  }
  std::vector<std::string> types = {"fast+brief", "orb+orb", "sift+sift", "sift+daisy"};
#ifdef AEROGRASP_WITH_SURF
  types.insert(types.end(), {"surf+surf", "surf_upright+surf_upright"});
#endif
  std::vector<Condition> conditions;
  std::map<std::string, std::map<std::string, Score>> mean;  // type -> condition -> score.
  std::map<std::string, double> ms;                          // type -> ms per image.
  for (const std::string& f : files) {
    cv::Mat gray = cv::imread((TexturesDir() / f).string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(gray.empty()) << f;
    cv::resize(gray, gray, cv::Size(), 0.75, 0.75, cv::INTER_AREA);  // Keeps the test fast.
    conditions = {{"noise", AboutCentre(gray.size(), 0, 1.0)},
                  {"rot30", AboutCentre(gray.size(), 30, 1.0)},
                  {"scale1.5", AboutCentre(gray.size(), 0, 1.5)},
                  {"blur2", AboutCentre(gray.size(), 0, 1.0), 2.0}};
    std::vector<cv::Mat> warped(conditions.size()), valid(conditions.size());
    for (size_t c = 0; c < conditions.size(); ++c)
      Warp(gray, conditions[c], 17 + c, &warped[c], &valid[c]);
    for (const std::string& type : types) {
      FeatureOptions o;
      o.type = type;
      o.max_features = 1000;
      const FeatureExtractor extractor(o);
      std::vector<cv::KeyPoint> kp1;
      cv::Mat d1;
      const int64 t0 = cv::getTickCount();
      extractor.Extract(gray, cv::Rect(), &kp1, &d1);
      ms[type] += (cv::getTickCount() - t0) * 1000.0 / cv::getTickFrequency() / files.size();
      for (size_t c = 0; c < conditions.size(); ++c) {
        std::vector<cv::KeyPoint> kp2;
        cv::Mat d2;
        extractor.Extract(warped[c], cv::Rect(), &kp2, &d2);
        const double scale = std::sqrt(std::abs(cv::determinant(conditions[c].H)));
        const Score s = Measure(extractor, kp1, d1, kp2, d2, conditions[c].H, valid[c], scale);
        mean[type][conditions[c].name].repeatability += s.repeatability / files.size();
        mean[type][conditions[c].name].matching_score += s.matching_score / files.size();
      }
    }
  }
  std::printf(
      "\n| feature | ms/image | rep noise | rep rot30 | rep scale1.5 | rep blur2 | MS noise | "
      "MS rot30 | MS scale1.5 | MS blur2 |\n|---|---|---|---|---|---|---|---|---|---|\n");
  for (const std::string& type : types) {
    std::printf("| %s | %.1f |", type.c_str(), ms[type]);
    for (const auto& c : conditions) std::printf(" %.2f |", mean[type][c.name].repeatability);
    for (const auto& c : conditions) std::printf(" %.2f |", mean[type][c.name].matching_score);
    std::printf("\n");
  }
  auto MS = [&](const std::string& t, const std::string& c) { return mean[t][c].matching_score; };
  auto Rep = [&](const std::string& t, const std::string& c) { return mean[t][c].repeatability; };

  // Everything works when nothing but noise changes.
  for (const std::string& type : types) EXPECT_GT(MS(type, "noise"), 0.5) << type;
  // Rotation: BRIEF collapses, rBRIEF (ORB) holds, as do SIFT, SURF and DAISY on oriented points.
  EXPECT_LT(MS("fast+brief", "rot30"), 0.5 * MS("fast+brief", "noise"));
  // Measured here: BRIEF keeps 0.01 of 0.87, ORB 0.62 of 0.91, SIFT 0.65 of 0.78.
  EXPECT_GE(MS("orb+orb", "rot30"), 0.6 * MS("orb+orb", "noise"));
  EXPECT_GT(MS("orb+orb", "rot30"), 10 * MS("fast+brief", "rot30") + 0.2);
  EXPECT_GE(MS("sift+sift", "rot30"), 0.7 * MS("sift+sift", "noise"));
  EXPECT_GE(MS("sift+daisy", "rot30"), 0.5 * MS("sift+daisy", "noise"));
  // Scale: SIFT holds; BRIEF (fixed patch) does not.
  EXPECT_LT(MS("fast+brief", "scale1.5"), 0.5 * MS("fast+brief", "noise"));
  EXPECT_GT(Rep("sift+sift", "scale1.5"), 0.4);
  EXPECT_GT(MS("sift+sift", "scale1.5"), 2.0 * MS("fast+brief", "scale1.5"));
  // Blur: a blurred copy is still matched by every descriptor.
  for (const std::string& type : types) EXPECT_GT(MS(type, "blur2"), 0.2) << type;
#ifdef AEROGRASP_WITH_SURF
  // SURF's box-filter detector loses repeatability at 30 degrees (measured 0.65 against 0.96 with
  // noise only), so its matching score keeps about half (0.45 of 0.90); U-SURF keeps 0.04.
  EXPECT_GE(MS("surf+surf", "rot30"), 0.4 * MS("surf+surf", "noise"));
  EXPECT_GT(MS("surf+surf", "rot30"), 5 * MS("surf_upright+surf_upright", "rot30"));
  EXPECT_LT(MS("surf_upright+surf_upright", "rot30"),
            0.5 * MS("surf_upright+surf_upright", "noise"));
  EXPECT_GT(Rep("surf+surf", "scale1.5"), 0.4);
  EXPECT_GT(Rep("surf+surf", "scale1.5"), MS("fast+brief", "scale1.5") + 0.2);
  EXPECT_GE(MS("surf+surf", "scale1.5"), 0.5 * MS("surf+surf", "noise"));
  EXPECT_GT(MS("surf+surf", "scale1.5"), 2.0 * MS("fast+brief", "scale1.5"));
#endif
}

}  // namespace
}  // namespace aerograsp
