#include "modeling/features/brief.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "io/error.h"

namespace aerograsp {

bool BriefOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (patch_size < 8 || patch_size > 128) return fail("brief.patch_size must be in [8, 128]");
  if (bytes != 16 && bytes != 32 && bytes != 64) return fail("brief.bytes must be 16, 32 or 64");
  if (smoothing_kernel < 1 || smoothing_kernel % 2 == 0) {
    return fail("brief.smoothing_kernel must be a positive odd number");
  }
  if (!(smoothing_sigma > 0)) return fail("brief.smoothing_sigma must be positive");
  return true;
}

BriefDescriptor::BriefDescriptor(const BriefOptions& options) : options_(options) {
  std::string error;
  if (!options_.Check(&error)) throw Error("BRIEF: " + error);
  cv::RNG rng(options_.seed);
  const int half = options_.patch_size / 2 - 1;
  const double sigma = options_.patch_size / 5.0;  // sigma^2 = S^2 / 25.
  auto draw = [&] {
    while (true) {
      const int x = static_cast<int>(std::lround(rng.gaussian(sigma)));
      const int y = static_cast<int>(std::lround(rng.gaussian(sigma)));
      if (std::abs(x) <= half && std::abs(y) <= half) return cv::Point(x, y);
    }
  };
  pairs_.reserve(static_cast<size_t>(16 * options_.bytes));
  for (int i = 0; i < 8 * options_.bytes; ++i) {
    cv::Point a = draw(), b = draw();
    while (b == a) b = draw();
    pairs_.push_back(a);
    pairs_.push_back(b);
  }
}

cv::Ptr<BriefDescriptor> BriefDescriptor::create(const BriefOptions& options) {
  return cv::makePtr<BriefDescriptor>(options);
}

void BriefDescriptor::detectAndCompute(cv::InputArray image_in, cv::InputArray /*mask*/,
                                       std::vector<cv::KeyPoint>& keypoints,
                                       cv::OutputArray descriptors, bool use_provided) {
  if (!use_provided)
    throw Error("BRIEF is a descriptor: pair it with a detector (e.g. fast+brief)");
  cv::Mat image = image_in.getMat();
  if (image.empty()) throw Error("BRIEF: empty image");
  if (image.channels() == 3) cv::cvtColor(image, image, cv::COLOR_BGR2GRAY);
  if (image.type() != CV_8UC1) throw Error("BRIEF: expects an 8-bit grey or BGR image");
  cv::Mat smooth;
  cv::GaussianBlur(image, smooth, cv::Size(options_.smoothing_kernel, options_.smoothing_kernel),
                   options_.smoothing_sigma, options_.smoothing_sigma, cv::BORDER_REFLECT_101);

  // Keep only keypoints whose patch lies fully inside the image.
  const int half = options_.patch_size / 2;
  std::vector<cv::KeyPoint> kept;
  kept.reserve(keypoints.size());
  for (const cv::KeyPoint& kp : keypoints) {
    const int x = cvRound(kp.pt.x), y = cvRound(kp.pt.y);
    if (x >= half && y >= half && x < image.cols - half && y < image.rows - half)
      kept.push_back(kp);
  }
  keypoints.swap(kept);

  descriptors.create(static_cast<int>(keypoints.size()), options_.bytes, CV_8U);
  cv::Mat out = descriptors.getMat();
  const size_t step = smooth.step1();
  for (size_t k = 0; k < keypoints.size(); ++k) {
    const uint8_t* centre =
        smooth.ptr<uint8_t>(cvRound(keypoints[k].pt.y)) + cvRound(keypoints[k].pt.x);
    uint8_t* row = out.ptr<uint8_t>(static_cast<int>(k));
    const cv::Point* p = pairs_.data();
    for (int b = 0; b < options_.bytes; ++b) {
      uint8_t byte = 0;
      for (int bit = 0; bit < 8; ++bit, p += 2) {
        const uint8_t va =
            centre[static_cast<ptrdiff_t>(p[0].y) * static_cast<ptrdiff_t>(step) + p[0].x];
        const uint8_t vb =
            centre[static_cast<ptrdiff_t>(p[1].y) * static_cast<ptrdiff_t>(step) + p[1].x];
        byte = static_cast<uint8_t>(byte | ((va < vb) << bit));
      }
      row[b] = byte;
    }
  }
}

}  // namespace aerograsp
